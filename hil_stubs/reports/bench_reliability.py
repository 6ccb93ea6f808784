"""Reliability measurements for ``kirispoon report reliability``.

* lossy link: N commands through 1 % byte corruption, 1 % frame loss, 0.5 % duplication on
  the embedded simulator's serial stream (simulated time): executed once, timed out, or lost;
* wire fuzz over a real pty to ``kirispoon sim --serial``: random and mutated frames, then the
  board must still answer and its state must be unchanged;
* persistence: a power loss at every byte offset of a parameter save;
* truth sequences: random command and event sequences on the embedded simulator, the board
  held to the plant's truth every tick (:mod:`hil_stubs.reports.truth_sequences`), with each
  failure's shrunk reproduction.
"""
from __future__ import annotations

import random
import time
from pathlib import Path

import host_driver as hd
from host_driver.demo import simulator_process
import protocol as p
from firmware_model.serve.embedded_board import open_board
from firmware_model.firmware.param_store import Flash, ParamStore, encode_image
from hil_stubs.link_faults import FaultProfile, FaultyBoard
from hil_stubs.progress import Progress
from protocol import params as regmap


def _exactly_once(outcomes: list[tuple[float, bool]], executed: list[float]) -> bool:
    """Walk host outcomes and board executions in order: every acknowledged command ran
    exactly once, a timed-out one at most once, and nothing ran that was not sent
    (neighbouring values differ, so the walk is exact)."""
    i = 0
    for value, acked in outcomes:
        if i < len(executed) and abs(executed[i] - value) < 1e-6:
            i += 1
        elif acked:
            return False
    return i == len(executed)


def _command_run(spoon, endpoint, n: int, clock, label: str) -> dict:
    """``n`` grip_force writes (values cycling through 200 levels) through ``spoon``,
    counting what the host saw and what ``endpoint`` executed."""
    calls: list = []
    endpoint.on_execute = calls.append
    outcomes, worst = [], 0.0
    with Progress(label, 10) as prog:
        for k in range(n):
            value = round(0.1 + (k % 200) * 0.01, 6)
            t0 = clock()
            try:
                spoon.set_param("grip_force", value)
                outcomes.append((value, True))
            except hd.LinkTimeout:
                outcomes.append((value, False))
            worst = max(worst, clock() - t0)
            if (k + 1) % max(1, n // 10) == 0:
                prog.step()
    executed = [round(m.value, 6) for m in calls if isinstance(m, p.SetParam)]
    acked = sum(1 for _, ok in outcomes if ok)
    return {"commands": n, "acked": acked, "timed_out": n - acked, "executed": len(executed),
            "duplicate_executions": max(0, len(executed) - n),
            "exactly_once": _exactly_once(outcomes, executed), "longest_call_s": worst,
            "call_timeout_s": spoon.retries * spoon.reply_timeout}


def lossy_link(n: int = 10_000, seed: int = 7) -> dict:
    """1 % byte corruption, 1 % frame loss and 0.5 % duplication each way on the embedded
    board's serial stream (simulated time)."""
    def profile(seed: int) -> FaultProfile:
        return FaultProfile(corrupt_byte=0.01, drop_frame=0.01, duplicate_frame=0.005,
                            seed=seed)
    board = FaultyBoard(open_board(), profile(seed), profile(seed + 1))
    spoon = hd.connect("sim:", board=board, retries=4)
    spoon.wait_ready()
    out = _command_run(spoon, board.simulator.endpoint, n, lambda: board.time, "lossy link")
    out["faults_injected"] = {"to_board": board.to_board.counts,
                              "from_board": board.from_board.counts}
    return out


def lossy_can_link(n: int = 10_000, seed: int = 1) -> dict:
    """The same fault rates (plus 0.5 % reordering) on CAN frames over an in-process virtual
    bus, the board paced at 4x real time. A corrupted CAN frame is a lost one (the
    controller's CRC), so corruption shows as loss here."""
    import os
    import threading

    import can

    from firmware_model.serve.os_ports import CanBusPort
    from firmware_model.serve.server import Server, ServerOptions
    from hil_stubs.link_faults import FaultyCanBus
    from host_driver.client import KiriSpoon
    from host_driver.transports.can_link import CanLink
    channel = f"lossy-{os.getpid()}-{seed}"
    server = Server(ServerOptions(port="can", node_id=1, speed=4.0),
                    port=CanBusPort(can.Bus(interface="virtual", channel=channel)))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        link = CanLink("virtual", channel)

        def profile(seed: int) -> FaultProfile:
            return FaultProfile(corrupt_byte=0.01, drop_frame=0.01, duplicate_frame=0.005,
                                delay_frame=0.005, seed=seed)
        faulty = FaultyCanBus(link.bus, profile(seed), profile(seed + 1))
        link.bus = faulty
        spoon = KiriSpoon(link, reply_timeout=0.05, retries=4, heartbeat_period=0.02)
        spoon.handshake()
        out = _command_run(spoon, server.sim.endpoint, n, time.monotonic, "lossy CAN link")
        out["faults_injected"] = {"to_board": faulty.to_board.counts,
                                  "from_board": faulty.from_board.counts}
        spoon.disconnect()
        return out
    finally:
        server.stop()
        thread.join(5)
        server.close()


def pty_soak(seconds: float = 60.0) -> dict:
    """1 kHz telemetry and 100 Hz commands over a real pty to the paced simulator, in wall
    time: gaps, command latency percentiles, peak-RSS growth of this (host) process."""
    import resource
    with simulator_process("--serial") as (target, _), \
            hd.connect(target, reply_timeout=0.2) as spoon:
        spoon.wait_ready()
        spoon.on_telemetry(lambda s: None)
        spoon.set_telemetry_rate(1000)
        time.sleep(1.0)  # warm-up (wall clock: this is a real-time link)
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        lat = []
        depths = (2e-3, 4e-3, 6e-3, 8e-3)
        end = time.monotonic() + seconds
        k = 0
        with Progress("pty soak", int(seconds)) as prog:
            next_tick = time.monotonic()
            mark = time.monotonic() + 1.0
            while time.monotonic() < end:
                t0 = time.perf_counter()
                spoon.set_depth(depths[(k // 50) % 4], wait=False)
                lat.append(time.perf_counter() - t0)
                k += 1
                next_tick += 0.01
                time.sleep(max(0.0, next_tick - time.monotonic()))
                if time.monotonic() >= mark:
                    mark += 1.0
                    prog.step(f"{k} commands")
        spoon.set_telemetry_rate(0)
        grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base
        lat.sort()
        return {"wall_seconds": seconds, "commands": k, "telemetry_gaps":
                spoon.telemetry_gaps, "memory_growth_bytes": grown,
                "latency_s": {"p50": lat[len(lat) // 2], "p99": lat[int(0.99 * len(lat))],
                              "max": lat[-1]}}


def wire_fuzz(n: int = 100_000, seed: int = 3) -> dict:
    with simulator_process("--serial") as (target, proc), \
            hd.connect(target, reply_timeout=0.2) as spoon:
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


def slcan_fuzz(n: int = 100_000, seed: int = 4) -> dict:
    """Random SLCAN lines, random frames on the board's ids and mutated valid frames, to an
    emulated SLCAN adapter on a pty; then python-can must still talk to the board."""
    with simulator_process("--slcan") as (target, proc):
        channel = target.removeprefix("can:slcan:").split("?")[0]
        import serial
        raw = serial.serial_for_url(channel, timeout=0)
        raw.write(b"S6\rO\r")
        rng = random.Random(seed)
        valid = [p.encode_can(m) for m in (p.SetDepth(1, 0.004, 0.0), p.Home(2),
                                            p.SetParam(3, 0x01, 9.0), p.Reboot(4))]
        with Progress("slcan fuzz", 10) as prog:
            for i in range(n):
                kind = i % 3
                if kind == 0:
                    line = rng.randbytes(rng.randint(1, 30)).replace(b"\r", b"") + b"\r"
                elif kind == 1:
                    can_id = (1 << 6) | rng.randrange(64)
                    data = rng.randbytes(rng.randint(0, 8))
                    line = f"t{can_id:03X}{len(data)}{data.hex().upper()}\r".encode()
                else:
                    can_id, data = rng.choice(valid)
                    d = bytearray(data)
                    if d:
                        d[rng.randrange(len(d))] ^= 1 << rng.randrange(8)
                    line = f"t{can_id:03X}{len(d)}{bytes(d).hex().upper()}\r".encode()
                raw.write(line)
                if (i + 1) % (n // 10) == 0:
                    prog.step()
                    time.sleep(0.05)  # the real-time board drains its input
            raw.write(b"C\r")
        raw.close()
        time.sleep(0.3)
        with hd.connect(target, reply_timeout=0.3) as spoon:
            st = spoon.status()
            return {"lines": n, "board_alive": proc.poll() is None,
                    "answers_after": spoon.identify().protocol_version == p.PROTOCOL_VERSION,
                    "tension_hard_limit_N": spoon.get_param("tension_hard_limit"),
                    "state_after": str(st.state), "faults_after": str(st.faults)}


def soak(sim_seconds: float = 600.0) -> dict:
    """1 kHz telemetry and 100 Hz commands on the embedded board (simulated time): gaps,
    memory growth (peak resident set, after a warm-up second), command latency percentiles
    in board time."""
    import resource
    spoon = hd.connect("sim:")
    spoon.wait_ready()
    got = []
    spoon.on_telemetry(lambda s: got.append(s.counter))
    spoon.set_telemetry_rate(1000)
    spoon.link.step(1.0)  # warm-up: the queues fill to their bounds
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    lat = []
    depths = (2e-3, 4e-3, 6e-3, 8e-3)
    steps = int(sim_seconds * 100)
    with Progress("soak", 10) as prog:
        for k in range(steps):
            t0 = spoon.link.now()
            spoon.set_depth(depths[(k // 50) % 4], wait=False)
            lat.append(spoon.link.now() - t0)
            spoon.link.step(max(0.0, 0.01 - (spoon.link.now() - t0)))
            if k % 1000 == 0:
                del got[:-10]  # the sink keeps only the tail; growth is the driver's own
            if (k + 1) % (steps // 10) == 0:
                prog.step()
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base
    lat.sort()
    gaps = spoon.telemetry_gaps
    spoon.disconnect()
    return {"sim_seconds": sim_seconds, "commands": steps, "telemetry_gaps": gaps,
            "memory_growth_bytes": grown,
            "latency_board_s": {"p50": lat[len(lat) // 2], "p99": lat[int(0.99 * len(lat))],
                                "max": lat[-1]}}


def bad_input_table() -> list[dict]:
    """Each bad call, the error it raised, and whether anything changed on the board."""
    cases = [("set_depth(nan)", "set_depth", (float("nan"),)),
             ("set_depth(inf)", "set_depth", (float("inf"),)),
             ("set_depth(-1 mm)", "set_depth", (-1e-3,)),
             ("set_depth(20 mm, too deep)", "set_depth", (0.02,)),
             ("set_depth('5')", "set_depth", ("5",)),
             ("set_param(current_limit, 3 A)", "set_param", ("current_limit", 3.0)),
             ("set_param(tension_hard_limit, 9 N)", "set_param", ("tension_hard_limit", 9.0)),
             ("set_param(warp, 1)", "set_param", ("warp", 1.0)),
             ("set_telemetry_rate(5000)", "set_telemetry_rate", (5000,))]
    rows = []
    board = open_board()
    with hd.connect("sim:", board=board) as spoon:
        spoon.wait_ready()
        for label, name, args in cases:
            before = spoon.status()
            try:
                getattr(spoon, name)(*args)
                err = "none"
            except hd.KiriSpoonError as exc:
                err = type(exc).__name__
            after = spoon.status()
            rows.append({"case": label, "error": err,
                         "changed": after.state is not before.state or
                         abs(after.dx - before.dx) > 1e-6})
        sim = board.simulator
        sim.plant.string.broken = True
        spoon.set_depth(8e-3, wait=False)
        spoon.link.step(0.8)  # (the break shows once the sheet's model force passes 0.5 N)
        try:
            spoon.set_depth(4e-3)
            err = "none"
        except hd.KiriSpoonError as exc:
            err = f"{type(exc).__name__} {getattr(exc, 'reason', '')}"
        rows.append({"case": "set_depth while faulted", "error": err, "changed": False})
    s = hd.connect("sim:")
    s.disconnect()
    try:
        s.status()
        err = "none"
    except hd.KiriSpoonError as exc:
        err = type(exc).__name__
    rows.append({"case": "status() after disconnect", "error": err, "changed": False})
    return rows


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


#: the truth sequences of a full report, by fidelity: the reduced order runs the firmware's
#: own 1 kHz code faster than the default (most of the report's time is these: the
#: campaign's progress line gives the rate); the default, 10 kHz current loop and PWM-cycle
#: plant included, catches what only it shows (a single count edge ringing the encoder's
#: PLL as pull-back is one)
TRUTH_SEQUENCES = {"reduced": 10_000, "default": 1_000}


def detector_margins(*runs: dict) -> list[dict]:
    """Each detector's peak statistic in ordinary use over ``runs`` (the move matrix's and
    the truth sequences' summaries), as a fraction of its threshold, per tick and over its
    debounce (:mod:`firmware_model.sim.margins`), its margin (from the debounced peak: the
    distance to a false fault), where that peak was, and its latency on its real fault by
    case (:mod:`.detector_latency`)."""
    from firmware_model.firmware.detector_registry import REGISTRY
    from .detector_latency import measure
    latency = measure()
    rows = []
    for spec in REGISTRY:
        name = spec.detector.value
        top = max((r["margins"][name] for r in runs), key=lambda row: row["debounced"])
        rows.append({"detector": name, "peak": max(r["margins"][name]["peak"] for r in runs),
                     "debounced": top["debounced"], "margin": 1.0 - top["debounced"],
                     "latency_s": latency[spec.detector], "where": top["where"],
                     "statistic": spec.statistic})
    return rows


#: feeding sessions of a full report (20 bites, about 70 ordinary moves, each): 35 000
#: moves of ordinary use at the factory registers, the reliability goal's workload
FEEDING_SESSIONS = 500


def run_all(quick: bool, scheduler: str | None = None, results: Path | None = None) -> dict:
    """Every measurement; the campaign's part (the truth sequences, the move matrix, the
    feeding sessions: :func:`hil_stubs.campaign.campaign_jobs`) on this machine's cores or
    on the dask scheduler at ``scheduler``, its results kept in the file ``results`` (a
    rerun resumes it)."""
    from hil_stubs.campaign import campaign_jobs, run_campaign, run_on_scheduler, summarize
    jobs = campaign_jobs(quick)
    parts = summarize(jobs, run_on_scheduler(jobs, scheduler, results) if scheduler
                      else run_campaign(jobs, results=results))
    return {**parts, "detector_margins": detector_margins(*parts.values()),
            "lossy_link": lossy_link(1000 if quick else 10_000),
            "lossy_can_link": lossy_can_link(300 if quick else 10_000),
            "wire_fuzz_pty": wire_fuzz(10_000 if quick else 1_000_000),
            "wire_fuzz_slcan": slcan_fuzz(3_000 if quick else 1_000_000),
            "soak": soak(10.0 if quick else 600.0),
            "soak_pty": pty_soak(3.0 if quick else 60.0),
            "bad_input": bad_input_table(),
            "persistence": persistence()}
