"""``kirispoon console TARGET``: a person's console on prompt_toolkit.

Millimetres and newtons at this edge: ``depth 8`` is 8 mm; parameters in metres show and take
millimetres (m/s as mm/s). With a terminal it has completion, history and a live ``watch``.
Nothing prints while the prompt is up (``watch`` runs between prompts), so every line is
printed straight away, never through ``patch_stdout``'s thread: that thread could flush a
command's first line after the next prompt had been drawn, onto it. With a pipe on stdin it
runs the lines as a script, prints each result, and exits non-zero at the first error.
"""
from __future__ import annotations

import shlex
import sys
import threading
import time

from protocol import params as regmap

from . import connect
from .client import KiriSpoon
from .errors import KiriSpoonError

HELP = """\
open                 spoon shape (open_depth)
close                wrap the food (close_depth, stops on contact)
depth MM             bowl depth in mm
disp MM              raw pull in mm
home | stop | disable | clear
calibrate [save]     measure the sheet's kx, ky on the board (save: keep them, home)
status               one status line
watch [HZ] [S] [--foxglove [HOST:PORT]]
                     live telemetry (Ctrl-C stops; in a script: for S seconds, default 1);
                     --foxglove also serves it and the status on a Foxglove WebSocket
                     (127.0.0.1:8765 by default; the viz extra)
param get NAME | param set NAME VALUE | param save | param list
info                 device identity
help | quit"""

COMMANDS = ["open", "close", "depth", "disp", "home", "stop", "disable", "clear", "status",
            "calibrate", "watch", "param", "info", "help", "quit"]

#: Hz of the status group a watch serves to its live view (the telemetry: at its rate)
VIEW_STATUS_RATE = 10.0

_SCALE = {"m": (1e3, "mm"), "m/s": (1e3, "mm/s"), "m/s^2": (1e3, "mm/s^2")}


class ConsoleError(KiriSpoonError):
    """A console line that could not be run (bad syntax or arguments)."""


def _human(par: regmap.Param, value: float) -> str:
    scale, unit = _SCALE.get(par.unit, (1.0, par.unit))
    return f"{par.name} = {value * scale:.6g} {unit}".rstrip()


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConsoleError(f"{what} must be a number, got {text!r}") from None


class Console:
    """Executes console lines against a connected spoon; ``out`` receives the text."""

    def __init__(self, spoon: KiriSpoon, out=print):
        self.spoon = spoon
        self.out = out

    def run_line(self, line: str, interactive: bool = False) -> bool:
        """Run one line; False means quit."""
        try:
            words = shlex.split(line)
        except ValueError as exc:
            raise ConsoleError(str(exc)) from None
        if not words or words[0].startswith("#"):
            return True
        cmd, args = words[0].lower(), words[1:]
        s = self.spoon
        if cmd in ("quit", "exit"):
            return False
        if cmd == "help":
            self.out(HELP)
        elif cmd in ("open", "close", "home"):
            self.out(str(getattr(s, cmd)()))
        elif cmd in ("depth", "disp"):
            if len(args) != 1:
                raise ConsoleError(f"usage: {cmd} MM")
            mm = _number(args[0], cmd)
            st = s.set_depth(mm * 1e-3) if cmd == "depth" else s.set_displacement(mm * 1e-3)
            self.out(str(st))
        elif cmd in ("stop", "disable"):
            getattr(s, cmd)()
            self.out("ok")
        elif cmd == "clear":
            s.clear_faults()
            self.out("ok")
        elif cmd == "status":
            self.out(str(s.status()))
        elif cmd == "calibrate":
            if args not in ([], ["save"]):
                raise ConsoleError("usage: calibrate [save]")
            self.out(s.calibrate(save=bool(args)).summary())
        elif cmd == "info":
            i = s.identify()
            self.out(f"firmware {'.'.join(map(str, i.firmware_version))} protocol "
                     f"{i.protocol_version} sheet {i.sheet} node {i.node_id} "
                     f"depth limit {s.depth_limit * 1e3:.3f} mm")
        elif cmd == "watch":
            self._watch(args, interactive)
        elif cmd == "param":
            self._param(args)
        else:
            raise ConsoleError(f"unknown command {cmd!r}; try help")
        return True

    def _param(self, args: list[str]) -> None:
        if not args:
            raise ConsoleError("usage: param get NAME | set NAME VALUE | save | list")
        sub = args[0]
        if sub == "list":
            for par in regmap.PARAMS:
                self.out(f"{par.name:22s} {par.access.value:4s} {_human(par, par.default)}")
        elif sub == "save":
            self.spoon.save_params()
            self.out("saved")
        elif sub == "get" and len(args) == 2:
            par = self.spoon.describe_param(args[1])
            self.out(_human(par, self.spoon.get_param(par.name)))
        elif sub == "set" and len(args) == 3:
            par = self.spoon.describe_param(args[1])
            scale, _ = _SCALE.get(par.unit, (1.0, ""))
            value = self.spoon.set_param(par.name, _number(args[2], par.name) / scale)
            self.out(_human(par, value))
        else:
            raise ConsoleError("usage: param get NAME | set NAME VALUE | save | list")

    def _watch(self, args: list[str], interactive: bool) -> None:
        address = view = None
        if "--foxglove" in args:
            at = args.index("--foxglove")
            address = args[at + 1] if at + 1 < len(args) else ""
            args = args[:at]
        rate = int(_number(args[0], "rate")) if args else 20
        seconds = _number(args[1], "seconds") if len(args) > 1 else (None if interactive
                                                                      else 1.0)
        if address is not None:
            view = self._live_view(address)
        spoon = self.spoon
        stop = threading.Event()

        def show(sample):
            self.out(f"#{sample.counter:5d} depth {sample.depth * 1e3:7.3f} mm  tension "
                     f"{sample.tension:6.3f} N  current {sample.current:6.3f} A"
                     + (f"  (gap {sample.gap})" if sample.gap else ""))
            if view is not None:
                view.log(sample.message(), round(sample.time * 1e9))

        unregister = spoon.on_telemetry(show)
        spoon.set_telemetry_rate(rate)
        clock = spoon.link.now
        start, wall_start = clock(), time.monotonic()
        end = None if seconds is None else start + seconds
        try:
            if seconds is None:
                self.out("watching; press Enter or Ctrl-C to stop")
                def stop_on_enter() -> None:
                    sys.stdin.readline()
                    stop.set()
                threading.Thread(target=stop_on_enter, daemon=True).start()
            # the status group at VIEW_STATUS_RATE for the view; else just the time passing
            period = 1.0 / VIEW_STATUS_RATE if view is not None else 0.1
            while not stop.is_set() and (end is None or clock() < end):
                spoon.link.wait(lambda: stop.is_set(), period if end is None
                                else min(period, end - clock()))
                if view is not None:
                    stamp = round(clock() * 1e9)
                    for msg in spoon.status().messages():
                        view.log(msg, stamp)
                if end is None:  # a person watching: in real time, also on sim:'s clock
                    stop.wait(max(0.0, (clock() - start) - (time.monotonic() - wall_start)))
        except KeyboardInterrupt:
            pass
        finally:
            spoon.set_telemetry_rate(0)
            unregister()
            if view is not None:
                view.close()

    def _live_view(self, address: str):
        """A Foxglove server at ``address`` (``HOST:PORT``; the default if empty)."""
        from protocol.errors import ProtocolError
        from protocol.foxglove_live import DEFAULT_ADDRESS, FoxgloveServer, parse_address
        try:
            view = FoxgloveServer(*(parse_address(address) if address else DEFAULT_ADDRESS))
        except ProtocolError as exc:  # (ViewerMissing names the extra)
            raise ConsoleError(str(exc)) from None
        self.out(f"foxglove: {view.url}")
        return view


def _script(console: Console, lines) -> int:
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        print(f"> {line.rstrip()}")
        try:
            if not console.run_line(line):
                return 0
        except KiriSpoonError as exc:
            print(f"error on line {n}: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
    return 0


def _interactive(console: Console) -> int:
    from prompt_toolkit import PromptSession
    from prompt_toolkit.completion import NestedCompleter
    from prompt_toolkit.history import InMemoryHistory

    names = {name: None for name in regmap.BY_NAME}
    completer = NestedCompleter.from_nested_dict({
        **{c: None for c in COMMANDS},
        "param": {"get": names, "set": names, "save": None, "list": None}})
    session: PromptSession[str] = PromptSession(history=InMemoryHistory(),
                                                completer=completer)
    print("Kiri-Spoon console. Lengths in mm, forces in N. Type help.")
    while True:
        try:
            line = session.prompt("kirispoon> ")
        except (EOFError, KeyboardInterrupt):
            return 0
        try:
            if not console.run_line(line, interactive=True):
                return 0
        except KiriSpoonError as exc:
            print(f"error: {type(exc).__name__}: {exc}")


def run_console(target: str) -> int:
    try:
        spoon = connect(target)
    except KiriSpoonError as exc:
        print(f"cannot connect to {target}: {exc}", file=sys.stderr)
        return 1
    with spoon:
        console = Console(spoon)
        if sys.stdin.isatty():
            return _interactive(console)
        return _script(console, sys.stdin)
