"""``kirispoon sim``: the simulator standing in for a board behind a real port, in real time.

The loop keeps simulated time on the wall clock (``speed`` x) and waits on the port between
1 ms chunks. A frame that arrives is parsed and answered at once, between cycles (as the
board's UART interrupt does; :meth:`Simulator.serve_link`), and the reply goes straight out:
the round trip costs the link plus ~0.1 ms of board time, and the board never runs ahead of
the wall clock.

Signals act as bench instruments: SIGUSR1 power-cycles the board (flash kept), SIGUSR2 snaps
the string; SIGINT/SIGTERM stop the server.
"""
from __future__ import annotations

import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .os_ports import PtyPort, SlcanPort, TcpPort, wait_readable
from ..firmware.param_store import Flash
from ..sheet.kirigami import SHEETS
from ..plant import FOODS, Plant, SheetLoad
from ..scenes.catalog import SCENES
from ..scenes.runner import PLANT_EVENTS, apply_plant_event
from ..sim.simulator import Simulator



@dataclass
class ServerOptions:
    port: str = "serial"             #: "serial", "tcp" or "slcan"
    tcp_host: str = "127.0.0.1"
    tcp_port: int = 0
    sheet: str = "E"
    scene: str | None = None
    food: str | None = None
    node_id: int = 1
    params: Path | None = None       #: parameter flash file (kept across restarts)
    speed: float = 1.0               #: simulated seconds per wall second
    duration: float | None = None    #: stop after this many wall seconds
    #: s after a frame during which the server polls its port instead of sleeping on it
    #: (lower latency for a host in a loop, at the cost of a busy core meanwhile); 0: never
    poll_after_rx: float = 0.005
    #: ``(host, port)`` of a live Foxglove view (:mod:`.live_view`), or None
    foxglove: tuple[str, int] | None = None


def build_simulator(opts: ServerOptions) -> Simulator:
    sheet = SHEETS[opts.sheet.upper()]
    scene = SCENES[opts.scene] if opts.scene else None
    food = opts.food or (scene.food if scene else None)
    plant = Plant(load=SheetLoad(sheet), food=FOODS[food] if food else None,
                  string_offset=scene.string_offset if scene else 0.0)
    link = "can" if opts.port in ("slcan", "can") else "serial"
    return Simulator(plant=plant, sheet=sheet, link=link, node_id=opts.node_id,
                     flash=Flash(opts.params))


class Server:
    """Owns the port and the simulator; :meth:`run` serves until stopped."""

    def __init__(self, opts: ServerOptions, port=None):
        """``port`` overrides ``opts.port`` with a ready port object (e.g. a
        :class:`~.os_ports.CanBusPort` on an in-process virtual bus)."""
        self.opts = opts
        self.sim = build_simulator(opts)
        if port is not None:
            self.port = port
        elif opts.port == "tcp":
            self.port = TcpPort(opts.tcp_host, opts.tcp_port)
        elif opts.port == "slcan":
            self.port = SlcanPort()
        else:
            self.port = PtyPort()
        self.stopping = False
        self._last_rx = -1e9
        # not on SLCAN: python-can's reader on the host side needs the other core more
        self._poll_window = 0.0 if opts.port == "slcan" else opts.poll_after_rx
        self._pending_power_cycle = False
        self._scene_events = [e for e in (SCENES[opts.scene].events if opts.scene else ())
                              if e.kind in PLANT_EVENTS]
        self._ready_at: float | None = None
        self.view = None
        if opts.foxglove is not None:
            from .live_view import LiveView
            self.view = LiveView(*opts.foxglove)

    @property
    def target(self) -> str:
        """The string ``connect()`` takes for this server."""
        if self.opts.port == "slcan":
            return f"can:slcan:{self.port.name}?node={self.sim.active_node}"
        return self.port.name

    def install_signals(self) -> None:
        signal.signal(signal.SIGINT, lambda *_: self.stop())
        signal.signal(signal.SIGTERM, lambda *_: self.stop())
        signal.signal(signal.SIGUSR1, lambda *_: setattr(self, "_pending_power_cycle", True))
        signal.signal(signal.SIGUSR2, lambda *_: setattr(self.sim.plant.string, "broken", True))

    def stop(self) -> None:
        self.stopping = True

    def _pump(self) -> bool:
        """Move what the host sent into the board; True if anything came.

        At most a few reads are queued ahead of the board's parser: the rest waits in the
        port (the OS buffer, then the writer blocks), as a UART FIFO would push back, so a
        flood costs neither unbounded memory nor an unresponsive server."""
        if len(self.sim.to_board) >= 4:
            return False
        got = False
        for unit in self.port.read():
            self.sim.host_send(unit)
            got = True
        return got

    def _flush(self) -> None:
        units = self.sim.host_receive()
        if not units:
            return
        if hasattr(self.port, "write_all"):
            self.port.write_all(units)  # one system call for the whole reply group
        else:
            for unit in units:
                self.port.write(unit)

    def _scene_tick(self) -> None:
        if not self._scene_events:
            return
        if self._ready_at is None:
            if self.sim.firmware.homed:
                self._ready_at = self.sim.time
            return
        while self._scene_events and self.sim.time - self._ready_at >= self._scene_events[0].at:
            apply_plant_event(self._scene_events.pop(0), self.sim.plant)

    def run(self) -> None:
        sim = self.sim
        rate = sim.config.pwm_rate * self.opts.speed
        decim = sim.config.decimation
        t0, c0 = time.perf_counter(), sim.cycle
        end = None if self.opts.duration is None else t0 + self.opts.duration
        while not self.stopping:
            now = time.perf_counter()
            if end is not None and now >= end:
                break
            if self._pending_power_cycle:
                self._pending_power_cycle = False
                sim.power_off()
                sim.step(500)   # 50 ms without power
                sim.power_on()
            target = c0 + int((now - t0) * rate)
            behind = target - sim.cycle
            if behind > rate / 4:  # fell a quarter second behind: re-anchor, don't race
                t0, c0 = now, sim.cycle
                behind = 0
            hot = now - self._last_rx < self._poll_window
            if behind > 0:  # catch up, a tick at a time while a host talks: a frame that
                # arrives meanwhile waits for one tick's computation (~40 us), not five.
                # The port is read while catching up too (a UART's interrupt does not wait
                # for the main loop): a server that could not keep pace on a loaded host
                # stepped on without reading, and the heartbeats it never read tripped the
                # watchdog
                if wait_readable(self.port, 0.0) and self._pump():
                    self._last_rx = time.perf_counter()
                    sim.serve_link()
                sim.step(min(behind, decim if hot else decim * 5))
                self._scene_tick()
                self._flush()
                if self.view is not None:
                    self.view.publish(sim)
                continue
            next_tick = (sim.cycle // decim + 1) * decim
            wait = (next_tick - c0) / rate - (now - t0)
            # wait at most one tick, so that a signal is served within a tick; what arrives
            # is answered at once, between cycles (the board's UART interrupt). For a while
            # after a frame the wait polls instead of sleeping: a host in a control loop sends
            # again soon, and a process woken from sleep runs its first tens of microseconds
            # of Python several times slower (most of a 0.5 ms round trip)
            if wait_readable(self.port, 0.0 if hot else min(wait, decim / rate)) and \
                    self._pump():
                self._last_rx = time.perf_counter()
                sim.serve_link()
                self._flush()

    def close(self) -> None:
        self.port.close()
        if self.view is not None:
            self.view.close()


def serve_forever(opts: ServerOptions, out=sys.stdout) -> None:
    """Print the target as the first line, then serve until a signal or ``duration``."""
    server = Server(opts)
    server.install_signals()
    print(server.target, file=out, flush=True)
    if server.view is not None:
        print(f"foxglove: {server.view.url}", file=sys.stderr, flush=True)
    try:
        server.run()
    finally:
        server.close()
