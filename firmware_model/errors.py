"""Root of every error raised by :mod:`firmware_model`."""


class FirmwareModelError(Exception):
    """Base class of all errors raised by the firmware model and its plant."""


class DomainError(FirmwareModelError, ValueError):
    """An input lies outside the model's valid domain; the message names the range."""
