"""The board side's ``kirispoon`` sub-commands: ``sim``, ``scene``, ``sheet-plot``.

Registered through the ``kirispoon.commands`` entry point, so ``host_driver.cli`` finds them
without importing the firmware model. Millimetres appear only in flags named ``_mm``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_sim_command(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="run the simulated board behind a real port (real time)",
                       description="Print the target on the first line, then serve.")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--serial", action="store_true", help="a raw pty (default)")
    where.add_argument("--tcp", metavar="HOST:PORT", help="socket:// endpoint (port 0: any)")
    where.add_argument("--slcan", action="store_true", help="an emulated SLCAN adapter on a pty")
    p.add_argument("--sheet", default="E", help="sheet A..E (default E, the Kiri-Spoon sheet)")
    p.add_argument("--scene", help="take food, faults and string slack from a scene")
    p.add_argument("--food", help="food in the spoon: grape, cheese, sausage, almond")
    p.add_argument("--node-id", type=int, default=None, help="CAN node id (default: param)")
    p.add_argument("--params", type=Path, help="parameter flash file, kept across restarts")
    p.add_argument("--speed", type=float, default=1.0, help="simulated s per wall s")
    p.add_argument("--duration", type=float, help="stop after this many wall seconds")
    p.add_argument("--poll-ms", type=float, default=5.0,
                   help="ms after a frame spent polling the port instead of sleeping (lower "
                        "latency for a host in a loop, a busy core meanwhile; 0: never)")
    p.add_argument("--foxglove", nargs="?", const="127.0.0.1:8765", metavar="HOST:PORT",
                   help="serve a live Foxglove view (default 127.0.0.1:8765; the viz extra)")
    p.set_defaults(func=_run_sim)


def _run_sim(args) -> int:
    from .serve.server import ServerOptions, serve_forever
    port, host, tcp_port = "serial", "127.0.0.1", 0
    if args.tcp:
        port = "tcp"
        host, _, tcp_port = args.tcp.rpartition(":")
        host = host or "127.0.0.1"
        tcp_port = int(tcp_port)
    elif args.slcan:
        port = "slcan"
    from protocol.errors import ProtocolError
    from protocol.foxglove_live import ViewerMissing, parse_address
    try:
        view = parse_address(args.foxglove) if args.foxglove else None
    except ProtocolError as exc:  # (a bad HOST:PORT)
        print(exc, file=sys.stderr)
        return 2
    try:
        serve_forever(ServerOptions(port=port, tcp_host=host, tcp_port=tcp_port,
                                    sheet=args.sheet, scene=args.scene, food=args.food,
                                    node_id=args.node_id, params=args.params,
                                    speed=args.speed, duration=args.duration,
                                    poll_after_rx=args.poll_ms * 1e-3, foxglove=view))
    except ViewerMissing as exc:
        print(exc, file=sys.stderr)
        return 2
    return 0


def add_scene_command(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scene", help="run a scene with the project's firmware (simulated time)")
    p.add_argument("name", nargs="?", help="scene name (see --list)")
    p.add_argument("--list", action="store_true", help="list the scenes")
    p.add_argument("--json", action="store_true", help="print {scene, metrics} as JSON")
    p.add_argument("--plot", type=Path, help="write depth, tension, current against time")
    p.add_argument("--sheet", default="E")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-feedforward", action="store_true", help="switch the feedforward off")
    p.add_argument("--mcap", type=Path, help="write the run as MCAP: the board's belief "
                   "(/board/...) and the plant's truth (/truth/plant), for Foxglove")
    p.add_argument("--profile", choices=["json", "ros2"], default="json",
                   help="--mcap's: JSON schemas (Foxglove), or ros2: standard ROS 2 messages "
                        "in CDR (a JointState for the pull), for ros2 bag, rosbags, PlotJuggler")
    p.add_argument("--fidelity", choices=["default", "reduced"],
                   help="override the scene's own: reduced steps plant and board once a "
                        "depth tick (1 kHz; no 10 kHz current dynamics)")
    p.set_defaults(func=_run_scene)


def _run_scene(args) -> int:
    from .sheet.kirigami import SHEETS
    from .scenes.runner import run_scene
    from .scenes.catalog import SCENES
    from .scenes.runner import contributed_scenes
    contributed = contributed_scenes()
    if args.list or not args.name:
        for s in SCENES.values():
            print(f"{s.name:14s} {s.description}")
        for name, c in contributed.items():
            print(f"{name:14s} {c.description}")
        return 0
    if args.name in contributed and args.mcap and args.profile != "json":
        print(f"kirispoon scene: {args.name} writes its MCAP with JSON schemas only (the "
              f"ros2 profile is the catalog scenes')", file=sys.stderr)
        return 2
    if args.name in contributed:  # (the user study's: on the embedded board, reduced order)
        result = contributed[args.name].run(args.name, fidelity=args.fidelity or "reduced",
                                            mcap=args.mcap)
        if args.mcap:
            print(f"wrote {args.mcap}", file=sys.stderr)
    elif args.name not in SCENES:
        print(f"unknown scene {args.name!r}; see kirispoon scene --list", file=sys.stderr)
        return 2
    else:
        result = _run_catalog_scene(args, run_scene, SHEETS)
    if args.plot:
        from .scenes.plots import plot_trace
        plot_trace(result.trace.arrays(), args.plot, title=f"scene {args.name}")
    if args.json:
        print(json.dumps({"scene": result.scene, "metrics": result.metrics}))
    else:
        print(f"scene {result.scene}")
        for k, v in result.metrics.items():
            print(f"  {k:18s} {v}")
    return 0


def _run_catalog_scene(args, run_scene, sheets):
    from .plant import FIDELITIES
    trace = None
    if args.mcap:
        from .scenes.mcap_trace import open_trace
        trace = open_trace(args.mcap, args.name, args.profile)
    try:
        result = run_scene(args.name, sheet=sheets[args.sheet.upper()], seed=args.seed,
                           feedforward=not args.no_feedforward,
                           fidelity=FIDELITIES[args.fidelity] if args.fidelity else None,
                           observe=trace)
    finally:
        if trace is not None:
            trace.close()
    if trace is not None:
        print(f"wrote {args.mcap}: " + ", ".join(f"{t} {n}" for t, n in trace.counts.items()),
              file=sys.stderr)
    return result


def add_sheet_plot_command(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sheet-plot", help="width, depth and force against pull (paper Fig. 4a-c)")
    p.add_argument("--sheet", default="E")
    p.add_argument("--out", type=Path, default=Path("sheet.png"))
    p.set_defaults(func=_run_sheet_plot)


def _run_sheet_plot(args) -> int:
    from .sheet.kirigami import SHEETS
    from .scenes.plots import plot_sheet
    plot_sheet(SHEETS[args.sheet.upper()], args.out)
    print(f"wrote {args.out}")
    return 0
