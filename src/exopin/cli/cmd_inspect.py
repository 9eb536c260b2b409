"""Inspect an exoskeleton before simulating it: what each joint is and what the gait asks of it.

For each active joint: its axis in the pelvis (base) frame at the neutral pose, its role (hip,
knee, ankle), plane and clinical sign and how they were found (exopin.model.roles), its effective
inertia over the gait, the gravity torque and the reference torque demand against its effort
limit (exopin.model.inspection); then the [robot], [trajectory.mapping] and [impedance] tables to
run it, as TOML (--write-config writes them: exopin simulate --config FILE accepts the file as
is).

Examples:
    exopin inspect --urdf tests/data/family/exo_2dof_pitch.urdf
    exopin inspect --urdf g1 --joints left_hip_pitch_joint,left_knee_joint
    exopin inspect --urdf my_exo.urdf --write-config my.toml

From a source checkout, ``python scripts/inspect_robot.py ...`` takes the same options.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from exopin.cli import common
from exopin.cli.common import Parser, add_config_option, write_text_atomic

VERB = "inspect"


def parser() -> argparse.ArgumentParser:
    """The options of ``exopin inspect``."""
    p = Parser(VERB, __doc__)
    p.add_argument(
        "--urdf",
        metavar="FILE|NAME",
        type=common.not_empty,
        help="a URDF or an example-robot-data name (default: the config's, the shipped 3-DOF leg)",
    )
    add_config_option(p)
    p.add_argument(
        "--joints",
        type=common.names(what="joint"),
        metavar="A,B,...",
        help="the active joints, comma-separated (default: the config's [robot] joints)",
    )
    p.add_argument(
        "--trajectory",
        type=common.not_empty,
        help="natural | second | a .csv/.mot/.sto file (default: the config's, natural)",
    )
    p.add_argument(
        "--write-config",
        metavar="FILE.toml",
        type=common.not_empty,
        help="write the proposed TOML there (default: print it only)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``exopin inspect``: the options, the output and the configuration are checked first."""
    args = parser().parse_args(argv)
    if args.write_config:  # checked before the robot is inspected
        from exopin.cli.common import check_output_file

        check_output_file(args.write_config, "--write-config")
    from exopin.cli.common import load_config_or_print
    from exopin.model.inspection import format_report, inspect_robot, proposed_config
    from exopin.scenario import build_robot
    from exopin.scenario.nominal import resolve_path

    overrides = {"robot.urdf": args.urdf, "scenario.trajectory": args.trajectory}
    if args.joints is not None:
        overrides["robot.joints"] = list(args.joints)
    config = load_config_or_print(args, overrides)
    if config is None:  # --print-config: printed, no work
        return 0
    robot = build_robot(config)
    reports = inspect_robot(robot, config)
    urdf = str(config["robot"].get("urdf"))
    if urdf.endswith(".urdf"):
        urdf = str(resolve_path(urdf).resolve())
    text = proposed_config(robot, config, reports, urdf)
    print(format_report(robot, reports, config["scenario"]["trajectory"]))
    print("\n# ---- proposed configuration ----")
    print(text, end="")
    if args.write_config:
        write_text_atomic(Path(args.write_config), text)
        print(f"wrote {args.write_config}")
    return 0
