"""Measurements run from a checkout (``python -m benchmarks.scene_hashes``, ...), not installed:
what an installed ``kirispoon report`` runs lives in :mod:`hil_stubs.reports`."""
