"""Cycle-stepped model of the Kiri-Spoon board firmware and the plant it drives.

By role: ``firmware/`` (what would be flashed), ``plant/`` (the physics), ``sheet/`` (the
paper's force model), ``sim/`` (the runner), ``scenes/`` (what a run does) and ``serve/``
(the board behind a port).

The names outside tools rely on stay importable where they expect them:
``firmware_model.kirigami`` (is :mod:`firmware_model.sheet.kirigami`),
``firmware_model.scene_runner`` (:mod:`firmware_model.scenes.runner`),
``firmware_model.embedded`` (:mod:`firmware_model.serve.embedded_board`) and
``firmware_model.scenes``.

The hot modules may run compiled from their own source (:mod:`.compiled`): ``COMPILED``
says whether they do, ``KIRISPOON_PURE=1`` runs them pure.
"""
import sys as _sys
from pathlib import Path as _Path

from protocol import __version__

from . import compiled as _compiled

#: True when the hot modules run compiled (mypyc), False on the pure modules
#: (:mod:`firmware_model.compiled` chooses, before any of them is imported)
COMPILED = _compiled.select(_Path(__file__).parent)

from .scenes import runner as scene_runner
from .serve import embedded_board as embedded
from .sheet import kirigami

for _name, _module in (("kirigami", kirigami), ("scene_runner", scene_runner),
                       ("embedded", embedded)):
    _sys.modules[f"{__name__}.{_name}"] = _module
