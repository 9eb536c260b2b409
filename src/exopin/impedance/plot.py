"""Figure of a design: the profiles against their targets over the gait cycle, and the margins."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from exopin.cli.common import atomic_path
from exopin.impedance.certificate import dense_phase
from exopin.impedance.conditions import CONDITIONS, condition_margins
from exopin.impedance.result import ImpedanceDesign
from exopin.impedance.targets import PROFILE_NAMES, PROFILE_UNITS


def design_figure(design: ImpedanceDesign) -> Figure:
    """The figure of a design.

    Diagonal entries of M_d, C_d, K_d (solid) and their targets (dashed) per joint over the gait
    cycle (stance shaded), and the normalised margins of the corrected conditions.
    """
    phase = dense_phase(design.grid, design.dense_factor)
    samples = design.profile.evaluate_phase(phase, design.period)
    values = {"M_d": samples.Md, "C_d": samples.Cd, "K_d": samples.Kd}
    goal = design.targets.sample(phase) if design.targets is not None else None
    n = design.profile.n
    fig = Figure(figsize=(3.2 * n + 1.0, 10.0), layout="constrained")
    gs = fig.add_gridspec(4, n)
    pct = 100.0 * phase
    first = None
    for row, name in enumerate(PROFILE_NAMES):
        for j, joint in enumerate(design.joint_names):
            ax = fig.add_subplot(gs[row, j], sharex=first)
            first = first or ax
            ax.set_xlim(0.0, 100.0)
            ax.axvspan(0.0, 60.0, color="0.93", lw=0)
            ax.plot(pct, values[name][:, j, j], color="C0", label="certified")
            if goal is not None:
                ax.plot(pct, goal[name][:, j, j], "--", color="C3", label="target")
            if row == 0:
                ax.set_title(joint)
            if j == 0:
                ax.set_ylabel(f"{name} [{PROFILE_UNITS[name]}]")
    first.legend(loc="best", fontsize="small")
    margins = condition_margins(samples, design.alpha, "corrected")
    ax = fig.add_subplot(gs[3, :], sharex=first)
    ax.axvspan(0.0, 60.0, color="0.93", lw=0)
    for cond in CONDITIONS["corrected"]:
        need = getattr(design.margins, cond.margin)
        ax.semilogy(pct, np.maximum(margins[cond.key] / need, 1e-3), label=cond.label)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("gait cycle [%] (stance shaded)")
    ax.set_ylabel("margin / required")
    ax.set_title(
        f"α = {design.alpha:.3g} 1/s, T = {design.period:.3g} s, Floquet radius "
        f"{design.certificate.floquet_radius:.2e}"
    )
    ax.legend(loc="best", fontsize="small")
    return fig


def save_design_figure(design: ImpedanceDesign, path: str | os.PathLike[str]) -> Path:
    """Draw :func:`design_figure` and write it atomically (format from the suffix)."""
    fig = design_figure(design)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return Path(path)
