"""The console (piped script, and a real terminal through pexpect) and the demo."""
from __future__ import annotations

import subprocess
import sys

import pexpect

from sim_process import sim_process

KIRISPOON = [sys.executable, "-m", "host_driver.cli"]


def test_console_runs_a_piped_script_and_reports_mm():
    with sim_process("--serial") as (target, _):
        script = "info\nhome\ndepth 5\nstatus\nparam get open_depth\nparam set grip_force 0.5\n"
        out = subprocess.run(KIRISPOON + ["console", target], input=script, text=True,
                             capture_output=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "sheet E" in out.stdout
    assert "depth=5.0" in out.stdout or "depth=4.9" in out.stdout
    assert "open_depth = 3 mm" in out.stdout
    assert "grip_force = 0.5 N" in out.stdout


def test_console_script_stops_non_zero_at_the_first_error():
    with sim_process("--serial") as (target, _):
        out = subprocess.run(KIRISPOON + ["console", target],
                             input="home\ndepth 99\nstatus\n", text=True, capture_output=True,
                             timeout=60)
    assert out.returncode == 1
    assert "error on line 2: InvalidArgument" in out.stderr
    assert "> status" not in out.stdout  # nothing after the error ran


def test_console_in_a_real_terminal():
    with sim_process("--serial") as (target, _):
        import os
        env = dict(os.environ, PROMPT_TOOLKIT_NO_CPR="1")
        child = pexpect.spawn(sys.executable, ["-m", "host_driver.cli", "console", target],
                              encoding="utf-8", timeout=20, dimensions=(40, 120), env=env)
        try:
            child.expect("kirispoon>")
            child.sendline("home")
            child.expect("READY")
            child.expect("kirispoon>")
            child.send("sta")
            child.expect("sta")          # the prompt has redrawn with the typed text
            child.send("\t")             # tab completion
            child.expect("tus")
            child.send("\r")
            child.expect("faults=NONE")
            child.expect("kirispoon>")
            child.sendline("depth abc")
            child.expect("must be a number")
            child.expect("kirispoon>")
            child.sendline("help")  # its first line on a line of its own, not the prompt's
            child.expect(r"\n(?:\x1b\[[0-9;?]*[A-Za-z]|\r)*open +spoon shape")
            child.expect("help \\| quit")
            child.expect("kirispoon>")
            child.sendline("quit")
            child.expect(pexpect.EOF)
        finally:
            child.close(force=True)


def test_demo_runs_end_to_end(tmp_path):
    png = tmp_path / "demo.png"
    out = subprocess.run(KIRISPOON + ["demo", "--plot", str(png)], text=True,
                         capture_output=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for step in ("home", "open (spoon shape)", "close on the food", "set_depth 8 mm"):
        assert step in out.stdout
    close_row = next(l for l in out.stdout.splitlines() if l.startswith("close on the food"))
    squeeze = float(close_row.split()[-2])
    assert 0 < squeeze <= 0.66
    assert png.stat().st_size > 10_000


def test_kirispoon_scene_json_and_list():
    import json
    out = subprocess.run(KIRISPOON + ["scene", "step-depth", "--json"], text=True,
                         capture_output=True, timeout=120)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["scene"] == "step-depth" and data["metrics"]["settle_time_s"] <= 0.8
    listing = subprocess.run(KIRISPOON + ["scene", "--list"], text=True, capture_output=True)
    assert "grasp-almond" in listing.stdout


def test_sheet_plot_writes_a_png(tmp_path):
    png = tmp_path / "sheet.png"
    out = subprocess.run(KIRISPOON + ["sheet-plot", "--sheet", "E", "--out", str(png)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert png.stat().st_size > 10_000


def test_the_simulator_serves_the_next_host_after_one_leaves():
    import host_driver as hd
    with sim_process("--serial") as (target, proc):
        for _ in range(3):
            with hd.connect(target, reply_timeout=0.2) as spoon:
                assert spoon.identify().node_id == 1
        assert proc.poll() is None
