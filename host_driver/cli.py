"""The ``kirispoon`` command. ``console``, ``demo`` and ``record`` live here; ``sim``, ``scene``,
``bench``, ``report`` and the rest are contributed by the other packages through the
``kirispoon.commands`` entry point (so this package imports none of them)."""
from __future__ import annotations

import argparse
import os
import sys
from importlib.metadata import entry_points

import protocol as p
from protocol import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="kirispoon", description="Kiri-Spoon tools")
    builds = "".join(f"; {ep.load()()}" for ep in entry_points(group="kirispoon.build"))
    parser.add_argument("--version", action="version", version=f"kirispoon {__version__} "
                        f"(wire protocol {p.PROTOCOL_VERSION}{builds})")
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("console", help="interactive console (reads a script from a pipe)")
    c.add_argument("target", help="as printed by `kirispoon sim`, e.g. /dev/pts/3")
    c.set_defaults(func=_console)
    d = sub.add_parser("demo", help="the main job: simulator behind a pty, home, open, grasp")
    d.add_argument("--plot", default="kirispoon-demo.png", help="PNG to write")
    d.add_argument("--food", default="grape")
    d.set_defaults(func=_demo)
    r = sub.add_parser("record", help="a board's telemetry and status as MCAP (any target)")
    r.add_argument("target", help="as for connect(): /dev/pts/3, socket://..., sim:, ...")
    r.add_argument("--out", required=True, help="MCAP file to write")
    r.add_argument("--rate", type=int, default=1000, help="telemetry rate, Hz (default 1000)")
    r.add_argument("--seconds", type=float, help="stop after this long (default: Ctrl-C)")
    r.add_argument("--profile", choices=["json", "ros2"], default="json",
                   help="JSON schemas (Foxglove), or ros2: standard ROS 2 messages in CDR "
                        "(a JointState for the pull), for ros2 bag, rosbags, PlotJuggler")
    r.set_defaults(func=_record)
    b = sub.add_parser("ros2-bridge", help="the board on a ROS 2 domain over DDS: joint "
                       "state, depth, diagnostics; depth commands (the ros2 extra)")
    b.add_argument("target", help="as for connect(): /dev/pts/3, socket://..., sim:, ...")
    b.add_argument("--rate", type=float, default=100.0, help="status samples a second")
    b.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")),
                   help="DDS domain (default ROS_DOMAIN_ID, else 0)")
    b.add_argument("--seconds", type=float, help="stop after this long (default: Ctrl-C)")
    b.set_defaults(func=_ros2_bridge)
    k = sub.add_parser("calibrate", help="measure the sheet's kx, ky on the board (any target)")
    k.add_argument("target", help="as for connect(): /dev/pts/3, socket://..., sim:, ...")
    k.add_argument("--save", action="store_true", help="write them, keep them, and home")
    k.add_argument("--json", action="store_true", help="the report as one JSON object")
    k.add_argument("--plot", metavar="FILE", help="PNG: tension against pull in and out, "
                   "the fit, the residual")
    k.set_defaults(func=_calibrate)
    g = sub.add_parser("plot-mcap", help="the shipped Foxglove layout's panels from an MCAP "
                       "file, as a PNG (no Foxglove needed)")
    g.add_argument("mcap", help="a file from `kirispoon record` or `kirispoon scene --mcap`")
    g.add_argument("--out", required=True, help="PNG to write")
    g.set_defaults(func=_plot_mcap)
    for ep in sorted(entry_points(group="kirispoon.commands"), key=lambda e: e.name):
        ep.load()(sub)
    return parser


def _console(args) -> int:
    from .console import run_console
    return run_console(args.target)


def _demo(args) -> int:
    from .demo import run_demo
    return run_demo(args.plot, args.food)


def _record(args) -> int:
    from .record import record
    summary = record(args.target, args.out, args.rate, args.seconds, profile=args.profile)
    return 0 if summary["ended"] in ("time", "interrupted") else 1


def _ros2_bridge(args) -> int:
    from .ros2_bridge import main as bridge
    return bridge(args.target, args.rate, args.domain, args.seconds)


def _calibrate(args) -> int:
    import json

    from . import connect
    from .errors import CalibrationError, KiriSpoonError
    try:
        with connect(args.target) as spoon:
            result = spoon.calibrate(save=args.save)
    except KiriSpoonError as exc:  # (a named error: said, not a traceback)
        reason = exc.reason if isinstance(exc, CalibrationError) else str(exc)
        print(json.dumps({"error": str(reason)}) if args.json else exc, file=sys.stderr)
        return 1
    if args.plot:
        from .calibration import plot
        plot(result, args.plot)
    print(json.dumps(result.as_dict()) if args.json else result.summary())
    return 0


def _plot_mcap(args) -> int:
    from .layout_plot import PlotError, plot_layout
    try:
        drawn = plot_layout(args.mcap, args.out)
    except PlotError as exc:
        print(exc, file=sys.stderr)
        return 1
    print(f"wrote {args.out}: {len(drawn)} paths of the layout")
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())

