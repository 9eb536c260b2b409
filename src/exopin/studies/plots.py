"""Box plots of a study: the spread over samples of tracking error and interaction torque.

One figure per trajectory, ``box_<trajectory>.png``: a row per metric (RMS tracking error against
the reference each controller tracks, after the first cycle [deg]; RMS interaction torque τ_e
[N·m]), a column per joint, one box per controller (median, quartiles, whiskers at 1.5 IQR,
outliers as points); a logarithmic axis where the values span more than a factor 20. Diverged
runs have no metrics and are left out; their count is under the controller's name.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from exopin.cli.common import atomic_path
from exopin.studies.montecarlo import StudyResult

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import ticker  # noqa: E402

#: (metric key, axis label) of each row.
ROWS = (
    ("rms_error_steady_deg", "RMS error vs θ_track [deg]"),
    ("interaction_rms_nm", "RMS τ_e [N·m]"),
)


def box_plots(result: StudyResult, out_dir: str | Path) -> list[Path]:
    """Write one box-plot figure per trajectory into ``out_dir``; return the paths."""
    grouped = result.grouped()
    controllers = list(result.study.controllers)
    joints = result.joint_names
    written = []
    for trajectory in result.study.trajectories:
        fig, axes = plt.subplots(
            len(ROWS), len(joints), figsize=(4.2 * len(joints), 3.4 * len(ROWS)), squeeze=False
        )
        for row, (key, label) in enumerate(ROWS):
            for j, joint in enumerate(joints):
                ax = axes[row, j]
                data, names = [], []
                for name in controllers:
                    runs = grouped.get((trajectory, name), [])
                    values = np.array([r.metrics[key][j] for r in runs if not r.diverged])
                    diverged = sum(r.diverged for r in runs)
                    data.append(values)
                    names.append(name.upper() + (f"\n({diverged} div.)" if diverged else ""))
                ax.boxplot(data, showfliers=True)
                ax.set_xticks(range(1, len(names) + 1), names)
                ax.tick_params(axis="x", labelrotation=45, labelsize=8)
                finite = np.concatenate([d for d in data if d.size] or [np.ones(1)])
                if finite.min() > 0 and finite.max() > 20 * finite.min():  # decades apart
                    ax.set_yscale("log")
                    ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
                    ax.yaxis.set_minor_formatter(ticker.NullFormatter())
                ax.grid(True, axis="y", alpha=0.3)
                if row == 0:
                    ax.set_title(joint)
                if j == 0:
                    ax.set_ylabel(label)
        study = result.study
        fig.suptitle(
            f"{trajectory} gait: {study.samples} samples, uncertainty "
            f"±{study.config['scenario']['uncertainty']:.0%}, seed {study.seed}"
        )
        fig.tight_layout()
        path = Path(out_dir) / f"box_{trajectory}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
