"""Root error of :mod:`hil_stubs`."""


class HilError(Exception):
    """Root of every bench and instrument error."""


class InstrumentError(HilError):
    """An instrument refused a command or did not answer (``instrument`` names it)."""

    def __init__(self, instrument: str, message: str):
        super().__init__(f"{instrument}: {message}")
        self.instrument = instrument


class StudyError(HilError, ValueError):
    """A study scene asked for what it does not have (a utensil, a food, a scene)."""
