#!/usr/bin/env python
"""Safe with a patient inside: measure what a clinical-engineering review asks, and print it.

For the default scenario (or ``--config FILE``):

1. safety stops of every controller, and the patient-effort metrics (work per cycle, the
   fraction of the gait the robot assists / resists);
2. a scripted patient who resists hard at the knee mid-swing: when the supervisor stops, against
   the configured time;
3. the first-second peak torque rate with and without the smooth start;
4. the comparison table with actuator realism (delay, torque lag, friction) off and on;
5. the energy the variable impedance of IMP-ASMC produces over ten gait cycles, without a tank,
   with an unlimited tank (the same piecewise-constant integration, never refused) and with
   energy tanks, and the interaction torques with and without the guard.

Example:
    python scripts/safety_report.py --json results/safety.json
"""

from exopin.cli.cmd_safety import main
from exopin.cli.common import run

if __name__ == "__main__":
    run(main)
