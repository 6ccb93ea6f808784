"""What a board must do for the driver, tested the same way on two boards that share no code:
the Python model behind a pty (``kirispoon sim --serial``) and the C mini board
(``protocol/c/examples/mini_board.c``, built here with the system C compiler on the
generated protocol library). SPEC.md ("Writing a board") lists the contract.

Both boards run on their own wall clock in their own process, so the silence that trips
the watchdog is real time here.
"""
from __future__ import annotations

import shutil
import subprocess
import time
from contextlib import contextmanager

import pytest

import host_driver as hd
import protocol as p
from protocol import codegen
from sim_process import sim_process

CC = shutil.which("cc")


@contextmanager
def _mini_board(build_dir):
    exe = build_dir / "mini_board"
    subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror",
                    str(codegen.C_DIR / "examples" / "mini_board.c"), str(codegen.SOURCE),
                    "-o", str(exe)], check=True, capture_output=True)
    proc = subprocess.Popen([str(exe)], stdout=subprocess.PIPE, text=True)
    try:
        yield proc.stdout.readline().strip()
    finally:
        proc.terminate()
        proc.wait(timeout=5)
        proc.stdout.close()


@pytest.fixture(params=["python model", "C mini board"])
def board(request, tmp_path):
    if request.param == "python model":
        with sim_process("--serial") as (target, _):
            yield target
    else:
        if CC is None:
            pytest.skip("no C compiler (cc) on this machine: the mini board cannot be "
                        "built (issue #19: skip, with that reason)")
        with _mini_board(tmp_path) as target:
            yield target


def test_a_board_meets_the_drivers_contract(board):
    with hd.connect(board, reply_timeout=0.2) as spoon:
        info = spoon.identify()
        assert info.protocol_version == p.PROTOCOL_VERSION and info.sheet == "E"
        spoon.wait_ready(timeout=10.0)
        told = spoon.state_events
        st = spoon.set_depth(5e-3, timeout=5.0)
        assert st.state is hd.State.HOLDING and abs(st.depth - 5e-3) <= 50e-6, st
        assert spoon.state_events > told  # (the move told its states: StateEvent)
        # the board itself refuses a depth past its limit, whatever the host believes
        limit = spoon.depth_limit
        spoon.depth_limit = 0.1
        with pytest.raises(hd.CommandRejected) as exc:
            spoon.set_depth(limit + 5e-3)
        assert exc.value.reason is hd.NackReason.OUT_OF_RANGE
        st = spoon.status()
        assert st.state is hd.State.HOLDING and abs(st.depth - 5e-3) <= 50e-6, st
        assert spoon.set_param("watchdog_timeout", 0.2) == pytest.approx(0.2)
    # both boards run on their own wall clock, in another process: 0.6 s of host silence
    # is three of their 0.2 s watchdog periods
    time.sleep(0.6)  # real-time: the board under test keeps its own clock
    with hd.connect(board, reply_timeout=0.2) as spoon:
        st = spoon.status()
        assert hd.Fault.WATCHDOG in st.faults and st.state is hd.State.FAULT, st
        spoon.clear_faults()
        assert hd.Fault.WATCHDOG not in spoon.status().faults
