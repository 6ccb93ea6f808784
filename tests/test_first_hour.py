"""A newcomer's first hour: the first program works, the README's example runs as written,
and the host-side defects a review found stay fixed."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import host_driver as hd
import protocol as p
from firmware_model.embedded import open_board
from host_driver.demo import simulator_process

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_first_program_waits_for_the_boot_homing_on_sim():
    board = open_board()
    with hd.connect("sim:", board=board) as s:
        assert s.status().state in (hd.State.BOOT, hd.State.HOMING)  # the case in question
        st = s.set_depth(0.006)
        assert st.state is hd.State.HOLDING and st.depth == pytest.approx(0.006, abs=20e-6)


def test_the_first_program_waits_for_the_boot_homing_over_a_pty():
    with simulator_process("--serial") as (target, _):
        with hd.connect(target) as s:
            assert s.set_depth(0.006).state is hd.State.HOLDING


def test_a_console_script_whose_first_line_moves_runs():
    with simulator_process("--serial") as (target, _):
        out = subprocess.run([sys.executable, "-m", "host_driver.cli", "console", target],
                             input="depth 7.5\nstatus\n", text=True, capture_output=True,
                             timeout=60)
    assert out.returncode == 0, out.stderr
    assert "HOLDING" in out.stdout and "depth=7.5" in out.stdout


def test_a_fault_during_homing_is_a_device_fault_and_connect_still_succeeds():
    board = open_board()
    board.simulator.plant.load.jam_at = 0.5e-3  # homing cannot find the home: JAM
    with hd.connect("sim:", board=board) as s:
        with pytest.raises(hd.DeviceFault) as err:
            s.set_depth(0.006)
        assert err.value.names == ["JAM"]
    with hd.connect("sim:", board=board) as s:  # a latched fault: connect, read, clear
        assert s.status().faults == hd.Fault.JAM


def test_the_readme_python_example_runs_as_written():
    block = re.search(r"```python\n(import host_driver as hd\n.*?)```", README.read_text(),
                      re.S).group(1)
    code = re.sub(r'hd\.connect\("[^"]*"\)', 'hd.connect("sim:")', block)
    assert code != block  # only the target is replaced
    exec(compile(code, "README.md", "exec"), {})


def test_status_is_one_snapshot_or_a_link_timeout():
    """A reply group that lost a part is never completed from an older group."""
    board = open_board()
    with hd.connect("sim:", board=board) as s:
        s.wait_ready()
        original = board.read

        def lose_motion() -> list[bytes]:  # every StatusMotion is lost on the way
            return [c for c in original()
                    if not any(isinstance(m, p.StatusMotion) for m in p.Deframer().feed(c))]
        board.read = lose_motion
        with pytest.raises(hd.LinkTimeout):
            s.status()


@pytest.mark.parametrize("target, options", [
    ("sim:", {"sheet": "E", "colour": "red"}),
    ("/dev/null", {"baud": 9600}),
])
def test_connect_options_a_transport_does_not_take_are_named(target, options):
    with pytest.raises(hd.InvalidArgument) as err:
        hd.connect(target, **options)
    assert ("colour" if "colour" in options else "baud") in str(err.value)


def test_limits_come_from_the_board():
    with hd.connect("sim:") as s:
        s.wait_ready()
        assert s.stroke_limit == pytest.approx(s.get_param("stroke_limit"))
        with pytest.raises(hd.InvalidArgument):
            s.set_displacement(s.stroke_limit + 1e-4)
        with pytest.raises(hd.InvalidArgument):
            s.set_depth(0.005, speed=p.params.lookup("speed_limit").maximum * 1.01)


def test_a_lost_port_keeps_its_cause():
    from host_driver.transports.serial_link import SerialLink
    link = SerialLink("loop://")
    link.port.close()
    with pytest.raises(hd.LinkLost) as err:
        link.send(p.Heartbeat(0))
    assert err.value.__cause__ is not None


def test_bench_with_real_instruments_prints_its_table(capsys):
    """Real instruments measure no width or depth: the table prints '-' there."""
    from hil_stubs.cli import _print_results
    _print_results([{"sheet": "E", "kx": 170.0, "table_kx": 171.78, "ky": 9.0,
                     "table_ky": 9.25, "loocv_mae": 0.05, "width_mae": None,
                     "width_r2": None, "depth_mae": None, "depth_r2": None}])
    out = capsys.readouterr().out
    assert "E" in out and " - " in out and "worst LOOCV MAE 0.050 N" in out
