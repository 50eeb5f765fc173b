"""`crisp ...`: a thin shell over the library. CrispError -> one line on stderr, exit 2."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from crisp.errors import CrispError


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r} is not WxH, e.g. 480x360") from None
    if w < 16 or h < 16 or w > 4096 or h > 4096:
        raise argparse.ArgumentTypeError(f"size {text!r} must be between 16x16 and 4096x4096")
    return w, h


class Progress:
    """A one-line progress bar on stderr (silent when stderr is not a terminal and quiet)."""

    def __init__(self, label: str, stream=None) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        if not getattr(self.stream, "isatty", lambda: False)():
            if done >= total:  # logs get one line per bar, not a stream of redraws
                self.stream.write(f"{self.label}: {done}/{total}\n")
            return
        width = 30
        filled = int(width * done / max(total, 1))
        pct = int(100 * done / max(total, 1))
        if pct == self._last and done != total:
            return
        self._last = pct
        bar = "#" * filled + "-" * (width - filled)
        end = "\n" if done >= total else ""
        self.stream.write(f"\r{self.label} [{bar}] {done}/{total}{end}")
        self.stream.flush()


def _cmd_robots(args: argparse.Namespace) -> int:
    from crisp.robot import known_robot_names

    rows = known_robot_names()
    width = max(len(n) for n, _ in rows)
    for name, category in rows:
        print(f"{name:<{width}}  {category}")
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    from crisp.inspect_cmd import inspect_robot, joint_table

    out = Path(args.out or f"crisp-out/inspect-{Path(str(args.robot)).name.rstrip('/')}")
    report = inspect_robot(args.robot, out, size=args.size, keyframe=args.keyframe,
                           progress=Progress("rendering D_visual"))
    print(joint_table(report.profile))
    print()
    print(report.profile.morphology)
    for w in report.profile.warnings:
        print(f"note: {w}")
    print(f"\nwrote {out}/robot.json, morphology.txt, overview.png and "
          f"{len(report.dictionary.entries)} images in {out}/joints/")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="crisp", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("robots", help="list the robots crisp can load by name")
    p.set_defaults(run=_cmd_robots)

    p = sub.add_parser("inspect", help="analyze a robot and render its visual dictionary")
    p.add_argument("robot", help="menagerie name, built-in name, MJCF/URDF file or robot folder")
    p.add_argument("--out", help="output folder (default crisp-out/inspect-ROBOT)")
    p.add_argument("--size", type=parse_size, default=(480, 360), help="image size WxH")
    p.add_argument("--keyframe", help="model keyframe to use as the default pose")
    p.set_defaults(run=_cmd_inspect)

    for register in _extra_commands():
        register(sub)
    return parser


def _extra_commands() -> list[Callable[[argparse._SubParsersAction], None]]:
    from crisp import generate_cmd, render_cmd

    return [render_cmd.register, generate_cmd.register]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except CrispError as err:
        print(f"crisp: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `crisp robots | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("crisp: interrupted; files written so far are complete", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
