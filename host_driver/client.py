"""The KiriSpoon API that robot code calls. SI units throughout (metres, newtons, amperes).

* Every call has a finite timeout. A request whose reply is lost is re-sent with the *same*
  sequence number; the board answers a repeat from its reply cache without executing it
  again, so a retried command runs once.
* While connected the driver sends a heartbeat every ``heartbeat_period`` (0.1 s), which
  feeds the board's watchdog (0.5 s by default). Only a real loss of the link trips it; then
  the board latches WATCHDOG and holds the shape with tension capped at
  ``hold_tension_limit``. Leaving the ``with`` block stops the heartbeat, so the board shows
  WATCHDOG some 0.5 s later: ``clear_faults()`` after the next ``connect()``.
* Thread-safe: requests are serialised by one lock; one I/O thread per link receives.
"""
from __future__ import annotations

import numbers
import queue
import threading
import dataclasses
from dataclasses import dataclass
from typing import Callable, Iterator, TypeVar, cast

import protocol as p
from protocol import params as regmap
from protocol.enums import ActiveLimit, Fault, NackReason, State, StatusFlag

from .calibration import Calibration, fault_reason, judge
from .commands import make_set_depth, make_set_displacement, motion_timeout
from .errors import (CalibrationError, CommandRejected, DeviceFault, InvalidArgument, KiriSpoonError, LinkLost,
                     LinkTimeout, MoveTimeout, NoDevice, NotConnected, ProtocolMismatch)
from .transports.base import Link

_REPLIES = (p.Ack, p.Nack, p.ParamValue, p.IdentifyReply)
#: s of board time a calibration may take by default (the sweep takes at most ~10 s)
CALIBRATION_TIMEOUT = 20.0
R = TypeVar("R", bound=p.Message)  #: the reply type a request expects
#: the parameters the board's stroke and depth limits derive from: ``stroke_limit`` is
#: ``stroke_hard_fraction`` times the sheet's full stroke, which its size sets, and
#: ``depth_limit`` the depth there
LIMIT_INPUTS = frozenset({"sheet_lx0", "sheet_ly0", "sheet_kx", "sheet_ky",
                          "stroke_hard_fraction", "tension_limit", "current_limit"})
#: the preset depths: each bounded by the board's ``depth_limit`` as well as the map's
DEPTH_PRESETS = frozenset({"open_depth", "close_depth"})
#: heartbeats per ``watchdog_timeout``: the driver beats at least this often in each
#: timeout the board holds, so one late or lost beat never starves the watchdog
BEATS_PER_WATCHDOG = 4
#: s a motion command waits for a homing in progress (the boot homing takes 1.5-2.5 s)
HOMING_WAIT = 10.0
#: s a wait for a state reads the status at least this often: the board tells each change
#: of state (StateEvent) and the wait reads the status on each, so this only bounds what a
#: lost event (a lossy link) or a board that sends none costs
STATE_POLL = 0.1


@dataclass(frozen=True)
class DeviceInfo:
    protocol_version: int
    firmware_version: tuple[int, int, int]
    sheet: str
    node_id: int


@dataclass(frozen=True)
class Status:
    """One status snapshot. SI units; ``state``, ``faults`` and ``active_limit`` print as
    words. ``depth``, ``dx`` and ``target_depth`` are NaN, not known, until the board has
    homed, and ``tension`` with the motor off before a home (``protocol/SPEC.md``)."""

    state: State
    faults: Fault
    active_limit: ActiveLimit
    flags: StatusFlag
    depth: float
    dx: float
    tension: float
    current: float
    grip_force: float
    encoder: int
    cycle: int
    target_depth: float
    temperature_rise: float

    @property
    def homed(self) -> bool:
        return StatusFlag.HOMED in self.flags

    @property
    def contact(self) -> bool:
        return StatusFlag.CONTACT in self.flags

    def messages(self) -> list[p.Message]:
        """The status group this snapshot was read from (to log or to view)."""
        return [p.StatusState(self.state, self.faults, self.active_limit, self.flags,
                              self.grip_force, self.temperature_rise),
                p.StatusMotion(self.depth, self.dx), p.StatusEffort(self.tension, self.current),
                p.StatusCounts(self.encoder, self.cycle, self.target_depth)]

    def __str__(self) -> str:
        return (f"{self.state} faults={self.faults} limit={self.active_limit} "
                f"depth={self.depth * 1e3:.3f} mm dx={self.dx * 1e3:.3f} mm "
                f"tension={self.tension:.3f} N current={self.current:.3f} A "
                f"grip={self.grip_force:.3f} N")


@dataclass(frozen=True)
class TelemetrySample:
    """One telemetry frame; ``gap`` counts frames lost just before it. ``depth`` is NaN, not
    known, until the board has homed, and ``tension`` with the motor off before a home."""

    counter: int
    depth: float
    tension: float
    current: float
    time: float
    gap: int

    def message(self) -> p.Telemetry:
        """The telemetry frame this sample was read from (to log or to view)."""
        return p.Telemetry(self.counter, self.depth, self.tension, self.current)


class KiriSpoon:
    """A connected Kiri-Spoon. Make one with :func:`host_driver.connect`; use it as a context
    manager. The spoon's ``open``/``close`` are shapes, not the link."""

    def __init__(self, link: Link, *, reconnect: Callable[[], Link] | None = None,
                 reply_timeout: float = 0.1, retries: int = 3, heartbeat_period: float = 0.1):
        self._link = link
        self._reopen = reconnect
        self.reply_timeout = reply_timeout
        self.retries = retries
        self.heartbeat_period = heartbeat_period
        self._lock = threading.RLock()
        self._seq = 0
        self._replies: dict[int, p.Message] = {}
        #: the status group of the request in flight (None between requests)
        self._status: dict[type, p.Message] | None = None
        self._lost: KiriSpoonError | None = None
        # the newest 5 s at 1 kHz; older samples are dropped when nobody iterates
        self._telemetry: "queue.Queue[TelemetrySample]" = queue.Queue(maxsize=5_000)
        self._telemetry_callbacks: list[Callable[[TelemetrySample], None]] = []
        self._last_counter: int | None = None
        self.telemetry_gaps = 0
        self.fault_events: list[p.FaultEvent] = []
        #: StateEvents received: a wait for a state reads the status again on each
        self.state_events = 0
        #: the calibration report of the sweep in flight, by message type, and its samples
        self._calibration: dict[type, p.Message] = {}
        self._calibration_samples: list[p.CalibrationSample] = []
        self.info: DeviceInfo | None = None
        #: m: the board's ``depth_limit`` and ``stroke_limit``, read at connect and again
        #: after every write that changes them (:data:`LIMIT_INPUTS`, ``load_defaults``)
        self.depth_limit = 0.05
        self.stroke_limit = 0.05
        #: s: the board's ``watchdog_timeout``, read with the limits; the heartbeat keeps it
        self.watchdog_timeout = float(regmap.BY_NAME["watchdog_timeout"].default)
        self._hb_stop = threading.Event()
        self._hb_wake = threading.Event()
        self._hb_thread: threading.Thread | None = None
        self._next_hb = 0.0
        self._attach(link)

    # --- link plumbing ----------------------------------------------------------------
    def _attach(self, link: Link) -> None:
        self._link = link
        self._lost = None
        self._replies.clear()
        link.start(self._on_message)
        if link.virtual_time:
            link.tick_hook = self._virtual_heartbeat
        else:
            self._hb_stop = threading.Event()  # (its own: an old beat never outlives its link)
            self._hb_thread = threading.Thread(target=self._heartbeat_loop,
                                               args=(self._hb_stop,),
                                               name="kirispoon-heartbeat", daemon=True)
            self._hb_thread.start()

    def _on_message(self, item) -> None:
        if isinstance(item, Exception):
            self._lost = item if isinstance(item, KiriSpoonError) else LinkLost(str(item))
            return
        if isinstance(item, _REPLIES):
            self._replies[item.seq] = item
        elif isinstance(item, p.STATUS_GROUP):
            if self._status is not None:  # a status request is in flight: its reply
                if isinstance(item, p.StatusState):
                    self._status.clear()  # (a group starts: keep no part of an older one)
                self._status[type(item)] = item
        elif isinstance(item, p.Telemetry):
            self._on_telemetry(item)
        elif isinstance(item, (p.CalibrationFit, p.CalibrationResult)):
            self._calibration[type(item)] = item
        elif isinstance(item, p.CalibrationSample):
            self._calibration_samples.append(item)
        elif isinstance(item, p.StateEvent):
            self.state_events += 1
        elif isinstance(item, p.FaultEvent):
            self.fault_events.append(item)
            del self.fault_events[:-100]

    def _on_telemetry(self, t: p.Telemetry) -> None:
        gap = 0
        if self._last_counter is not None:
            gap = (t.counter - self._last_counter - 1) & 0xFFFF
            self.telemetry_gaps += gap
        self._last_counter = t.counter
        sample = TelemetrySample(t.counter, t.depth, t.tension, t.current, self._link.now(), gap)
        for cb in list(self._telemetry_callbacks):
            cb(sample)
        try:
            self._telemetry.put_nowait(sample)
        except queue.Full:
            self._telemetry.get_nowait()
            self._telemetry.put_nowait(sample)

    @property
    def beat_period(self) -> float:
        """s between heartbeats: ``heartbeat_period``, or shorter where the board's
        ``watchdog_timeout`` needs it (:data:`BEATS_PER_WATCHDOG` beats per timeout)."""
        return min(self.heartbeat_period, self.watchdog_timeout / BEATS_PER_WATCHDOG)

    def _heartbeat_loop(self, stop: threading.Event) -> None:
        while True:
            self._hb_wake.wait(self.beat_period)
            self._hb_wake.clear()
            if stop.is_set():
                return
            try:
                self._link.send(p.Heartbeat(0))
            except KiriSpoonError as exc:
                self._lost = exc
                return

    def _virtual_heartbeat(self) -> None:
        now = self._link.now()
        if now >= self._next_hb:
            self._next_hb = now + self.beat_period
            self._link.send(p.Heartbeat(0))

    def _check_link(self) -> None:
        if self._lost is not None:
            raise self._lost
        if self._link.closed:
            raise NotConnected("the link is closed; call reconnect()")

    # --- requests ---------------------------------------------------------------------
    def _request(self, make: Callable[[int], p.Message], what: str, expect: type[R]) -> R:
        """Send ``make(seq)`` and return its reply, of type ``expect``: a nack raises
        :class:`CommandRejected` (or :class:`ProtocolMismatch` for the version), another
        reply :class:`ProtocolMismatch`, none :class:`LinkTimeout`."""
        with self._lock:
            self._check_link()
            self._seq = self._seq % 255 + 1
            seq = self._seq
            msg = make(seq)
            self._replies.pop(seq, None)
            for _ in range(self.retries):
                self._link.send(msg)
                if self._link.wait(lambda: seq in self._replies or self._lost is not None,
                                   self.reply_timeout):
                    self._check_link()
                    reply = self._replies.pop(seq)
                    break
            else:
                self._check_link()
                raise LinkTimeout(f"{what}: no reply in {self.retries} x "
                                  f"{self.reply_timeout} s")
        if isinstance(reply, p.Nack):
            if reply.reason is NackReason.BAD_VERSION:
                raise ProtocolMismatch(f"{what}: the board does not speak protocol version "
                                       f"{p.PROTOCOL_VERSION}")
            raise CommandRejected(what, reply.reason)
        if not isinstance(reply, expect):
            raise ProtocolMismatch(f"{what}: answered with {reply.name}, not {expect.__name__}")
        return reply

    def _command(self, cls: Callable[..., p.Message], what: str, *args: object) -> None:
        self._request(lambda s: cls(s, *args), what, p.Ack)

    # --- identity -----------------------------------------------------------------------
    def identify(self) -> DeviceInfo:
        """Ask the board who it is; checks the protocol version."""
        reply = self._request(lambda s: p.Identify(s, p.PROTOCOL_VERSION), "identify",
                              p.IdentifyReply)
        if reply.protocol_version != p.PROTOCOL_VERSION:
            raise ProtocolMismatch(f"board speaks protocol {reply.protocol_version}, "
                                   f"driver {p.PROTOCOL_VERSION}", reply.protocol_version)
        self.info = DeviceInfo(reply.protocol_version,
                               (reply.fw_major, reply.fw_minor, reply.fw_patch),
                               chr(reply.sheet), reply.node_id)
        self._read_limits()
        return self.info

    def _read_limits(self) -> None:
        self.depth_limit = self.get_param("depth_limit")
        self.stroke_limit = self.get_param("stroke_limit")
        try:
            timeout = self.get_param("watchdog_timeout")
        except CommandRejected as exc:  # (a board that keeps no such register: the factory's)
            if exc.reason is not NackReason.UNKNOWN_PARAM:
                raise
            timeout = float(regmap.BY_NAME["watchdog_timeout"].default)
        self._beat_for(timeout)

    def _beat_for(self, timeout: float) -> None:
        """Keep a board whose watchdog times out after ``timeout`` s fed: beat now and at
        the period that timeout needs from here on."""
        self.watchdog_timeout = timeout
        self._next_hb = 0.0
        self._hb_wake.set()

    def handshake(self) -> DeviceInfo:
        """:meth:`identify`; :class:`NoDevice` if nothing answers."""
        try:
            return self.identify()
        except LinkTimeout:
            self._shutdown_link()
            raise NoDevice(f"nothing answered at {getattr(self._link, 'url', '?')}") from None

    # --- status -------------------------------------------------------------------------
    def status(self) -> Status:
        """One snapshot: the four status messages the board sends with this request's ack
        (it sends them together, just before the ack); if one of them is lost, the request
        is retried, and :class:`LinkTimeout` raised when none arrives whole."""
        with self._lock:
            for _ in range(self.retries):
                self._status = {}
                try:
                    self._command(p.RequestStatus, "status")
                    s = self._status
                finally:
                    self._status = None
                if len(s) == len(p.STATUS_GROUP):
                    break
            else:
                raise LinkTimeout("status: the status group did not arrive whole with its "
                                  f"ack in {self.retries} tries")
        st, mo, ef, co = (cast(p.StatusState, s[p.StatusState]),
                          cast(p.StatusMotion, s[p.StatusMotion]),
                          cast(p.StatusEffort, s[p.StatusEffort]),
                          cast(p.StatusCounts, s[p.StatusCounts]))  # (keyed by type)
        return Status(st.state, st.faults, st.active_limit, st.flags, mo.depth, mo.dx,
                      ef.tension, ef.current, st.grip_force, co.encoder, co.cycle,
                      co.target_depth, st.temperature_rise)

    def wait_ready(self, timeout: float = 5.0) -> Status:
        """Wait until homing has finished (READY or HOLDING); raise on a fault."""
        return self._wait_state((State.READY, State.HOLDING), timeout, "wait_ready")

    def _wait_state(self, states, timeout: float, what: str) -> Status:
        """The status once the board is in one of ``states``, read on each StateEvent and
        at least every :data:`STATE_POLL` s; :class:`DeviceFault` on a fault,
        :class:`MoveTimeout` after ``timeout`` s."""
        end = self._link.now() + timeout
        while True:
            told = self.state_events  # (before the read: a change after it wakes the wait)
            try:
                st = self.status()
            except LinkTimeout:  # a lossy link lost a group: poll on until the deadline
                if self._link.now() >= end:
                    raise
                continue
            if st.state is State.FAULT:
                raise DeviceFault(st.faults, what)
            if st.state in states:
                return st
            if self._link.now() >= end:
                held = "" if st.active_limit is ActiveLimit.NONE else \
                    f", held by the {st.active_limit} limit"
                raise MoveTimeout(f"{what}: still {st.state} after {timeout} s at "
                                  f"{st.depth * 1e3:.2f} mm deep{held}", st)
            self._link.wait(lambda: self.state_events != told,
                            min(STATE_POLL, end - self._link.now()))

    # --- motion -------------------------------------------------------------------------
    def _motion(self, make: Callable[[int], p.Command], what: str) -> None:
        """Send the motion command ``make(seq)`` builds. Sent while the board is still homing
        (BOOT or HOMING: at power-up, after a reboot), it waits for the homing to end (up to
        :data:`HOMING_WAIT` s), then runs; a fault during homing raises
        :class:`DeviceFault`. NOT_HOMED on a board that is not homing (``home()`` first)
        raises as it comes."""
        try:
            self._request(make, what, p.Ack)
        except CommandRejected as exc:
            if exc.reason is not NackReason.NOT_HOMED or \
                    self.status().state not in (State.BOOT, State.HOMING):
                raise
            self._wait_state((State.READY, State.HOLDING), HOMING_WAIT, what)
            self._request(make, what, p.Ack)

    def set_depth(self, depth: float, wait: bool = True, timeout: float | None = None,
                  speed: float | None = None) -> Status | None:
        """Move to a bowl depth (m), ``0 <= depth <= depth_limit`` (the board's, read at
        connect). ``speed`` (m/s) caps the pull speed (default: the ``speed_limit`` parameter,
        0.12 m/s); pulling in, the board keeps inside its impact envelope whatever is asked
        (10-20 mm/s, so a rigid jam or any study food meets at most the 5 N hard limit;
        ``protocol/SPEC.md``; the ``impact_envelope`` parameter opts out). With ``wait`` it
        returns the status once the spoon holds the depth, raising :class:`DeviceFault` on a
        fault. Sent while the board homes (power-up, reboot) it waits for the homing first.

        A ``set_depth`` that meets food grips it at the grip force, as :meth:`close` does
        (squeeze 0.61-0.77 N on the study foods at the defaults)."""
        limit = self.depth_limit
        make_set_depth(0, depth, limit, speed)  # (validated before anything is sent)
        t = motion_timeout(timeout)
        self._motion(lambda seq: make_set_depth(seq, depth, limit, speed), "set_depth")
        return self._wait_state((State.HOLDING,), t, "set_depth") if wait else None

    def set_displacement(self, dx: float, wait: bool = True, timeout: float | None = None,
                         speed: float | None = None) -> Status | None:
        """Move to a raw pull ``dx`` (m), ``0 <= dx <= stroke_limit`` (the board's, read at
        connect)."""
        limit = self.stroke_limit
        make_set_displacement(0, dx, limit, speed)  # (validated before anything is sent)
        t = motion_timeout(timeout)
        self._motion(lambda seq: make_set_displacement(seq, dx, limit, speed),
                     "set_displacement")
        return self._wait_state((State.HOLDING,), t, "set_displacement") if wait else None

    def open(self, wait: bool = True, timeout: float | None = None) -> Status | None:
        """Go to the spoon shape (``open_depth``)."""
        t = motion_timeout(timeout)
        try:
            self._motion(p.Open, "open")
        except CommandRejected as exc:
            if exc.reason is not NackReason.OUT_OF_RANGE:
                raise
            raise CommandRejected("open", exc.reason, f"open_depth is past the depth_limit "
                                  f"of {self.depth_limit * 1e3:.3f} mm in force") from None
        return self._wait_state((State.HOLDING,), t, "open") if wait else None

    def close(self, wait: bool = True, timeout: float | None = None) -> Status | None:
        """Close toward ``close_depth`` at ``close_speed`` (0.015 m/s, inside the impact
        envelope); on food contact hold at the grip force (the study foods settle at
        0.61-0.77 N of squeeze for the 0.6 N default; the estimate in ``grip_force``)."""
        t = motion_timeout(timeout)
        self._motion(p.Close, "close")
        return self._wait_state((State.HOLDING,), t, "close") if wait else None

    def home(self, wait: bool = True, timeout: float = 5.0) -> Status | None:
        """Re-run homing (also done by the board at power-up)."""
        self._command(p.Home, "home")
        return self.wait_ready(timeout) if wait else None

    def calibrate(self, save: bool = False, timeout: float | None = None) -> Calibration:
        """Measure the sheet's ``kx, ky`` on the board: it pays out, sweeps the pull slowly in
        and out inside the tension limit, with the stiffness registers untrusted, and fits
        the paper's force model (SPEC, *Calibration*). Raises :class:`CalibrationError`
        naming why where the result is implausible, :class:`CommandRejected` where the board
        cannot start (FAULTED). Sent while the board homes it waits for the homing first, as
        a move does. The board is READY and not
        homed after the sweep; with ``save`` the stiffnesses are written, kept in flash,
        and the board homes on them (then :attr:`Calibration.saved`). ``timeout``: s,
        default :data:`CALIBRATION_TIMEOUT`."""
        if not isinstance(save, bool):
            raise InvalidArgument(f"save must be a bool, not {type(save).__name__}")
        limit = CALIBRATION_TIMEOUT if timeout is None else motion_timeout(timeout)
        self._calibration.clear()
        self._calibration_samples.clear()
        start = self._link.now()
        try:
            self._command(p.Calibrate, "calibrate")
        except CommandRejected as exc:  # (booting or homing: as a move, wait for the home)
            if exc.reason is not NackReason.BUSY or \
                    self.status().state not in (State.BOOT, State.HOMING):
                raise
            self._wait_state((State.READY, State.HOLDING), HOMING_WAIT, "calibrate")
            start = self._link.now()
            self._command(p.Calibrate, "calibrate")
        deadline = start + limit
        while len(self._calibration) < 2:  # (the report, a fault, a restart, or the time)
            seen = len(self.fault_events)
            self._link.wait(lambda: len(self._calibration) == 2 or self._lost is not None
                            or len(self.fault_events) > seen,
                            max(deadline - self._link.now(), 0.0))
            self._check_link()
            if len(self._calibration) == 2:
                break
            st = self.status()
            if st.state is State.FAULT:
                raise CalibrationError(fault_reason(st.faults))
            if st.state is not State.MOVING:  # (a reboot or a power loss ended the sweep)
                raise CalibrationError(f"the sweep ended without a report (the board is "
                                       f"{st.state})")
            if self._link.now() >= deadline:
                raise MoveTimeout(f"calibrate: still {st.state} after {limit} s", st)
        report = self._calibration
        result = judge(cast(p.CalibrationFit, report[p.CalibrationFit]),
                       cast(p.CalibrationResult, report[p.CalibrationResult]),
                       self._link.now() - start, self._calibration_samples)
        if not save:
            return result
        self.set_param("sheet_kx", result.kx)
        self.set_param("sheet_ky", result.ky)
        self.save_params()
        self.home()
        return dataclasses.replace(result, saved=True)

    def stop(self) -> None:
        """Stop and hold where it is."""
        self._command(p.Stop, "stop")

    def disable(self) -> None:
        """Motor off (coast): the sheet relaxes."""
        self._command(p.Disable, "disable")

    def clear_faults(self) -> None:
        """Clear latched faults; :class:`CommandRejected` CAUSE_PRESENT if a cause remains."""
        self._command(p.ClearFaults, "clear_faults")

    # --- parameters -------------------------------------------------------------------
    def get_param(self, name: str | int) -> float:
        """A parameter's value (SI), by name or id."""
        par = self._register(name)
        reply = self._request(lambda s: p.GetParam(s, par.id), f"get_param {par.name}",
                              p.ParamValue)
        return float(reply.value)

    def set_param(self, name: str | int, value: float) -> float:
        """Write a parameter; validated here against the register map, and by the board.
        Returns the value the board applied."""
        par = self._register(name)
        if par.access is not regmap.Access.RW:
            raise InvalidArgument(f"{par.name} is {par.access.name.lower()}: not writable")
        try:
            v = par.check(value)
        except p.FieldError as exc:
            raise InvalidArgument(str(exc)) from None
        if par.name in DEPTH_PRESETS and v > max(self.depth_limit,
                                                 p.as_float32(self.depth_limit)):
            raise InvalidArgument(f"{par.name} = {v * 1e3:.3f} mm is past the board's "
                                  f"depth_limit of {self.depth_limit * 1e3:.3f} mm (its "
                                  f"sheet's stroke, or where its tension_limit stops the "
                                  f"pull)")
        if par.name == "watchdog_timeout" and v < self.watchdog_timeout:
            self._beat_for(v)  # (beat at the shorter period before the board holds it)
        reply = self._request(lambda s: p.SetParam(s, par.id, v), f"set_param {par.name}",
                              p.ParamValue)
        if par.name in LIMIT_INPUTS:
            self._read_limits()
        elif par.name == "watchdog_timeout":
            self._beat_for(float(reply.value))
        return float(reply.value)

    def describe_param(self, name: str | int) -> regmap.Param:
        """A parameter's register, by name or id, with the range this board takes: a
        register the map bounds by another (``open_depth`` by ``depth_limit``) has that
        register's value on this board as its maximum."""
        par = self._register(name)
        if not par.bound:
            return par
        live = {"depth_limit": self.depth_limit}  # (the bounds the driver reads at connect)
        return dataclasses.replace(par, maximum=min(par.maximum, live[par.bound]))

    @staticmethod
    def _register(name: str | int) -> regmap.Param:
        """The register map's entry for a parameter name or id."""
        if isinstance(name, bool) or not isinstance(name, (str, int)):
            raise InvalidArgument(f"parameter must be a name or id, got {type(name).__name__}")
        try:
            return regmap.lookup(name)
        except KeyError:
            raise InvalidArgument(f"no parameter {name!r}; known: "
                                  f"{', '.join(regmap.BY_NAME)}") from None

    def save_params(self) -> None:
        """Write the parameters to the board's flash (survives power cycles)."""
        self._command(p.SaveParams, "save_params")

    def load_defaults(self) -> None:
        """Factory values for every writable parameter (not saved until save_params)."""
        self._command(p.LoadDefaults, "load_defaults")
        self._read_limits()

    def reboot(self, timeout: float = 3.0) -> DeviceInfo:
        """Restart the board and wait until it answers again."""
        self._command(p.Reboot, "reboot")
        end = self._link.now() + timeout
        while True:
            try:
                return self.identify()
            except LinkTimeout:
                if self._link.now() >= end:
                    raise

    # --- telemetry ----------------------------------------------------------------------
    def set_telemetry_rate(self, rate: int) -> None:
        """Telemetry rate (Hz, 0..1000; 0 = off)."""
        if isinstance(rate, bool) or not isinstance(rate, numbers.Integral) or \
                not 0 <= rate <= 1000:
            raise InvalidArgument(f"rate must be an integer in [0, 1000] Hz, got {rate!r}")
        self._command(p.SetTelemetry, "set_telemetry", int(rate))
        self._last_counter = None

    def on_telemetry(self, callback: Callable[[TelemetrySample], None]) -> Callable[[], None]:
        """Call ``callback(sample)`` for every telemetry frame (from the I/O thread).
        Returns a function that unregisters it."""
        self._telemetry_callbacks.append(callback)
        return lambda: self._telemetry_callbacks.remove(callback)

    def telemetry(self, rate: int | None = None, timeout: float = 1.0) -> Iterator[TelemetrySample]:
        """Iterate telemetry samples (setting the rate first if given); stops after
        ``timeout`` seconds without a sample."""
        if rate is not None:
            self.set_telemetry_rate(rate)
        while True:
            if self._telemetry.empty() and not self._link.wait(
                    lambda: not self._telemetry.empty() or self._lost is not None, timeout):
                return
            self._check_link()
            try:
                yield self._telemetry.get_nowait()
            except queue.Empty:
                continue

    # --- lifecycle ----------------------------------------------------------------------
    @property
    def link(self) -> Link:
        return self._link

    def _shutdown_link(self) -> None:
        self._hb_stop.set()
        self._hb_wake.set()
        self._link.close()

    def disconnect(self) -> None:
        """Close the link (the spoon keeps its shape; the watchdog trips after its timeout)."""
        self._shutdown_link()

    def reconnect(self) -> DeviceInfo:
        """Re-open the same target (after an unplug or a simulator restart) and identify."""
        if self._reopen is None:
            raise NotConnected("this KiriSpoon was not made by connect(); cannot reconnect")
        self._shutdown_link()
        try:
            link = self._reopen()
        except KiriSpoonError:
            raise
        self._attach(link)
        return self.handshake()

    def __enter__(self) -> "KiriSpoon":
        return self

    def __exit__(self, *exc) -> None:
        self.disconnect()
