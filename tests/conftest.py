"""Shared fixtures. Scene results are computed once per session (simulated time)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def scene_results():
    from firmware_model.scene_runner import run_scene
    from firmware_model.scenes import SCENES
    return {name: run_scene(name) for name in SCENES}
