"""The paper's figures (Fig 3–7) and Table 2, drawn from run logs with matplotlib.

Each function takes the logs of one trajectory by controller name and returns a Figure; the
caller saves it (``save_figure`` writes atomically). Angles are shown in degrees, torques in N·m,
time in seconds. A run the safety supervisor stopped gets a vertical dashed line at the stop, in
its colour, on every panel where its curves are drawn: what follows is the stop mode, not the
controller.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from exopin.cli.common import atomic_path  # noqa: E402
from exopin.simulation.log import RunLog  # noqa: E402

#: The resolution of every saved figure [dots per inch].
FIGURE_DPI = 110

COLORS = {
    "imp-asmc": "tab:blue",
    "imp-smc": "tab:orange",
    "imp-ctc": "tab:green",
    "asmc": "tab:red",
    "smc": "tab:purple",
    "ctc": "tab:brown",
    "astsm": "tab:gray",
}


def _joint_axes(n: int, rows: int, title: str):
    fig, axes = plt.subplots(rows, n, figsize=(4.2 * n, 2.6 * rows), sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes


def _label(name: str) -> str:
    return name.upper()


def _mark_stop(ax, log: RunLog, color: str | None = None) -> None:
    """A vertical line at the first safety stop of ``log`` (nothing without a stop)."""
    stops = log.stops
    if stops:
        e = stops[0]
        ax.axvline(
            e["time"],
            color=color or COLORS.get(log.controller, "k"),
            ls="--",
            lw=1.0,
            label=f"{_label(log.controller)} stop {e['time']:.2f} s ({e['kind']})",
        )


def tracking_figure(logs: Mapping[str, RunLog], lead: str, others: Sequence[str], title: str):
    """Fig 3 / Fig 7: θ, θ_d (and θ_r) of ``lead``; tracking errors θ − θ_r of every controller."""
    base = logs[lead]
    n = len(base.joint_names)
    fig, axes = _joint_axes(n, 2, title)
    for j, joint in enumerate(base.joint_names):
        ax = axes[0, j]
        ax.plot(base.t, np.degrees(base.q_d[:, j]), "r-", lw=1.2, label="θ_d (therapist)")
        if not np.allclose(base.q_r, base.q_d):
            ax.plot(base.t, np.degrees(base.q_r[:, j]), "k:", lw=1.0, label="θ_r (compliant)")
        ax.plot(base.t, np.degrees(base.q[:, j]), "b-", lw=0.9, label=f"θ ({_label(lead)})")
        _mark_stop(ax, base, "b")
        ax.set_title(joint)
        ax.set_ylabel("angle [deg]")
        ax = axes[1, j]
        for name in (lead, *others):
            if name in logs:
                log = logs[name]
                ax.plot(
                    log.t,
                    np.degrees(log.q[:, j] - log.q_r[:, j]),
                    lw=0.8,
                    color=COLORS.get(name),
                    label=_label(name),
                )
                _mark_stop(ax, log)
        ax.set_ylabel("θ − θ_r [deg]")
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[1, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def observer_figure(log: RunLog, title: str):
    """Fig 4: the observer's estimates ẑ1, ẑ2, ẑ3 against the true θ, θ̇."""
    n = len(log.joint_names)
    fig, axes = _joint_axes(n, 3, title)
    for j, joint in enumerate(log.joint_names):
        axes[0, j].plot(log.t, np.degrees(log.q[:, j]), "k-", lw=1.0, label="θ (true)")
        axes[0, j].plot(log.t, np.degrees(log.z1[:, j]), "c--", lw=0.8, label="ẑ1")
        axes[0, j].set_ylabel("angle [deg]")
        axes[0, j].set_title(joint)
        axes[1, j].plot(log.t, log.qd[:, j], "k-", lw=1.0, label="θ̇ (true)")
        axes[1, j].plot(log.t, log.z2[:, j], "c--", lw=0.8, label="ẑ2")
        axes[1, j].set_ylabel("velocity [rad/s]")
        axes[2, j].plot(log.t, log.z3[:, j], "m-", lw=0.8, label="ẑ3 (ψ estimate)")
        for row in range(3):
            _mark_stop(axes[row, j], log)
        axes[2, j].set_ylabel("ψ [rad/s²]")
        axes[2, j].set_xlabel("time [s]")
    for row in range(3):
        axes[row, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


#: Fig 4 of the reproduction: the observer's ẑ2 started this far from the true θ̇(0) [rad/s].
OBSERVER_START_OFFSET = 1.0
#: ... and shown over this first part of the run [s] (40/ω0 at the default ω0 = 200 rad/s).
OBSERVER_START_WINDOW = 0.2


def observer_start_runs(
    config: Mapping[str, Any],
    offset: float = OBSERVER_START_OFFSET,
    window: float = OBSERVER_START_WINDOW,
    controller: str = "imp-asmc",
) -> tuple[RunLog, RunLog, np.ndarray]:
    """Two runs of ``controller`` over the first ``window`` seconds of ``config``'s scenario.

    The first with the observer's velocity estimate started ``offset`` [rad/s] away from the true
    θ̇(0) on every joint (``[observer] initial_velocity_offset``), the second warm-started (the
    default): the same plant, patient, disturbance and noise (same seed).

    Returns:
        The run started away, the warm-started run, and the observer's ω0 per joint [rad/s].
    """
    import copy

    from exopin.simulation.comparison import assemble_run
    from exopin.simulation.loop import run

    cfg = copy.deepcopy(dict(config))
    cfg["scenario"] = {**cfg["scenario"], "duration": float(window)}
    warm = copy.deepcopy(cfg)
    warm["observer"] = {
        **cfg.get("observer", {}),
        "initial_estimate": "measured",
        "initial_velocity_offset": 0.0,
    }
    cfg["observer"] = {**warm["observer"], "initial_velocity_offset": float(offset)}
    world, inner = assemble_run(cfg, controller)
    omega0 = world.make_observer().omega0
    return run(world, inner), run(*assemble_run(warm, controller)), omega0


def observer_start_figure(
    log: RunLog, warm: RunLog | None, omega0: np.typing.ArrayLike, title: str
):
    """Fig 4: the velocity estimate ẑ2 converging to the true θ̇ from a start away from it.

    Top row: θ̇ (true) and ẑ2 per joint. Bottom row: |ẑ2 − θ̇| on a log scale with the linear
    ESO's decay from an error e0 in ẑ2 alone, |e0| e^(−ω0 t) |1 + ω0 t − (ω0 t)²| (all three
    poles at −ω0, :mod:`exopin.control.observer`), 5 % of |e0| and the time 10/ω0; with ``warm``,
    the error of the warm-started run (the observer's steady error, which the start cannot remove).

    Args:
        log: the run started away from the true state.
        warm: the same run warm-started, or None.
        omega0: the observer's bandwidth ω0 [rad/s], scalar or per joint.
        title: the figure's title.
    """
    n = len(log.joint_names)
    fig, axes = _joint_axes(n, 2, title)
    t = log.t
    omega0 = np.broadcast_to(np.asarray(omega0, dtype=float), (n,))
    for j, joint in enumerate(log.joint_names):
        x = omega0[j] * t
        shape = np.abs(np.exp(-x) * (1.0 + x - x**2))
        e = log.z2[:, j] - log.qd[:, j]
        e0 = abs(float(e[0]))
        top, bottom = axes[0, j], axes[1, j]
        top.plot(t, log.qd[:, j], "k-", lw=1.2, label="θ̇ (true)")
        top.plot(t, log.z2[:, j], "c-", lw=1.0, label=f"ẑ2 (started {e[0]:+.2g} rad/s away)")
        if warm is not None:
            top.plot(t, warm.z2[:, j], color="0.6", ls="--", lw=0.8, label="ẑ2 (warm start)")
        top.set_title(joint)
        top.set_ylabel("velocity [rad/s]")
        floor = 1e-4 * max(e0, 1e-12)
        bottom.semilogy(t, np.maximum(np.abs(e), floor), "c-", lw=1.0, label="|ẑ2 − θ̇|")
        if warm is not None:
            err = np.abs(warm.z2[:, j] - warm.qd[:, j])
            bottom.semilogy(t, np.maximum(err, floor), color="0.6", ls="--", lw=0.8,
                            label="|ẑ2 − θ̇|, warm start")  # fmt: skip
        if e0 > 0.0:
            bottom.semilogy(t, np.where(e0 * shape > floor, e0 * shape, np.nan), "k:", lw=1.0,
                            label="|e0| e^(−ω0t)|1+ω0t−(ω0t)²|")  # fmt: skip
            bottom.axhline(0.05 * e0, color="r", ls="-.", lw=0.8, label="5 % of |e0|")
        bottom.axvline(10.0 / omega0[j], color="r", ls=":", lw=0.8, label="t = 10/ω0")
        bottom.set_ylabel("|error| [rad/s]")
        bottom.set_xlabel("time [s]")
        for ax in (top, bottom):
            _mark_stop(ax, log)
    for row in range(2):
        axes[row, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def _fmt_list(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:g}" for v in values) + "]"


def write_observer_start(
    config: Mapping[str, Any],
    path: str | Path,
    offset: float = OBSERVER_START_OFFSET,
    window: float = OBSERVER_START_WINDOW,
) -> Path:
    """Run :func:`observer_start_runs` on ``config`` and save :func:`observer_start_figure`.

    Args:
        config: a validated configuration (its trajectory, seed and observer are used).
        path: the PNG to write (atomically).
        offset: the start of ẑ2 away from the true θ̇(0) [rad/s], every joint.
        window: the first part of the run shown [s].

    Returns:
        ``path``.
    """
    png = observer_start_png(config, offset, window)
    with atomic_path(path) as tmp:
        tmp.write_bytes(png)
    return Path(path)


def observer_start_png(
    config: Mapping[str, Any],
    offset: float = OBSERVER_START_OFFSET,
    window: float = OBSERVER_START_WINDOW,
) -> bytes:
    """The PNG of :func:`write_observer_start`, in memory (what a worker sends back).

    A worker that is stopped while it draws then leaves no file behind: the caller writes it.
    """
    log, warm, omega0 = observer_start_runs(config, offset, window)
    trajectory = config["scenario"]["trajectory"]
    bandwidth = f"{omega0[0]:g}" if np.all(omega0 == omega0[0]) else _fmt_list(omega0)
    title = (
        f"Fig 4: the observer's velocity estimate started {offset:+g} rad/s away from the true "
        f"θ̇(0), {log.controller.upper()} ({trajectory} gait, first {window:g} s, "
        f"ω0 = {bandwidth} rad/s)"
    )
    fig = observer_start_figure(log, warm, omega0, title)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=FIGURE_DPI)
    plt.close(fig)
    return buffer.getvalue()


def torque_figure(log: RunLog, title: str):
    """Fig 5: the applied joint torques with the actuator limits."""
    n = len(log.joint_names)
    fig, axes = _joint_axes(n, 1, title)
    for j, joint in enumerate(log.joint_names):
        ax = axes[0, j]
        ax.plot(
            log.t,
            log.tau[:, j],
            color=COLORS.get(log.controller),
            lw=0.8,
            label=f"τ ({_label(log.controller)})",
        )
        for sign in (-1, 1):
            ax.axhline(sign * log.effort_limit[j], color="k", ls="--", lw=0.8)
        _mark_stop(ax, log)
        ax.set_title(joint)
        ax.set_ylabel("torque [N·m]")
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def interaction_figure(logs: Mapping[str, RunLog], pairs: Sequence[tuple[str, str]], title: str):
    """Fig 6: interaction torques τ_e, one row per (impedance, pure) pair of controllers."""
    first = next(iter(logs.values()))
    n = len(first.joint_names)
    pairs = [p for p in pairs if p[0] in logs and p[1] in logs]
    fig, axes = _joint_axes(n, max(len(pairs), 1), title)
    for row, pair in enumerate(pairs):
        for j, joint in enumerate(first.joint_names):
            ax = axes[row, j]
            for name in pair:
                ax.plot(
                    logs[name].t,
                    logs[name].tau_e[:, j],
                    lw=0.8,
                    color=COLORS.get(name),
                    label=_label(name),
                )
                _mark_stop(ax, logs[name])
            ax.set_title(joint)
            ax.set_ylabel("τ_e [N·m]")
            ax.set_xlabel("time [s]")
        axes[row, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def save_figure(fig, path: str | Path) -> None:
    """Save a figure as PNG atomically and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=FIGURE_DPI)
    plt.close(fig)


def markdown_table(
    metrics: Mapping[str, Mapping[str, Sequence[float]]],
    joint_names: Sequence[str],
    key: str,
    controllers: Sequence[str],
    caption: str,
    marks: Mapping[str, str] | None = None,
) -> str:
    """A Markdown table of one per-joint metric for the given controllers.

    ``marks`` adds a suffix to a controller's name (e.g. ``" †"`` for a run the safety
    supervisor stopped, explained under the table by the caller).
    """
    marks = marks or {}
    head = "| controller | " + " | ".join(joint_names) + " |"
    rule = "|---|" + "---:|" * len(joint_names)
    rows = [
        f"| {name.upper()}{marks.get(name, '')} | "
        + " | ".join(f"{v:.3f}" for v in metrics[name][key])
        + " |"
        for name in controllers
        if name in metrics
    ]
    return "\n".join([caption, "", head, rule, *rows]) + "\n"


def figure_jobs(
    logs: Mapping[str, RunLog], out_dir: str | Path, trajectory: str
) -> list[tuple[Path, Callable[..., Any], tuple]]:
    """The paper's figures that the available logs allow, as ``(path, draw, args)``.

    On the natural trajectory: Fig 3 (tracking and errors, IMP-ASMC vs IMP-SMC vs IMP-CTC), Fig 4
    (observer estimates), Fig 5 (joint torques), Fig 6 (interaction torques, IMP-ASMC vs ASMC and
    IMP-SMC vs SMC). On any other trajectory the tracking figure is the paper's Fig 7 and the
    others carry the suffix ``_second``. ``draw(*args)`` returns the Figure; each job gets only
    the logs it draws.
    """
    out = Path(out_dir)
    natural = trajectory == "natural"
    lead = "imp-asmc" if "imp-asmc" in logs else next(iter(logs))
    others = [
        c for c in ("imp-smc", "imp-ctc", "astsm", "asmc", "smc", "ctc") if c in logs and c != lead
    ][:3]
    suffix = "" if natural else "_second"
    tracking = "fig3_tracking.png" if natural else "fig7_tracking_second.png"
    title = (
        f"{'Fig 3' if natural else 'Fig 7'}: tracking of {lead.upper()} and errors ({trajectory})"
    )
    jobs = [
        (
            out / tracking,
            tracking_figure,
            ({c: logs[c] for c in (lead, *others)}, lead, others, title),
        ),
        (
            out / f"fig4_observer{suffix}.png",
            observer_figure,
            (logs[lead], f"Fig 4: observer estimates, {lead.upper()}"),
        ),
        (
            out / f"fig5_torques{suffix}.png",
            torque_figure,
            (logs[lead], f"Fig 5: joint torques, {lead.upper()}"),
        ),
    ]
    pairs = [
        (a, b) for a, b in (("imp-asmc", "asmc"), ("imp-smc", "smc")) if a in logs and b in logs
    ]
    if pairs:
        pair_logs = {name: logs[name] for pair in pairs for name in pair}
        jobs.append(
            (
                out / f"fig6_interaction{suffix}.png",
                interaction_figure,
                (pair_logs, pairs, "Fig 6: interaction torques τ_e"),
            )
        )
    return jobs


def draw_and_save(path: Path, draw: Callable[..., Any], args: tuple) -> Path:
    """Draw one figure and save it (a job of :func:`figure_jobs`, run anywhere)."""
    save_figure(draw(*args), path)
    return path


def submit_figures(
    logs: Mapping[str, RunLog], out_dir: str | Path, trajectory: str, pool: Executor | None = None
) -> list[Path | Future]:
    """Start drawing the figures in ``pool``'s workers, or draw them here without a pool."""
    jobs = figure_jobs(logs, out_dir, trajectory)
    if pool is None:
        return [draw_and_save(*job) for job in jobs]
    return [pool.submit(draw_and_save, *job) for job in jobs]


def wait_figures(pending: Sequence[Path | Future]) -> list[Path]:
    """The files of :func:`submit_figures`, once written."""
    return [p.result() if isinstance(p, Future) else p for p in pending]


def write_figures(logs: Mapping[str, RunLog], out_dir: str | Path, trajectory: str) -> list[Path]:
    """Draw the paper's figures that the available logs allow (:func:`figure_jobs`); return them."""
    return wait_figures(submit_figures(logs, out_dir, trajectory))
