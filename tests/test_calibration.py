"""The board calibrates its sheet (``KiriSpoon.calibrate``): ``kx, ky`` from the motor's
current, held to the plant's own stiffnesses under the truth monitor, on every paper sheet,
on a sheet no table lists and on a board whose registers are another sheet's; a sweep that
cannot measure ends in a named error, never in a fit."""
from __future__ import annotations

import math

import numpy as np
import pytest

import host_driver as hd
from firmware_model.plant import FIDELITIES, Plant, SheetLoad
from firmware_model.serve.embedded_board import EmbeddedBoard
from firmware_model.sheet.kirigami import SHEETS, FitError, Sheet, fit_sweep
from firmware_model.sim.simulator import Simulator
from firmware_model.sim.truth import TruthMonitor
from hil_stubs.reports.truth_sequences import assert_holding_at, board_with_monitor
from protocol import params as regmap
from protocol.enums import NackReason, State

#: the issue's accuracy: of the plant's values
KX_TOLERANCE, KY_TOLERANCE = 0.03, 0.10
#: s of board time a calibration may take
BUDGET = 10.0


def _calibrated(board, save: bool = False) -> tuple[hd.Calibration, Sheet]:
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        result = spoon.calibrate(save=save)
        if not save:
            assert spoon.status().state is State.READY and not spoon.status().homed
    return result, board.simulator.plant.load.sheet


def _assert_true_to(result: hd.Calibration, plant: Sheet) -> None:
    """Within the issue's accuracy of the plant's stiffnesses, and within the uncertainty
    the board stated, in the board-time budget."""
    kx_error, ky_error = result.kx - plant.kx, result.ky - plant.ky
    assert abs(kx_error) <= KX_TOLERANCE * plant.kx, (result, plant)
    assert abs(ky_error) <= KY_TOLERANCE * plant.ky, (result, plant)
    assert abs(kx_error) <= result.kx_uncertainty and abs(ky_error) <= result.ky_uncertainty, \
        (result, plant)
    assert 0.0 < result.duration <= BUDGET and result.samples > 100 and result.residual < 0.05


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
@pytest.mark.parametrize("sheet", sorted(SHEETS))
def test_every_paper_sheet_calibrates_to_its_own_stiffnesses(sheet, fidelity):
    board, monitor = board_with_monitor(fidelity=fidelity, sheet=sheet)
    result, plant = _calibrated(board)
    _assert_true_to(result, plant)
    assert not result.saved and monitor.ticks > 0
    fw = board.simulator.firmware
    assert (fw.p("sheet_kx"), fw.p("sheet_ky")) == pytest.approx((plant.kx, plant.ky))


@pytest.mark.parametrize("register, end", [("depth_ki", "minimum"), ("depth_kp", "minimum"),
                                           ("depth_kp", "maximum"), ("depth_kd", "minimum"),
                                           ("depth_kd", "maximum"), ("depth_ki", "maximum")])
def test_the_sweep_drives_on_its_own_gains_whatever_the_depth_loops_are(register, end):
    """A depth-loop gain at either end of its range changes nothing the sweep measures:
    it drives on the factory's gains (the strokes' friction cancels only for strokes driven
    alike: with ``depth_ki`` 0, sheet E came 1.1 N/m off kx against a stated 0.8)."""
    board, _ = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_param(register, getattr(regmap.lookup(register), end))
        result = spoon.calibrate()
        assert spoon.get_param(register) == pytest.approx(getattr(regmap.lookup(register), end))
    _assert_true_to(result, board.simulator.plant.load.sheet)


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
@pytest.mark.parametrize("plant, registers", [("E", "D"), ("B", "A"), ("C", "B"), ("A", "C")])
def test_a_board_on_another_sheets_stiffnesses_measures_its_own_and_saves_them(plant, registers,
                                                                              fidelity):
    """The stiffness registers written for another paper sheet of the same geometry:
    calibrate(save=True) measures the plant's, keeps them, and the board homed on them
    holds true."""
    board, monitor = board_with_monitor(fidelity=fidelity, sheet=plant)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.disable()
        spoon.set_param("sheet_kx", SHEETS[registers].kx)
        spoon.set_param("sheet_ky", SHEETS[registers].ky)
        result = spoon.calibrate(save=True)
        _assert_true_to(result, SHEETS[plant])
        assert result.saved and spoon.status().homed
        assert spoon.get_param("sheet_kx") == pytest.approx(result.kx, rel=1e-6)
        spoon.set_depth(0.5 * spoon.depth_limit)
        assert_holding_at(spoon, board, 0.5 * spoon.depth_limit)
    assert not monitor.misdescribed


@pytest.mark.parametrize("fidelity", ["reduced", "default"])
def test_a_sheet_no_table_lists_calibrates_too(fidelity):
    """E's geometry, stiffnesses of its own, on a board flashed for E."""
    e = SHEETS["E"]
    odd = Sheet("X", e.material, e.thickness, e.ribbon_width, e.lx0, e.ly0, 262.5, 17.3)
    board = EmbeddedBoard(Simulator(plant=Plant(load=SheetLoad(odd),
                                                fidelity=FIDELITIES[fidelity]), sheet=e))
    monitor = TruthMonitor(board)
    with hd.connect("sim:", board=board) as spoon:
        # (homing on E's stiffnesses names the misdescription it measures)
        with pytest.raises(hd.DeviceFault, match="SHEET_MISMATCH"):
            spoon.wait_ready()
        spoon.clear_faults()
        result = spoon.calibrate(save=True)
        _assert_true_to(result, odd)
        spoon.set_depth(0.5 * spoon.depth_limit)
        assert_holding_at(spoon, board, 0.5 * spoon.depth_limit)
    assert monitor.ticks > 0 and not monitor.misdescribed


def _sweep_with(event, at: float):
    """Start a calibration on sheet E, let ``event(sim)`` happen ``at`` s into it, and
    return what calibrate() raised."""
    board, _ = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        sim = board.simulator
        link = spoon.link
        start, beat, fired = link.now(), link.tick_hook, []

        def hook():  # (after each chunk of board time: the heartbeat, then the event)
            beat()
            if not fired and link.now() - start >= at:
                fired.append(event(sim))
        link.tick_hook = hook
        with pytest.raises(hd.CalibrationError) as err:
            spoon.calibrate()
        assert spoon.get_param("sheet_kx") == pytest.approx(SHEETS["E"].kx)  # (unchanged)
        return err.value


def test_a_broken_string_ends_the_sweep_in_no_response():
    err = _sweep_with(lambda sim: setattr(sim.plant.string, "broken", True), at=0.0)
    assert err.reason.startswith("no response")


def test_an_encoder_lost_mid_sweep_ends_in_a_named_error():
    err = _sweep_with(lambda sim: setattr(sim.plant.encoder, "lost", True), at=2.0)
    assert "encoder" in err.reason


def test_a_jam_mid_sweep_ends_in_a_named_error_not_a_fit():
    def jam(sim):
        sim.plant.load.jam_at = sim.plant.state.dx + 0.5e-3
    err = _sweep_with(jam, at=2.0)
    assert err.reason.startswith("the model does not describe the sheet")


def test_a_sweep_whose_samples_fit_nothing_is_named_and_the_board_goes_on():
    """Registers of the smallest geometry (lx0 = ly0 = 5 mm, ky 0) on sheet E: the sweep's
    samples determine no ``kx, ky``. The board reports NaN, "no fit", which the wire carries
    as not known (the message's NaN once raised out of the simulated firmware), and
    calibrate() names it; the registers stay, and the board still answers."""
    board, _ = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        for name in ("sheet_lx0", "sheet_ly0", "sheet_ky"):
            spoon.set_param(name, regmap.lookup(name).minimum)
        with pytest.raises(hd.CalibrationError, match="no fit"):
            spoon.calibrate()
        assert spoon.get_param("sheet_kx") == pytest.approx(SHEETS["E"].kx)
        assert spoon.status().state is not State.FAULT


def test_calibrate_refuses_bad_arguments_and_a_faulted_board():
    board, _ = board_with_monitor(fidelity="reduced")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        with pytest.raises(hd.InvalidArgument):
            spoon.calibrate(save="yes")  # type: ignore[arg-type]
        with pytest.raises(hd.InvalidArgument):
            spoon.calibrate(timeout=math.nan)
        board.simulator.plant.hbridge.sag = 2.0  # (a brown-out: UNDERVOLTAGE latches)
        spoon.link.step(0.05)
        board.simulator.plant.hbridge.sag = 0.0
        assert spoon.status().state is State.FAULT
        with pytest.raises(hd.CommandRejected) as err:
            spoon.calibrate()
        assert err.value.reason is NackReason.FAULTED


def test_the_sweep_fit_recovers_a_model_sweep_and_refuses_what_cannot_fit():
    """fit_sweep on the model's own forces, its zero, the friction and noise added, finds
    the stiffnesses and the taut point; a sweep one way, or with no force, raises."""
    sheet = SHEETS["D"]
    rng = np.random.default_rng(3)
    dx = np.concatenate([np.linspace(-1.5e-3, 10e-3, 300), np.linspace(10e-3, -1.5e-3, 300)])
    d = np.repeat([1.0, -1.0], 300)
    f = np.where(dx > 0, sheet.force(np.clip(dx, 0.0, None)), 0.0) + 0.05 * d + 0.02 + \
        rng.normal(0.0, 0.01, dx.size)
    fit = fit_sweep(sheet, dx + 3e-3, f, d)
    assert fit.kx == pytest.approx(sheet.kx, rel=0.01) and fit.ky == pytest.approx(sheet.ky,
                                                                                     rel=0.03)
    assert fit.offset == pytest.approx(3e-3, abs=20e-6)
    assert (fit.friction, fit.zero) == pytest.approx((0.05, 0.02), abs=5e-3)
    with pytest.raises(FitError, match="both"):
        fit_sweep(sheet, dx[:300], f[:300], d[:300])
    with pytest.raises(FitError, match="no force"):
        fit_sweep(sheet, dx, np.zeros_like(dx), d)


def test_the_command_line_and_the_console_calibrate(capsys):
    """``kirispoon calibrate TARGET --json`` prints the report; the console's
    ``calibrate save`` keeps it and homes."""
    import json

    from host_driver.cli import main
    from host_driver.console import Console
    assert main(["calibrate", "sim:?sheet=C&fidelity=reduced", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kx"] == pytest.approx(SHEETS["C"].kx, rel=KX_TOLERANCE)
    assert not report["saved"] and report["samples"] > 100
    lines: list[str] = []
    with hd.connect("sim:?fidelity=reduced") as spoon:
        Console(spoon, out=lines.append).run_line("calibrate save")
        assert spoon.status().homed
    assert "saved, homed" in lines[-1]
    with pytest.raises(hd.KiriSpoonError, match="usage"):
        with hd.connect("sim:?fidelity=reduced") as spoon:
            Console(spoon).run_line("calibrate now")


def test_calibrate_drives_at_its_own_cap_and_refuses_a_limit_it_cannot_sweep_under():
    """A current_limit written to 0 A leaves the sweep its own cap (the release still pays
    out; truth sequences seeds 503 and 505 latched JAM); a tension limit whose share is
    under 1 N is refused OUT_OF_RANGE, and nothing moves."""
    board, monitor = board_with_monitor(fidelity="reduced", sheet="A")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(2e-3)
        spoon.set_param("current_limit", 0.0)
        _assert_true_to(spoon.calibrate(), SHEETS["A"])
        spoon.set_param("tension_limit", 1.2)
        with pytest.raises(hd.CommandRejected) as err:
            spoon.calibrate()
        assert err.value.reason is NackReason.OUT_OF_RANGE
        assert spoon.status().state is State.READY
    assert monitor.ticks > 0


def test_a_tension_limit_lowered_mid_sweep_turns_it_back_sooner():
    """tension_limit written to 2 N while the sweep pulls in: it turns back at 0.8 of it,
    and the true tension never passes the new limit."""
    board, monitor = board_with_monitor(fidelity="reduced", sheet="A")
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        sim = board.simulator
        link = spoon.link
        start, beat, peak = link.now(), link.tick_hook, [0.0]

        def hook():
            beat()
            peak[0] = max(peak[0], sim.plant.state.tension)
            if link.now() - start >= 1.0 and sim.firmware.p("tension_limit") != 2.0:
                sim.firmware.store.set_from_host(regmap.BY_NAME["tension_limit"].id, 2.0)
                sim.firmware.apply_params()
        link.tick_hook = hook
        result = spoon.calibrate()
    assert 1.0 < peak[0] <= 2.0, peak
    assert abs(result.kx - SHEETS["A"].kx) <= result.kx_uncertainty


def test_calibrations_in_a_row_do_not_drift_out():
    """Each sweep ends where the string went slack, less its slack travel, so the next
    starts there: calibrations in a row take the same board time and end at the same place
    (each one began 3.4 mm further out, till a soft sheet's sweep ran out of stroke short of
    any tension and latched STRING_SLACK: truth sequences seed 11017, sheet C)."""
    board, monitor = board_with_monitor(fidelity="reduced", sheet="C")
    ends, durations = [], []
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        for _ in range(5):
            result = spoon.calibrate()
            _assert_true_to(result, SHEETS["C"])
            ends.append(board.simulator.firmware.encoder.pulley_position)
            durations.append(result.duration)
    assert max(ends) - min(ends) < 1e-3 and max(durations) - min(durations) < 0.5


@pytest.mark.parametrize("sheet", ["A", "E"])
def test_a_sheet_jammed_before_the_sweep_is_refused_not_saved(sheet):
    """A jam 4 mm past a hold's pull when calibrate(save=True) starts: the fit bends round
    it (0.069 N RMS on sheet A, a confident 256 N/m saved: truth sequences seed 12025), and
    is refused by name; no register changes."""
    board, _ = board_with_monitor(fidelity="reduced", sheet=sheet)
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        spoon.set_depth(5e-3)
        plant = board.simulator.plant
        plant.load.jam_at = plant.state.dx + 4.16e-3
        with pytest.raises(hd.CalibrationError, match="does not describe"):
            spoon.calibrate(save=True)
        assert spoon.get_param("sheet_kx") == pytest.approx(SHEETS[sheet].kx)


def test_a_sweep_cut_short_by_a_power_loss_ends_in_a_named_error():
    """Power lost mid-sweep: the board boots and homes, no report comes, and calibrate
    names it (it waited for the pair of report messages and raised KeyError: truth
    sequences seed 13007)."""
    err = _sweep_with(lambda sim: (sim.power_off(), sim.power_on()), at=2.0)
    assert err.reason.startswith("the sweep ended without a report")
