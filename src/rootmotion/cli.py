"""The ``rootmotion`` command line: a thin layer over the library.

Every subcommand reports bad input as one line ``path: line N: problem`` on stderr and
exits with code 2; commands over several files report each bad file and go on.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Callable, Sequence

from .errors import RootmotionError

EXIT_BAD_INPUT = 2


def _inspect(args: argparse.Namespace) -> int:
    from .formats import load

    failed = 0
    rows = []
    for path in args.files:
        try:
            motion = load(path)
        except RootmotionError as error:
            print(error, file=sys.stderr)
            failed += 1
            continue
        rows.append(
            {
                "file": path,
                "frames": motion.num_frames,
                "fps": motion.fps,
                "duration_s": round(motion.duration, 4),
                "joints": motion.num_joints,
                "root": motion.joint_names[motion.root],
                "skeleton_height_cm": round(motion.skeleton_height(), 2),
                "distance_travelled_cm": round(motion.distance_travelled(), 2),
            }
        )
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            print(
                f"{row['file']}: {row['frames']} frames at {row['fps']:g} fps ({row['duration_s']:.2f} s), "
                f"{row['joints']} joints, root {row['root']}, skeleton height {row['skeleton_height_cm']:.1f} cm, "
                f"travelled {row['distance_travelled_cm']:.1f} cm"
            )
    return EXIT_BAD_INPUT if failed else 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(prog="rootmotion", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rootmotion {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    inspect = commands.add_parser("inspect", help="summarise motion files (frames, fps, root, height, distance)")
    inspect.add_argument("files", nargs="+", metavar="FILE", help=".bvh, .bvh.gz or AMASS .npz")
    inspect.add_argument("--json", action="store_true", help="print JSON for machines")
    inspect.set_defaults(run=_inspect)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return run(args)
    except RootmotionError as error:
        print(error, file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
