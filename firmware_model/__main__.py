"""``python -m firmware_model sim ...``: the board-side commands without the host CLI."""
import argparse
import sys

from .cli import add_scene_command, add_sheet_plot_command, add_sim_command


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m firmware_model")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (add_sim_command, add_scene_command, add_sheet_plot_command):
        add(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
