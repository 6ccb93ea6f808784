"""Reliability: a lossy link and bad API input (the API as a state machine against the
plant's truth is tests/test_firmware_truth.py)."""
from __future__ import annotations

import math

import pytest

import host_driver as hd
from hil_stubs.reports.bench_reliability import lossy_can_link, lossy_link


def test_lossy_link_every_command_once_or_an_error():
    """1 % byte corruption, 1 % frame loss, 0.5 % duplication, both ways, 2000 commands here
    (10 000 in ``kirispoon report reliability``)."""
    r = lossy_link(2000, seed=7)
    # walked in order: an acked command ran exactly once, a failed one at most once, and
    # nothing ran that the host did not send
    assert r["exactly_once"]
    counts = r["faults_injected"]["to_board"]
    assert counts["corrupted"] > 100 and counts["dropped"] > 10 and counts["duplicated"] > 5
    assert r["timed_out"] < 20


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1e-3, 1.0, "x", None, [1]])
def test_bad_api_input_is_named_and_changes_nothing(bad):
    with hd.connect("sim:") as spoon:
        spoon.wait_ready()
        before = spoon.status()
        for call in (spoon.set_depth, spoon.set_displacement):
            with pytest.raises(hd.InvalidArgument):
                call(bad)
        with pytest.raises(hd.InvalidArgument):
            spoon.set_param("grip_force", bad if bad != 1.0 else 99.0)
        after = spoon.status()
        assert after.state is before.state and after.target_depth == before.target_depth
        assert abs(after.dx - before.dx) < 1e-6  # nothing moved (sub-um creep aside)


def test_lossy_can_link_every_command_once_or_an_error():
    """The same faults (plus reordering) on CAN frames, over the in-process virtual bus."""
    r = lossy_can_link(300, seed=1)
    assert r["exactly_once"]
    assert r["faults_injected"]["to_board"]["corrupted"] > 0
