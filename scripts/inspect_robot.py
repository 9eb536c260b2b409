#!/usr/bin/env python
"""Inspect an exoskeleton before simulating it: what each joint is and what the gait asks of it.

For each active joint: its axis in the pelvis (base) frame at the neutral pose, its role (hip,
knee, ankle), plane and clinical sign and how they were found (exopin.model.roles), its effective
inertia over the gait, the gravity torque and the reference torque demand against its effort
limit (exopin.model.inspection); then the [robot], [trajectory.mapping] and [impedance] tables to
run it, as TOML (--write-config writes them: scripts/simulate.py --config FILE accepts the file as
is).

Examples:
    python scripts/inspect_robot.py --urdf tests/data/family/exo_2dof_pitch.urdf
    python scripts/inspect_robot.py --urdf g1 --joints left_hip_pitch_joint,left_knee_joint
    python scripts/inspect_robot.py --urdf my_exo.urdf --write-config my.toml
"""

from exopin.cli.cmd_inspect import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
