"""The sheet as the string's load: the paper's force model, a viscous term, and stops."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..sheet.kirigami import DEFAULT_SHEET, Sheet


@dataclass
class SheetLoad:
    """Quasi-static ``Ft(dx)`` of :mod:`firmware_model.sheet.kirigami` plus ``viscosity*dx'``.

    ``viscosity`` 0.2 N*s/m: small (0.02 N at 0.1 m/s) but it sets how fast a released sheet
    springs back (``c / Ft'`` ~ 1 ms), since the sheet's own mass is negligible (MODEL.md).
    The rest stop holds ``dx >= 0``; the stroke stop is a stiff end stop (``stop_stiffness``
    N/m) at ``stop_fraction * dx_max``, so the model's singularity is never reached.
    ``jam_at`` (m), when set, is a rigid obstruction: a stop of the same stiffness there.
    """

    sheet: Sheet = field(default_factory=lambda: DEFAULT_SHEET)
    viscosity: float = 0.2
    stop_fraction: float = 0.98
    stop_stiffness: float = 1e5
    jam_at: float | None = None

    @property
    def stop(self) -> float:
        """Pull (m) of the stroke end stop."""
        return self.stop_fraction * self.sheet.dx_max

    def limit(self) -> float:
        """Pull (m) beyond which the end stop or the jam pushes back."""
        return self.stop if self.jam_at is None else min(self.stop, self.jam_at)

    def static_force(self, dx: float) -> tuple[float, float, float]:
        """``(force, dforce/ddx, width)`` of the sheet at ``dx`` >= 0 (N, N/m, m), stops
        included; the width stops shrinking at the stroke stop."""
        lim = self.limit()
        if dx <= lim:
            return self.sheet.load_terms(dx if dx > 0.0 else 0.0)
        f, k, ly = self.sheet.load_terms(lim)
        if lim < self.stop:  # jammed short of the stop: the sheet still closes
            ly = self.sheet.load_terms(min(dx, self.stop))[2]
        return f + (k + self.stop_stiffness) * (dx - lim), k + self.stop_stiffness, ly
