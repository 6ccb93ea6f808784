"""``kirispoon record TARGET --out run.mcap``: a board's telemetry and status group as MCAP,
from any target the driver reaches (a pty, ``socket://``, SLCAN, ``sim:``).

Topics are ``/board/<Message>``, one per protocol message with its JSON schema
(:mod:`protocol.json_schema`): ``Telemetry`` at ``--rate`` Hz and the four status messages
at 10 Hz. ``--profile ros2`` writes standard ROS 2 messages instead (:mod:`protocol.ros2`):
the depth at ``--rate`` Hz, the pull as a JointState and the diagnostics at the status
rate. Log times are the link's clock (ns): the host's monotonic clock on a port,
simulated time on ``sim:`` (so ``--seconds`` there is simulated seconds). The file is
finished whatever ends the recording: ``--seconds``, Ctrl-C, or a link that drops mid-run
(what arrived until then stays readable).
"""
from __future__ import annotations

import contextlib
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Iterator

from mcap.writer import Writer

import protocol as p
from protocol.json_schema import as_json, schema, topic
from protocol.ros2 import Ros2Log

from . import connect
from .client import KiriSpoon
from .errors import InvalidArgument, KiriSpoonError


class McapLog:
    """An MCAP file with one JSON channel per protocol message logged to it."""

    def __init__(self, path: Path | str, target: str):
        self.path = Path(path)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="kiri-spoon")
        self._writer.add_metadata("kirispoon", {"target": target,
                                                "protocol": str(p.PROTOCOL_VERSION)})
        self._channels: dict[type, int] = {}
        self.counts: dict[str, int] = {}
        self.gaps = 0  #: telemetry samples the link lost (by their sequence numbers)

    def log(self, msg: p.Message, stamp_ns: int) -> None:
        cls = type(msg)
        name = topic(cls)
        if cls not in self._channels:
            sid = self._writer.register_schema(f"kirispoon.{cls.__name__}", "jsonschema",
                                               json.dumps(schema(cls)).encode())
            self._channels[cls] = self._writer.register_channel(name, "json", sid)
        seq = self.counts.get(name, 0)
        self._writer.add_message(self._channels[cls], log_time=stamp_ns, data=as_json(msg),
                                 publish_time=stamp_ns, sequence=seq)
        self.counts[name] = seq + 1

    def log_status(self, messages: list[p.Message], stamp_ns: int) -> None:
        for msg in messages:
            self.log(msg, stamp_ns)

    @property
    def telemetry_count(self) -> int:
        return self.counts.get(topic(p.Telemetry), 0)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()


class Ros2RecordLog:
    """The same recording with the ``ros2`` profile (:class:`protocol.ros2.Ros2Log`)."""

    def __init__(self, path: Path | str, target: str):
        self._log = Ros2Log(path, hardware_id=target)
        self.counts = self._log.counts
        self.gaps = 0

    def log(self, msg: p.Message, stamp_ns: int) -> None:
        """A telemetry sample: its depth."""
        if isinstance(msg, p.Telemetry):
            self._log.depth(msg.depth, stamp_ns)

    def log_status(self, messages: list[p.Message], stamp_ns: int) -> None:
        self._log.status(messages, stamp_ns)

    @property
    def telemetry_count(self) -> int:
        return self.counts["/kirispoon/depth"]

    def close(self) -> None:
        self._log.close()


#: the profiles a recording is written in: JSON schemas (Foxglove), or ROS 2's
PROFILES: dict[str, type[McapLog] | type[Ros2RecordLog]] = {"json": McapLog,
                                                           "ros2": Ros2RecordLog}


@contextlib.contextmanager
def _ctrl_c_as_flag() -> Iterator[list[bool]]:
    """Ctrl-C sets ``flag[0]`` instead of raising, so the recording ends between two
    messages: a KeyboardInterrupt raised inside the MCAP writer's ``add_message`` left a
    chunk half written, and the finished file ended short (found under load by the suite).
    Outside the main thread, where no handler can be set, Ctrl-C raises as before."""
    flag = [False]
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum: int, frame: object) -> None:
        flag[0] = True
    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


def record(target: str, out: Path | str, rate: int = 1000, seconds: float | None = None,
           status_rate: float = 10.0, progress: bool = True, spoon: KiriSpoon | None = None,
           profile: str = "json") -> dict:
    """Record until ``seconds`` pass (None: until Ctrl-C or the link drops) in ``profile``
    (one of :data:`PROFILES`); returns ``{"counts", "telemetry_gaps", "seconds", "ended"}``.
    ``spoon``: an open connection to use instead of connecting to ``target``."""
    if profile not in PROFILES:
        raise InvalidArgument(f"profile must be one of {', '.join(PROFILES)}, not {profile!r}")
    own = spoon is None
    spoon = spoon or connect(target)
    log = PROFILES[profile](out, target)
    clock = spoon.link.now
    t0 = clock()
    try:
        with _ctrl_c_as_flag() as interrupted:
            ended = _record_loop(spoon, log, rate, seconds, status_rate, progress,
                                 interrupted)
    except KeyboardInterrupt:
        ended = "interrupted"
    except KiriSpoonError as exc:
        ended = f"link: {exc}"
    finally:
        log.close()
        if own:
            try:
                spoon.set_telemetry_rate(0)
            except KiriSpoonError:
                pass  # (the link is gone: nothing to switch off)
            spoon.disconnect()
    counts = {t: n for t, n in log.counts.items() if n}
    summary = {"counts": counts, "telemetry_gaps": log.gaps, "seconds": clock() - t0,
               "ended": ended}
    if progress:
        sys.stderr.write(f"record: wrote {out} in {summary['seconds']:.1f} s ({ended}): "
                         + ", ".join(f"{t} {n}" for t, n in counts.items())
                         + f"; {log.gaps} telemetry gaps\n")
    return summary


def _record_loop(spoon: KiriSpoon, log: McapLog | Ros2RecordLog, rate: int,
                 seconds: float | None,
                 status_rate: float, progress: bool, interrupted: list[bool]) -> str:
    """Log telemetry and status until ``seconds``, Ctrl-C (``interrupted[0]``) or a second
    without telemetry; returns how it ended."""
    clock = spoon.link.now
    t0 = clock()
    next_status = next_report = t0
    spoon.set_telemetry_rate(rate)
    for sample in spoon.telemetry(timeout=1.0):
        if interrupted[0]:
            return "interrupted"
        now = clock()
        log.gaps += sample.gap
        log.log(sample.message(), round(sample.time * 1e9))
        if now >= next_status and status_rate > 0:
            log.log_status(spoon.status().messages(), round(clock() * 1e9))
            next_status = now + 1.0 / status_rate
        if progress and now >= next_report:
            done = log.telemetry_count
            sys.stderr.write(f"record: {now - t0:6.1f} s, {done} telemetry, "
                             f"{log.gaps} gaps\n")
            next_report = now + 1.0
        if seconds is not None and now - t0 >= seconds:
            return "time"
    return "interrupted" if interrupted[0] else "silence"  # (no telemetry for a second)
