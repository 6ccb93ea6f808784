"""The board's sheet calibration as the host sees it: the result, and the checks that
refuse an implausible one by name (``KiriSpoon.calibrate``)."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import protocol as p
from protocol import params as regmap
from protocol.enums import Fault

from .errors import CalibrationError

#: N (RMS): a fit this far off its samples does not describe the sheet: a jam met mid-sweep,
#: or food in the spoon, is a force the model cannot follow (``tests/test_calibration.py``
#: holds the paper's sheets well inside it, and a jam outside)
RESIDUAL_LIMIT = 0.04
#: why a fault during the sweep means it could not measure
NO_RESPONSE = {Fault.STRING_SLACK: "no response: the string pulled nothing (slack or broken)",
               Fault.STRING_BREAK: "no response: the string broke",
               Fault.ENCODER: "no response: the encoder does not count",
               Fault.JAM: "the sheet would not relax: something holds it"}


@dataclass(frozen=True)
class Calibration:
    """A calibration's result: ``kx, ky`` (N/m) and their expanded uncertainties
    ``kx_uncertainty, ky_uncertainty`` (N/m, three standard uncertainties of the fit and the
    in and out strokes' disagreement), the fit's RMS ``residual`` (N), the taut ``samples`` it
    took, the sweep's ``duration`` (s of board time), whether it was ``saved`` (the
    registers written and kept in flash), and the sweep's ``points``: each sample as
    ``(pull past the taut point m, tension N, the fit there N)``, in then out."""

    kx: float
    ky: float
    kx_uncertainty: float
    ky_uncertainty: float
    residual: float
    samples: int
    duration: float
    saved: bool
    points: tuple[tuple[float, float, float], ...] = ()

    def summary(self) -> str:
        """One line for a person (N/m, N, s)."""
        kept = "saved, homed" if self.saved else "not saved (home() to use the board)"
        return (f"kx {self.kx:.2f} +- {self.kx_uncertainty:.2f} N/m, ky {self.ky:.2f} +- "
                f"{self.ky_uncertainty:.2f} N/m, residual {self.residual:.4f} N, "
                f"{self.samples} samples, {self.duration:.2f} s; {kept}")

    def as_dict(self) -> dict:
        """Plain data (the JSON report's)."""
        return asdict(self)


def judge(fit: p.CalibrationFit, result: p.CalibrationResult, duration: float,
          samples: list[p.CalibrationSample]) -> Calibration:
    """The board's report as a :class:`Calibration` (not saved), or
    :class:`CalibrationError` naming why it is implausible."""
    kx, ky = float(result.kx), float(result.ky)
    if fit.samples == 0 or not (math.isfinite(kx) and math.isfinite(ky)):
        raise CalibrationError("no fit: the sweep's samples determine no kx, ky")
    if fit.residual > RESIDUAL_LIMIT:
        raise CalibrationError(f"the model does not describe the sheet: the fit is "
                               f"{fit.residual:.3f} N RMS off its samples (at most "
                               f"{RESIDUAL_LIMIT} N)")
    for name, value in (("sheet_kx", kx), ("sheet_ky", ky)):
        reg = regmap.BY_NAME[name]
        if not reg.minimum <= value <= reg.maximum:
            raise CalibrationError(f"{name} {value:.2f} N/m outside the register's range "
                                   f"[{reg.minimum:g}, {reg.maximum:g}]")
    points = tuple((float(s.pull), float(s.tension), float(s.fit))
                   for s in sorted(samples, key=lambda s: s.index))
    return Calibration(kx, ky, float(fit.kx_uncertainty), float(fit.ky_uncertainty),
                       float(fit.residual), int(fit.samples), duration, False, points)


def plot(result: Calibration, path: str) -> None:
    """The sweep's tension against pull, in and out, with the fit, and the residual, as a
    PNG at ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pts = result.points
    turn = max(range(len(pts)), key=lambda i: pts[i][0]) if pts else 0
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for part, label in ((pts[:turn + 1], "pulling in"), (pts[turn + 1:], "paying out")):
        mm = [x * 1e3 for x, _, _ in part]
        top.plot(mm, [t for _, t, _ in part], ".", ms=2, label=label)
        bottom.plot(mm, [t - f for _, t, f in part], ".", ms=2, label=label)
    top.plot([x * 1e3 for x, _, _ in pts], [f for _, _, f in pts], "k-", lw=0.8,
             label=f"fit: kx {result.kx:.1f}, ky {result.ky:.2f} N/m")
    top.set_ylabel("tension (N)")
    top.legend()
    bottom.set_ylabel("residual (N)")
    bottom.set_xlabel("pull past the taut point (mm)")
    bottom.axhline(0.0, color="k", lw=0.5)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fault_reason(faults: Fault) -> str:
    """Why a sweep that ended in ``faults`` measured nothing."""
    for fault, reason in NO_RESPONSE.items():
        if fault in faults:
            return reason
    return f"the sweep ended in a fault: {faults}"
