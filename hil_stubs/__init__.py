"""Bench instruments, simulated and real, and the paper's validation bench."""
from .errors import HilError, InstrumentError

__all__ = ["HilError", "InstrumentError"]
