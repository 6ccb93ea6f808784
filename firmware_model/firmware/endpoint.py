"""The protocol endpoint: every command of ``protocol/``, at the message rate.

Valid commands get an ack, a typed reply, or a named nack, and a nack changes nothing.
Invalid frames are dropped and counted. A command whose ``seq`` and bytes repeat the previous
command's (the host retrying after a lost reply) is answered again from the cache and not
executed twice.
"""
from __future__ import annotations

import math
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Any, Callable

import protocol as p
from protocol import params as regmap
from protocol.enums import Fault, NackReason, State
from protocol.version import release

from .axis import Firmware
from .calibration import CalibrationDone
from .limits import SHEET_REGISTERS, describes_another_sheet
from .modes import MODE
from .state_table import ROWS, Event
from .param_store import ParamWriteRefused

#: what Identify reports: the model is this package's firmware, so its version is the package's
FIRMWARE_VERSION = release()
#: the broadcast rates' parameter ids (the depth task's broadcasts read them every tick)
_TELEMETRY_RATE = regmap.BY_NAME["telemetry_rate"].id
_STATUS_RATE = regmap.BY_NAME["status_rate"].id


def _saturate(message: type[p.Message], name: str) -> Callable[[float], float]:
    """A value held to ``message.name``'s physical range (``Field.physical_range``): what
    the board sends of one past it."""
    lo, hi = next(f for f in message.FIELDS if f.name == name).physical_range()
    return lambda value: lo if value < lo else (hi if value > hi else value)


_STATUS_GRIP = _saturate(p.StatusState, "grip_force")
_STATUS_RISE = _saturate(p.StatusState, "temperature_rise")
_STATUS_TARGET = _saturate(p.StatusCounts, "target_depth")
_TELEMETRY_DEPTH = _saturate(p.Telemetry, "depth")
_TELEMETRY_TENSION = _saturate(p.Telemetry, "tension")
_TELEMETRY_CURRENT = _saturate(p.Telemetry, "current")


def _known_tension(fw: Firmware) -> float:
    """The reported tension (N), or NaN, not known: with the motor off before a home there
    is neither a model's pull nor a current to read it from."""
    if not fw.homed and fw.mode in (MODE.OFF, MODE.BRAKE):
        return math.nan
    return fw.reported_tension


#: the preset depths (by id): each bounded by the depth limit in force, not only the map's
_DEPTH_PRESETS = frozenset(regmap.BY_NAME[n].id for n in ("open_depth", "close_depth"))


def within(value: float, limit: float) -> bool:
    """``0 <= value <= limit``, the limit as the wire carries it too (a host that passes the
    limit it read sends the float32 nearest, which may be above it)."""
    return 0.0 <= value <= max(limit, p.as_float32(limit))


#: the parameters that make the sheet model: refused while the drive runs on it
_SHEET_PARAMS = frozenset(regmap.BY_NAME[n].id for n in SHEET_REGISTERS)


def drive_on_the_sheet(fw: Firmware) -> bool:
    """The drive holds or moves the sheet on its model (homing, a move, a hold, a grip, the
    watchdog's capped hold): a new sheet model then would shift the belief under it (the
    stretch is taken from the model: a hold at 10 mm on sheet E believed its pull 0.7 mm
    off with ``sheet_kx`` written to its maximum)."""
    return fw.mode not in (MODE.OFF, MODE.BRAKE)


@dataclass
class Endpoint:
    """Turns received messages into firmware calls and queues replies in :attr:`outbox`."""

    fw: Firmware
    node_id: int = 1
    outbox: list[p.Message] = field(default_factory=list)
    rx_frames: int = 0
    rx_errors: int = 0
    _replies: "OrderedDict[int, tuple[p.Message, list[p.Message]]]" = field(
        default_factory=OrderedDict)
    _telemetry_acc: float = 0.0
    _status_acc: float = 0.0
    _telemetry_counter: int = 0
    #: a calibration's report still to send (:data:`CALIBRATION_MESSAGES_PER_TICK` a tick)
    _calibration_report: "deque[p.Message]" = field(default_factory=deque)
    reboot_pending: bool = False
    #: the state the last StateEvent told (None: none sent since boot)
    _told_state: State | None = None
    #: called with each command before it executes (a bench counts executions with it)
    on_execute: Callable[[p.Message], object] | None = None

    # --- receive ------------------------------------------------------------------------
    def receive_error(self, err: p.ProtocolError) -> None:
        """An invalid frame: count it; nack only what passed the CRC and names a ``seq``."""
        self.rx_errors += 1
        self._count_params()
        if err.seq is None or err.msg_id is None or isinstance(err, p.FrameError):
            return
        if isinstance(err, p.VersionError):
            reason = NackReason.BAD_VERSION
        elif isinstance(err, p.UnknownMessageError):
            reason = NackReason.UNKNOWN_COMMAND
        elif isinstance(err, p.LengthError):
            reason = NackReason.BAD_LENGTH
        elif isinstance(err, p.FieldError):
            reason = NackReason.INVALID_VALUE if "finite" in str(err) else NackReason.OUT_OF_RANGE
        else:
            return
        if err.msg_id in p.message_types() and not p.message_types()[err.msg_id].IS_COMMAND:
            return  # a broadcast we do not take: ignore, never answer
        self.outbox.append(p.Nack(err.seq, err.msg_id & 0xFF, reason))

    def receive(self, msg: p.Message) -> None:
        """A valid message: feed the watchdog, then execute (or replay) it."""
        self.rx_frames += 1
        self.fw.watchdog.feed(self.fw.now)
        self._count_params()
        if not isinstance(msg, p.Command):
            return  # a reply or broadcast sent to the board: nothing to do
        if isinstance(msg, p.Heartbeat):
            return
        cached = self._replies.get(msg.seq)
        if cached is not None and cached[0] == msg:
            self.outbox.extend(cached[1])
            return
        start = len(self.outbox)
        self._execute(msg)
        self._replies[msg.seq] = (msg, self.outbox[start:])
        self._replies.move_to_end(msg.seq)
        while len(self._replies) > 16:
            self._replies.popitem(last=False)

    def _count_params(self) -> None:
        v = self.fw.store.values
        v[regmap.BY_NAME["rx_frames"].id] = float(self.rx_frames)
        v[regmap.BY_NAME["rx_errors"].id] = float(self.rx_errors)

    # --- execute ------------------------------------------------------------------------
    def _ack(self, msg: p.Command) -> None:
        self.outbox.append(p.Ack(msg.seq, msg.ID))

    def _nack(self, msg: p.Command, reason: NackReason) -> None:
        self.outbox.append(p.Nack(msg.seq, msg.ID, reason))

    def _motion_refusal(self) -> NackReason | None:
        fw = self.fw
        if fw.faults.blocking:
            return NackReason.FAULTED
        if not fw.homed or fw.state is State.HOMING:  # (homing's return to 0 included)
            return NackReason.NOT_HOMED
        return None

    def _speed(self, requested: float) -> float:
        limit = self.fw.p("speed_limit")
        return limit if requested == 0.0 else min(requested, regmap.BY_NAME["speed_limit"].maximum)

    def _execute(self, msg: p.Command) -> None:
        if self.on_execute is not None:
            self.on_execute(msg)
        handler = HANDLERS.get(type(msg))
        if handler is None:  # a command id this firmware does not implement
            return self._nack(msg, NackReason.UNKNOWN_COMMAND)
        handler(self, msg)

    # --- one handler per command; HANDLERS maps the message type to it ----------------
    def _identify(self, msg: p.Identify) -> None:
        if msg.protocol_version != p.PROTOCOL_VERSION:
            return self._nack(msg, NackReason.BAD_VERSION)
        maj, mnr, pat = FIRMWARE_VERSION
        self.outbox.append(p.IdentifyReply(msg.seq, p.PROTOCOL_VERSION, maj, mnr, pat,
                                           ord(self.fw.sheet.name[0]), self.node_id))

    def _stop(self, msg: p.Stop) -> None:
        refusal = self._motion_refusal()
        if refusal is not None:
            return self._nack(msg, refusal)
        self.fw.stop()
        self._ack(msg)

    def _move(self, msg: p.Open | p.Close | p.SetDepth | p.SetDisplacement) -> None:
        fw = self.fw
        refusal = self._motion_refusal()
        if refusal is not None:
            return self._nack(msg, refusal)
        if isinstance(msg, p.Open):
            # (a spoon shape past the depth limit in force, left there by a later write to
            # the sheet or the limits, is refused: another shape is not the one asked for)
            if not within(fw.p("open_depth"), fw.depth_limit):
                return self._nack(msg, NackReason.OUT_OF_RANGE)
            dx, speed, closing = fw.sheet.dx_for_depth(fw.p("open_depth")), \
                fw.p("speed_limit"), False
        elif isinstance(msg, p.Close):
            dx, speed, closing = fw.sheet.dx_for_depth(min(
                fw.p("close_depth"), fw.depth_limit)), fw.p("close_speed"), True
        elif isinstance(msg, p.SetDepth):
            # (up to the limit as the wire carries it: a host that passes the limit it read
            # sends the float32 nearest, which may be above: the move is then to the limit)
            if not within(msg.depth, fw.depth_limit):
                return self._nack(msg, NackReason.OUT_OF_RANGE)
            dx, speed, closing = fw.sheet.dx_for_depth(min(msg.depth, fw.depth_limit)), \
                self._speed(msg.speed_limit), False
        else:
            if not within(msg.dx, fw.reach_limit):
                return self._nack(msg, NackReason.OUT_OF_RANGE)
            dx, speed, closing = msg.dx, self._speed(msg.speed_limit), False
        fw.move_to(min(dx, fw.reach_limit), speed, closing)
        self._ack(msg)

    def _home(self, msg: p.Home) -> None:
        if self.fw.faults.blocking:
            return self._nack(msg, NackReason.FAULTED)
        self.fw.start_homing()
        self._ack(msg)

    def _calibrate(self, msg: p.Calibrate) -> None:
        fw = self.fw
        if fw.faults.blocking:
            return self._nack(msg, NackReason.FAULTED)
        if not ROWS[Event.CALIBRATE].allows(fw.state, fw.mode):  # (booting, homing)
            return self._nack(msg, NackReason.BUSY)
        if not fw.calibration.can_sweep(fw.tension_limit()):  # (a limit written near 0)
            return self._nack(msg, NackReason.OUT_OF_RANGE)
        fw.start_calibration()
        self._ack(msg)

    def _disable(self, msg: p.Disable) -> None:
        self.fw.disable()
        self._ack(msg)

    def _clear_faults(self, msg: p.ClearFaults) -> None:
        if self.fw.causes_present():
            return self._nack(msg, NackReason.CAUSE_PRESENT)
        self.fw.clear_faults()
        self._ack(msg)

    def _get_param(self, msg: p.GetParam) -> None:
        if msg.param not in regmap.BY_ID:
            return self._nack(msg, NackReason.UNKNOWN_PARAM)
        self.outbox.append(p.ParamValue(msg.seq, msg.param, self.fw.store.values[msg.param]))

    def _save_params(self, msg: p.SaveParams) -> None:
        if self.fw.state is State.MOVING:
            return self._nack(msg, NackReason.BUSY)
        self.fw.store.save()
        self._ack(msg)

    def _load_defaults(self, msg: p.LoadDefaults) -> None:
        fw = self.fw
        store = fw.store
        if fw.state is State.MOVING or (drive_on_the_sheet(fw) and
                                        describes_another_sheet(fw.sheet, store.factory)):
            return self._nack(msg, NackReason.BUSY)
        self.fw.store.load_defaults()
        self.fw.apply_params()
        self._ack(msg)

    def _reboot(self, msg: p.Reboot) -> None:
        self._ack(msg)
        self.reboot_pending = True

    def _request_status(self, msg: p.RequestStatus) -> None:
        self.outbox.extend(self.status_group())
        self._ack(msg)

    def _set_telemetry(self, msg: p.SetTelemetry) -> None:
        self.fw.store.publish("telemetry_rate", float(msg.rate))
        self._ack(msg)

    def _set_param(self, msg: p.SetParam) -> None:
        fw = self.fw
        if msg.param in _SHEET_PARAMS and drive_on_the_sheet(fw):
            return self._nack(msg, NackReason.BUSY)
        old = dict(fw.store.values)
        try:
            value = fw.store.set_from_host(msg.param, msg.value)
            fw.apply_params()
            # (a preset depth past the depth limit in force, the sheet's or where the
            # tension limit stops the pull, is one the board could not go to)
            fits = msg.param not in _DEPTH_PRESETS or within(value, fw.depth_limit)
        except ParamWriteRefused as exc:
            return self._nack(msg, exc.reason)
        except ValueError:  # e.g. sheet axes that make no sheet
            fits = False
        if not fits:  # undo: nothing half-applied
            fw.store.restore(old)
            fw.apply_params()
            return self._nack(msg, NackReason.OUT_OF_RANGE)
        self.outbox.append(p.ParamValue(msg.seq, msg.param, value))

    # --- transmit -----------------------------------------------------------------------
    def status_group(self) -> list[p.Message]:
        """The four status messages. Until homed the pull means nothing: depth, dx and the
        target are not known (NaN, in-band), and so is the tension with the motor off."""
        fw = self.fw
        cycle = fw.cycle & 0xFFFFFFFF
        if fw.homed:
            target = fw.depth_at(min(fw.depth_loop.trajectory.target, fw.stroke_limit))
            depth, dx = fw.depth_est, fw.dx_meas
        else:
            target = depth = dx = math.nan
        return [
            p.StatusState(fw.state, fw.faults.latched, fw.active_limit.limit, fw.flags,
                          _STATUS_GRIP(fw.grip_force_est),
                          _STATUS_RISE(round(fw.current_loop.thermal.rise))),
            p.StatusMotion(depth, dx),
            p.StatusEffort(_known_tension(fw), fw.i_meas),
            p.StatusCounts(fw.encoder.last_raw or 0, cycle, _STATUS_TARGET(target)),
        ]

    def periodic(self) -> None:
        """Called once per depth-loop tick: fault and state events, telemetry and status
        broadcasts."""
        fw = self.fw
        new = fw.take_new_faults()
        if new:
            self.outbox.extend(p.FaultEvent(bit, fw.faults.latched, fw.cycle & 0xFFFFFFFF)
                               for bit in Fault if bit and bit in new)
        state = fw.state
        if state is not self._told_state:  # (a command's change goes out at the next tick)
            self._told_state = state
            self.outbox.append(p.StateEvent(state, fw.faults.latched, fw.cycle & 0xFFFFFFFF))
        outcome = fw.calibration.take_outcome()
        if outcome is not None:
            self._calibration_report.extend(calibration_report(outcome))
        for _ in range(min(CALIBRATION_MESSAGES_PER_TICK, len(self._calibration_report))):
            self.outbox.append(self._calibration_report.popleft())
        dt = 1.0 / fw.config.depth_rate
        values = fw.store.values
        rate = values[_TELEMETRY_RATE]
        if rate > 0:
            self._telemetry_acc += rate * dt
            if self._telemetry_acc >= 1.0 - 1e-9:
                self._telemetry_acc -= 1.0
                self.outbox.append(self.telemetry())
        status_rate = values[_STATUS_RATE]
        if status_rate > 0:
            self._status_acc += status_rate * dt
            if self._status_acc >= 1.0 - 1e-9:
                self._status_acc -= 1.0
                self.outbox.extend(self.status_group())

    def telemetry(self) -> p.Telemetry:
        """The next telemetry frame (its counter one on from the last)."""
        self._telemetry_counter = (self._telemetry_counter + 1) & 0xFFFF
        return self.telemetry_now()

    def telemetry_now(self) -> p.Telemetry:
        """What a telemetry frame would say now, under the last frame's counter (a viewer
        reads it without making a gap in the host's stream)."""
        fw = self.fw
        return p.Telemetry(self._telemetry_counter,
                           _TELEMETRY_DEPTH(fw.depth_est) if fw.homed else math.nan,
                           _TELEMETRY_TENSION(_known_tension(fw)),
                           _TELEMETRY_CURRENT(fw.i_meas))


#: each command's handler (a message type absent here is nacked UNKNOWN_COMMAND); a table
#: after the class, not in its body, since a compiled class's methods exist once it does
HANDLERS: dict[type[p.Command], Callable[[Endpoint, Any], None]] = {
    p.Identify: Endpoint._identify, p.Stop: Endpoint._stop, p.Open: Endpoint._move,
    p.Close: Endpoint._move, p.SetDepth: Endpoint._move, p.SetDisplacement: Endpoint._move,
    p.Home: Endpoint._home, p.Disable: Endpoint._disable,
    p.ClearFaults: Endpoint._clear_faults, p.GetParam: Endpoint._get_param,
    p.SetParam: Endpoint._set_param, p.SaveParams: Endpoint._save_params,
    p.LoadDefaults: Endpoint._load_defaults, p.Reboot: Endpoint._reboot,
    p.RequestStatus: Endpoint._request_status, p.SetTelemetry: Endpoint._set_telemetry,
    p.Calibrate: Endpoint._calibrate,
}


#: messages of a calibration's report sent each depth tick (its samples: ~1 500, in 30 ms)
CALIBRATION_MESSAGES_PER_TICK = 50


def _field_clamp(value: float, top: float) -> float:
    return top if value > top else (-top if value < -top else value)


def calibration_report(outcome: CalibrationDone) -> list[p.Message]:
    """Each CalibrationSample, CalibrationFit, then CalibrationResult: a sweep's samples and
    its fit, its uncertainties expanded to :data:`COVERAGE` standard uncertainties, or NaN
    and 0 samples where its samples determined none. A value past its field's range is sent
    at the range's end (an uncertainty that large says the same: implausible)."""
    fit = outcome.fit
    if fit is None:
        return [p.CalibrationFit(0.0, 0.0, 0.0, 0), p.CalibrationResult(math.nan, math.nan)]
    samples: list[p.Message] = [
        p.CalibrationSample(i, _field_clamp(pull, _PULL_TOP), _field_clamp(t, _TENSION_TOP),
                            _field_clamp(m, _TENSION_TOP) if math.isfinite(m) else 0.0)
        for i, (pull, t, m) in enumerate(outcome.samples[:0xFFFF])]
    return samples + [p.CalibrationFit(min(COVERAGE * fit.kx_sigma, _SIGMA_TOP),
                             min(COVERAGE * fit.ky_sigma, _SIGMA_TOP),
                             min(fit.residual, _RESIDUAL_TOP), min(fit.samples, 0xFFFF)),
            p.CalibrationResult(fit.kx, fit.ky)]


#: standard uncertainties in the expanded uncertainty a calibration reports: three, so that
#: the stated uncertainty covers the error of every sweep the truth sequences draw
COVERAGE = 3.0
_SIGMA_TOP = 0xFFFF * 0.01  #: N/m, CalibrationFit's uncertainty fields' range
_PULL_TOP = 0x7FFF * 2e-6  #: m, CalibrationSample's pull's
_TENSION_TOP = 0x7FFF * 2e-4  #: N, its tension's and fit's
_RESIDUAL_TOP = 0xFFFF * 1e-4  #: N, its residual's
