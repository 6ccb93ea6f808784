"""Scenes end to end over real transports: ``kirispoon sim`` in a subprocess (paced, run at
4x real time to keep the tests short), the driver over a pty or SLCAN, hil_stubs instruments.
Waits poll the board's status until a condition holds, with a deadline; none sleeps."""
from __future__ import annotations

import os
import signal
import time

import pytest

import host_driver as hd
from hil_stubs.link_faults import FaultProfile, SerialFaultProxy
from hil_stubs.power import ProcessPowerSwitch
from protocol import params as regmap
from sim_process import sim_process


def poll(spoon, pred, deadline_s=5.0):
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        try:
            st = spoon.status()
        except hd.KiriSpoonError:
            continue
        if pred(st):
            return st
    raise AssertionError("condition not reached")


@pytest.mark.parametrize("food", ["grape", "cheese", "sausage", "almond"])
def test_grasp_each_study_food_over_a_pty(food):
    with sim_process("--serial", "--food", food, "--speed", "4") as (target, _):
        with hd.connect(target, reply_timeout=0.2, heartbeat_period=0.02) as spoon:
            # at 4x a 0.5 s watchdog is 0.125 s of wall time: a loaded CI host can stall longer
            spoon.set_param("watchdog_timeout", 2.0)
            spoon.wait_ready()
            spoon.open()
            st = spoon.close()
            assert st.contact and st.active_limit is hd.ActiveLimit.GRIP
            # (the settled grip's squeeze within 0.15 N of grip_force; status read as the
            # grip turns HOLDING, within 0.1 N of it: tests/test_grip_force.py)
            assert abs(st.grip_force - regmap.lookup("grip_force").default) <= 0.15


def test_grasp_over_slcan():
    with sim_process("--slcan", "--food", "grape", "--speed", "4") as (target, _):
        with hd.connect(target, reply_timeout=0.3, heartbeat_period=0.02) as spoon:
            spoon.set_param("watchdog_timeout", 2.0)
            spoon.wait_ready()
            assert spoon.close().contact


def test_injector_cuts_the_link_and_the_watchdog_trips():
    with sim_process("--serial", "--speed", "4") as (target, _):
        up, down = FaultProfile(), FaultProfile()
        proxy = SerialFaultProxy(target, up, down)
        try:
            with hd.connect(proxy.name, reply_timeout=0.2, heartbeat_period=0.02) as spoon:
                # 1.5 s: a loaded host's stalls (0.375 s of wall time at 4x) do not trip it,
                # the unplug below does
                spoon.set_param("watchdog_timeout", 1.5)
                spoon.wait_ready()
                spoon.set_depth(5e-3)
                up.cut = down.cut = True           # unplug
                # retries for 3 s of wall time: 12 s of board time at 4x. The paced board
                # drops time it falls behind by (a quarter second at a time), so a loaded
                # host gives it less: 0.6 s of wall time once passed as under the 1.5 s
                unplugged = time.monotonic() + 3.0
                while time.monotonic() < unplugged:
                    with pytest.raises(hd.LinkTimeout):
                        spoon.status()
                up.cut = down.cut = False          # plug back in
                st = poll(spoon, lambda s: "WATCHDOG" in str(s.faults))
                assert st.state is hd.State.FAULT and st.depth == pytest.approx(5e-3, abs=0.2e-3)
                spoon.clear_faults()
                assert spoon.status().state is hd.State.HOLDING
        finally:
            proxy.close()


def test_string_break_over_a_pty_is_its_fault():
    with sim_process("--serial", "--speed", "4") as (target, proc):
        with hd.connect(target, reply_timeout=0.2, heartbeat_period=0.02) as spoon:
            spoon.set_param("watchdog_timeout", 2.0)  # (a loaded host: see the grasp test)
            spoon.wait_ready()
            spoon.set_depth(8e-3)
            os.kill(proc.pid, signal.SIGUSR2)  # the bench snaps the string
            st = poll(spoon, lambda s: s.state is hd.State.FAULT)
            assert "STRING_BREAK" in str(st.faults)


def test_power_cycle_keeps_saved_parameters(tmp_path):
    flash = tmp_path / "flash.bin"
    with sim_process("--serial", "--speed", "4", "--params", str(flash)) as (target, proc):
        with hd.connect(target, reply_timeout=0.2, heartbeat_period=0.02) as spoon:
            spoon.set_param("watchdog_timeout", 2.0)  # (a loaded host: saved with the rest)
            spoon.wait_ready()
            spoon.set_param("open_depth", 4.2e-3)
            spoon.save_params()
            spoon.set_param("grip_force", 0.25)  # not saved: lost in the power cycle
            ProcessPowerSwitch(proc.pid).cycle()
            poll(spoon, lambda s: s.state is hd.State.HOMING or s.cycle < 20_000)
            spoon.wait_ready()
            assert spoon.get_param("open_depth") == pytest.approx(4.2e-3)
            assert spoon.get_param("grip_force") == pytest.approx(
                regmap.lookup("grip_force").default)


def test_corrupt_parameter_image_means_defaults_and_params_corrupt(tmp_path):
    flash = tmp_path / "flash.bin"
    flash.write_bytes(b"KSP1" + os.urandom(300))
    with sim_process("--serial", "--speed", "4", "--params", str(flash)) as (target, _):
        with hd.connect(target, reply_timeout=0.2, heartbeat_period=0.02) as spoon:
            spoon.set_param("watchdog_timeout", 2.0)  # (a loaded host: see the grasp test)
            st = spoon.wait_ready()
            assert "PARAMS_CORRUPT" in str(st.faults)
            assert spoon.get_param("grip_force") == pytest.approx(regmap.lookup("grip_force").default)
            with pytest.raises(hd.CommandRejected, match="CAUSE_PRESENT"):
                spoon.clear_faults()
            spoon.save_params()
            spoon.clear_faults()
            assert spoon.status().faults == hd.Fault.NONE
