"""The ``vinum`` command line.

Each module in this package adds one group of subcommands by defining
``register(subparsers)``, which adds its parsers and sets ``func`` on them; ``main``
discovers the modules, parses the arguments and runs the chosen command. User
errors (:class:`vinum_bt.errors.VinumError`) print their positioned diagnostics and
exit with code 2, never a traceback; an interrupt exits with 130.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from vinum_bt.errors import VinumError

__all__ = ["main", "build_parser"]


# Optional dependencies a command may need, and how to get each.
_OPTIONAL = {
    "torch": "Mask R-CNN needs the detector extra: pip install 'vinum_bt[detector]'",
    "torchvision": "Mask R-CNN needs the detector extra: pip install 'vinum_bt[detector]'",
    "rclpy": "--robot ros2 runs on a ROS 2 Jazzy machine: source /opt/ros/jazzy/setup.bash first",
    "ray": "--ray needs the cluster extra: pip install 'vinum_bt[cluster]'",
}


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad command line exits 2 with one clear line (argparse's own rule)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (hint: `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The full parser, with every command module's subcommands."""
    parser = _Parser(prog="vinum", description="Behaviour-tree mission executive for vineyard quadrupeds.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module_info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{module_info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``vinum`` with ``argv`` (default: the process arguments); returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in args_list:  # ROS 2 arguments (ros2 run / launch) are rclpy's, read from sys.argv
        args_list = args_list[: args_list.index("--ros-args")]
    parser = build_parser()
    if not args_list:
        args_list = ["run"]  # the main job: the default simulated mission
    args = parser.parse_args(args_list)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except VinumError as exc:
        for diagnostic in exc.diagnostics:
            print(diagnostic.format(), file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:
        fix = _OPTIONAL.get((exc.name or "").split(".")[0])
        if fix is None:
            raise
        print(f"vinum: error: {exc.name} is not installed (hint: {fix})", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
