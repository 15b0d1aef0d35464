"""``vinum ros2``: prepare this machine for missions over ROS 2.

    vinum ros2 build-interfaces [--prefix DIR]

``build-interfaces`` generates the interface packages the ``ros`` extra's wheels do not
bring (tf2_msgs' TFMessage, nav2_msgs' NavigateToPose as Jazzy defines it, and
vinum_interfaces' PruneVine) with the system cmake and C/C++ compiler, into DIR
(default: inside this virtual environment, where ``vinum run --robot ros2`` and
``vinum sim serve --ros2`` find it without any variables exported). With
/opt/ros/jazzy sourced only what the system lacks is built (vinum_interfaces).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vinum_bt.cli.argtypes import number

__all__ = ["register"]


def _build(args: argparse.Namespace) -> int:
    from vinum_bt.robot.ros2.workspace import build_interfaces, default_prefix

    prefix = build_interfaces(args.prefix or default_prefix(), jobs=args.jobs)
    print(f"interfaces installed in {prefix}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum ros2 build-interfaces``."""
    ros2 = subparsers.add_parser("ros2", help="ROS 2 set-up: build the interface packages", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ros2.add_subparsers(dest="ros2_command", metavar="SUBCOMMAND", parser_class=type(ros2))
    build = sub.add_parser("build-interfaces", help="generate tf2_msgs, nav2_msgs (NavigateToPose) and vinum_interfaces")
    build.add_argument("--prefix", type=Path, help="install prefix (default: inside this environment; $VINUM_ROS2_PREFIX overrides)")
    build.add_argument("--jobs", type=number(int, low=1, high=256), default=2, help="parallel compile jobs (default 2)")
    build.set_defaults(func=_build)
