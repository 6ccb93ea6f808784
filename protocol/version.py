"""The package's version, from its installed metadata: the one source ``kirispoon --version``,
``host_driver.__version__``, ``firmware_model.__version__`` and the simulated board's firmware
version all read."""
from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

#: the distribution these packages ship in
DISTRIBUTION = "kiri-spoon"

try:
    __version__ = version(DISTRIBUTION)
except PackageNotFoundError:  # (run from a checkout that was never installed)
    __version__ = "0+unknown"


def release(text: str = __version__) -> tuple[int, int, int]:
    """``(major, minor, patch)`` of a version string (missing or non-numeric parts: 0)."""
    parts = [int(p) if p.isdigit() else 0 for p in text.split("+")[0].split(".")[:3]]
    return (parts + [0, 0, 0])[0], (parts + [0, 0, 0])[1], (parts + [0, 0, 0])[2]
