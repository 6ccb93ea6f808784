"""Reliability measurements for ``kirispoon report reliability``.

* lossy link: N commands through 1 % byte corruption, 1 % frame loss, 0.5 % duplication on
  the embedded simulator's serial stream (simulated time): executed once, timed out, or lost;
* wire fuzz over a real pty to ``kirispoon sim --serial``: random and mutated frames, then the
  board must still answer and its state must be unchanged;
* persistence: a power loss at every byte offset of a parameter save.
"""
from __future__ import annotations

import random
import subprocess
import sys
import time

import host_driver as hd
import protocol as p
from firmware_model.embedded import open_board
from firmware_model.firmware.param_store import Flash, ParamStore, encode_image
from hil_stubs.link_faults import FaultProfile, FaultyBoard
from hil_stubs.progress import Progress
from protocol import params as regmap


def lossy_link(n: int = 10_000, seed: int = 7) -> dict:
    prof = dict(corrupt_byte=0.01, drop_frame=0.01, duplicate_frame=0.005)
    board = FaultyBoard(open_board(), FaultProfile(seed=seed, **prof),
                        FaultProfile(seed=seed + 1, **prof))
    spoon = hd.connect("sim:", board=board, retries=4)
    spoon.wait_ready()
    ep = board.simulator.endpoint
    calls = []
    original = ep._execute
    ep._execute = lambda m: (calls.append(m), original(m))
    acked = timed_out = 0
    worst = 0.0
    with Progress("lossy link", 10) as prog:
        for k in range(n):
            t0 = board.time
            try:
                spoon.set_param("grip_force", round(0.1 + (k % 200) * 0.01, 6))
                acked += 1
            except hd.LinkTimeout:
                timed_out += 1
            worst = max(worst, board.time - t0)
            if (k + 1) % (n // 10) == 0:
                prog.step()
    executed = sum(1 for m in calls if isinstance(m, p.SetParam))
    return {"commands": n, "acked": acked, "timed_out": timed_out, "executed": executed,
            "duplicate_executions": max(0, executed - acked - timed_out),
            "longest_call_s": worst, "call_timeout_s": spoon.retries * spoon.reply_timeout,
            "faults_injected": {"to_board": board.to_board.counts,
                                "from_board": board.from_board.counts}}


def wire_fuzz(n: int = 100_000, seed: int = 3) -> dict:
    proc = subprocess.Popen([sys.executable, "-m", "firmware_model", "sim", "--serial",
                             "--speed", "1"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True)
    try:
        target = proc.stdout.readline().strip()
        with hd.connect(target, reply_timeout=0.2) as spoon:
            spoon.wait_ready()
            before = spoon.status()
            rng = random.Random(seed)
            seeds = [p.encode(m)[:-1] for m in (p.SetDepth(1, 0.008, 0.0), p.Home(2),
                                                p.SetParam(3, 0x01, 9.0), p.Reboot(4))]
            import serial
            raw = serial.serial_for_url(target, timeout=0)
            with Progress("wire fuzz", 10) as prog:
                for i in range(n):
                    if i % 2:
                        f = bytearray(rng.choice(seeds))
                        f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
                        raw.write(bytes(f) + b"\x00")
                    else:
                        raw.write(rng.randbytes(rng.randint(1, 20)) + b"\x00")
                    if (i + 1) % (n // 10) == 0:
                        prog.step()
                        time.sleep(0.05)  # let the real-time board drain its input
            raw.close()
            time.sleep(0.5)
            after = spoon.status()
            alive = spoon.identify().protocol_version == p.PROTOCOL_VERSION
            hard = spoon.get_param("tension_hard_limit")
            rx_errors = spoon.get_param("rx_errors")
        return {"frames": n, "board_alive": alive and proc.poll() is None,
                "state_unchanged": after.state is before.state and
                abs(after.dx - before.dx) < 1e-5,
                "tension_hard_limit_N": hard, "rx_errors": rx_errors}
    finally:
        proc.terminate()
        proc.wait(5)
        proc.stdout.close()


def persistence() -> dict:
    store = ParamStore(Flash())
    store.boot()
    store.save()
    rw = {q.id: 0.0 for q in regmap.PARAMS if q.access is regmap.Access.RW}
    size = len(encode_image(rw, 1))
    bootable = 0
    for cut in range(size + 1):
        flash = Flash(data=bytearray(store.flash.data))
        trial = ParamStore(flash)
        trial.boot()
        trial.values[regmap.lookup("grip_force").id] = 0.9
        trial.save(stop_after=cut)
        bootable += ParamStore(flash).boot()
    return {"image_bytes": size, "cut_points": size + 1, "bootable_after_cut": bootable}


def run_all(quick: bool) -> dict:
    return {"lossy_link": lossy_link(1000 if quick else 10_000),
            "wire_fuzz_pty": wire_fuzz(10_000 if quick else 100_000),
            "persistence": persistence()}
