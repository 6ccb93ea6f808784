"""Root of every error raised by :mod:`firmware_model`."""


class FirmwareModelError(Exception):
    """Base class of all errors raised by the firmware model and its plant."""


class DomainError(FirmwareModelError, ValueError):
    """An input lies outside the model's valid domain; the message names the range."""


class IllegalTransition(FirmwareModelError):
    """The firmware took a row of its state table from a (state, mode) the row does not list:
    a firmware defect (the board asserts, as flashed code would; nothing from the wire can
    cause it)."""


class ConfigError(FirmwareModelError, ValueError):
    """A configuration that cannot be built: the message names the setting and its range."""


class SceneError(FirmwareModelError, ValueError):
    """A scene that cannot run: an unknown name or event (the message names it)."""
