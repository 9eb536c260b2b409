"""Per-joint measures of one run (docs/method/metrics.md#measures), the keys of ``metrics.json``.

Definitions (every value is a list with one entry per joint, except ``wall_time_s``). "Steady"
means after the first gait cycle (t ≥ T), when the start-up transient from θ(0) ≠ θ_d(0) is over.

=============================  ==========================================================  =======
key                            definition                                                  unit
=============================  ==========================================================  =======
rms_error_deg                  RMS of θ − θ_track over the whole run                       deg
max_abs_error_deg              max |θ − θ_track| over the whole run                        deg
rms_error_steady_deg           RMS of θ − θ_track after the first cycle                    deg
mean_abs_error_steady_deg      mean |θ − θ_track| after the first cycle (Table 2's         deg
                               "average error")
rms_error_desired_deg          RMS of θ − θ_d after the first cycle                        deg
mean_abs_error_desired_deg     mean |θ − θ_d| after the first cycle                        deg
interaction_rms_nm             RMS of the true τ_e after the first cycle                   N·m
interaction_peak_nm            max |τ_e| over the whole run                                N·m
torque_rms_nm                  RMS of the applied (saturated) τ after the first cycle      N·m
torque_peak_nm                 max |τ| over the whole run                                  N·m
saturation_fraction            fraction of ticks at which the commanded |τ| ≥ the limit    1
chattering                     mean |τ_{k+1} − τ_k| / dt after the first cycle (the total  N·m/s
                               variation of the applied torque per second)
observer_rms_velocity_error    RMS of ẑ2 − θ̇ (true velocity) after the first cycle        rad/s
=============================  ==========================================================  =======

θ_track is the reference the controller tracks: θ_r for impedance controllers (IMP-*, ASTSM), θ_d
for pure ones.

Two further groups, kept out of :data:`METRIC_KEYS` so that the comparison table and the studies
keep their columns: :func:`safety_metrics` (safety stops, the torque rate of the first second)
and :func:`effort_metrics` (the patient's work and power, the fraction of the gait the robot
assists or resists). After a safety stop the supervisor's stop mode drives the leg, so the
measures above then describe partly the stop mode: :func:`stop_metrics` gives the stop and the
same measures over the ticks before it (the controller's own torque).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from exopin.simulation.log import RunLog

#: The keys of :func:`compute_metrics`, in table order.
METRIC_KEYS = (
    "rms_error_deg",
    "max_abs_error_deg",
    "rms_error_steady_deg",
    "mean_abs_error_steady_deg",
    "rms_error_desired_deg",
    "mean_abs_error_desired_deg",
    "interaction_rms_nm",
    "interaction_peak_nm",
    "torque_rms_nm",
    "torque_peak_nm",
    "saturation_fraction",
    "chattering",
    "observer_rms_velocity_error",
)


#: Ticks per block of :class:`MetricsAccumulator`: its sums run block by block, so that a run fed
#: whole and a run fed as it goes (a study's loop, which keeps one block of logs) give the same
#: measures, bit for bit.
METRICS_BLOCK = 1024


class MetricsAccumulator:
    """The measures of :func:`compute_metrics`, fed with a run's signals block by block, in order.

    A study needs only these measures of a run, not its log: its loop keeps one block of
    :data:`METRICS_BLOCK` ticks of logs and feeds them here
    (:func:`exopin.simulation.loop.run_batch` with ``logs=False``), so its memory does not grow
    with the run's duration. Each block is added to the running sums in the same way whether the
    run came whole or block by block, so the two give the same values bit for bit (tested).

    Args:
        t: the control grid [s], shape (K,).
        period: the gait period T [s] (steady: t ≥ T; all of a run shorter than two steady ticks).
        effort_limit: the joints' effort limits [N·m], shape (n,).

    Raises:
        ValueError: a grid whose steady ticks are not its last ones (t does not increase).
    """

    def __init__(self, t: np.ndarray, period: float, effort_limit: np.ndarray):
        t = np.asarray(t, dtype=float)
        steady = t >= period
        if steady.sum() < 2:
            steady = np.ones_like(steady)  # a run shorter than one cycle: use all of it
        self.steady = steady
        # The steady ticks are the run's last ones (t ≥ T on an increasing grid, or all of a
        # short run): a block's steady rows are a slice of it, a view, not a copy.
        self._first_steady = int(np.argmax(steady))
        if not steady[self._first_steady :].all():
            raise ValueError("the control grid t must increase")
        self.ticks = len(t)
        self.dt = float(t[1] - t[0]) if len(t) > 1 else float("nan")
        self.effort_limit = np.asarray(effort_limit, dtype=float)
        self.next_tick = 0
        self._sums: dict[str, np.ndarray] = {}
        self._peaks: dict[str, np.ndarray] = {}
        self._last_tau: np.ndarray | None = None  # the last steady τ row, for τ_{k+1} − τ_k

    def add(self, k0: int, **signals: np.ndarray) -> None:
        """Feed the ticks ``[k0, k0 + m)`` of the run: ``q, q_r, q_d, qd, tau, tau_cmd, tau_e, z2``.

        Each signal is (m, n). ``k0`` must be the next tick not yet fed, and a block boundary (a
        multiple of :data:`METRICS_BLOCK`); ``m`` spans whole blocks except at the end of the run.

        Raises:
            ValueError: the ticks are not the next ones, or do not cut the run at block
                boundaries.
        """
        m = len(signals["q"])
        end = k0 + m
        aligned = k0 % METRICS_BLOCK == 0 and (end % METRICS_BLOCK == 0 or end == self.ticks)
        if k0 != self.next_tick or not aligned:
            raise ValueError(
                f"ticks [{k0}, {end}) of a run of {self.ticks} fed after {self.next_tick}: feed "
                f"the run in order, cut at multiples of {METRICS_BLOCK} ticks"
            )
        for start in range(0, m, METRICS_BLOCK):
            rows = slice(start, min(start + METRICS_BLOCK, m))
            self._block(k0 + start, {key: a[rows] for key, a in signals.items()})
        self.next_tick = end

    def _sum(self, key: str, block: np.ndarray) -> None:
        # The running sum goes in as the block's first row: NumPy adds the rows of an (m, n)
        # array one after the other, so with n > 1 the result is also the plain sum over the run.
        if key in self._sums:
            block = np.concatenate([self._sums[key][None], block])
        self._sums[key] = np.add.reduce(block, axis=0)

    def _peak(self, key: str, block: np.ndarray) -> None:
        value = np.max(block, axis=0)
        self._peaks[key] = value if key not in self._peaks else np.maximum(self._peaks[key], value)

    def _block(self, k0: int, x: dict[str, np.ndarray]) -> None:
        steady = slice(max(self._first_steady - k0, 0), None)  # empty before the steady part
        err = np.degrees(x["q"] - x["q_r"])
        err_d = np.degrees(x["q"][steady] - x["q_d"][steady])
        abs_err = np.abs(err)
        self._sum("err2", np.square(err))
        self._peak("abs_err", abs_err)
        self._sum("err2_steady", np.square(err[steady]))
        self._sum("abs_err_steady", abs_err[steady])
        self._sum("err_d2", np.square(err_d))
        self._sum("abs_err_d", np.abs(err_d))
        self._sum("tau_e2", np.square(x["tau_e"][steady]))
        self._peak("abs_tau_e", np.abs(x["tau_e"]))
        tau_steady = x["tau"][steady]
        self._sum("tau2", np.square(tau_steady))
        self._peak("abs_tau", np.abs(x["tau"]))
        self._sum("saturated", (np.abs(x["tau_cmd"]) >= self.effort_limit).astype(float))
        if self._last_tau is not None:
            tau_steady = np.concatenate([self._last_tau, tau_steady])
        self._sum("tv", np.abs(np.diff(tau_steady, axis=0)))
        if len(tau_steady):
            self._last_tau = tau_steady[-1:].copy()
        self._sum("observer2", np.square(x["z2"][steady] - x["qd"][steady]))

    def result(self) -> dict[str, list[float]]:
        """The measures (the keys of :data:`METRIC_KEYS`, one value per joint).

        Raises:
            ValueError: not every tick of the run was fed.
        """
        if self.next_tick != self.ticks:
            raise ValueError(f"only {self.next_tick} of the run's {self.ticks} ticks were fed")
        all_ticks, steady = self.ticks, int(self.steady.sum())
        s, p = self._sums, self._peaks
        out = {
            "rms_error_deg": np.sqrt(s["err2"] / all_ticks),
            "max_abs_error_deg": p["abs_err"],
            "rms_error_steady_deg": np.sqrt(s["err2_steady"] / steady),
            "mean_abs_error_steady_deg": s["abs_err_steady"] / steady,
            "rms_error_desired_deg": np.sqrt(s["err_d2"] / steady),
            "mean_abs_error_desired_deg": s["abs_err_d"] / steady,
            "interaction_rms_nm": np.sqrt(s["tau_e2"] / steady),
            "interaction_peak_nm": p["abs_tau_e"],
            "torque_rms_nm": np.sqrt(s["tau2"] / steady),
            "torque_peak_nm": p["abs_tau"],
            "saturation_fraction": s["saturated"] / all_ticks,
            "chattering": s["tv"] / (steady - 1) / self.dt if steady > 1 else s["tv"] * np.nan,
            "observer_rms_velocity_error": np.sqrt(s["observer2"] / steady),
        }
        return {key: [float(v) for v in out[key]] for key in METRIC_KEYS}


@dataclass(eq=False)
class RunMetrics:
    """What a study keeps of a finished run: its measures and events, not its log.

    Attributes:
        controller: the controller's name.
        metrics: :func:`compute_metrics` of the run (the keys of :data:`METRIC_KEYS`).
        events: the safety supervisor's events, as in :attr:`RunLog.events`.
        wall_time_s: the wall-clock time of the run [s].
    """

    controller: str
    metrics: dict[str, list[float]]
    events: list[dict] = field(default_factory=list)
    wall_time_s: float = 0.0


#: The signals :class:`MetricsAccumulator` reads (RunLog attributes).
METRIC_SIGNALS = ("q", "q_r", "q_d", "qd", "tau", "tau_cmd", "tau_e", "z2")


def compute_metrics(log: RunLog) -> dict[str, list[float]]:
    """Return the measures of one run, each a list with one value per joint (see module doc)."""
    accumulator = MetricsAccumulator(log.t, log.period, log.effort_limit)
    accumulator.add(0, **{key: getattr(log, key) for key in METRIC_SIGNALS})
    return accumulator.result()


#: The keys of :func:`safety_metrics`.
SAFETY_KEYS = (
    "safety_stops",
    "first_stop_s",
    "first_stop_kind",
    "first_stop_joint",
    "velocity_limit_events",
    "initial_torque_nm",
    "torque_rate_peak_first_second",
)


def safety_metrics(log: RunLog) -> dict[str, object]:
    """What a clinical-engineering review asks first about one run.

    Keys: ``safety_stops`` (number of supervisor events that stopped the robot),
    ``first_stop_s`` / ``first_stop_kind`` / ``first_stop_joint`` (None without a stop),
    ``velocity_limit_events`` (URDF velocity-limit crossings reported), ``initial_torque_nm``
    (|τ_0| per joint: the step a drive starting from zero would make) and
    ``torque_rate_peak_first_second`` (max |τ_{k+1} − τ_k|/dt over t < 1 s per joint [N·m/s],
    applied torque).
    """
    stops = log.stops
    first = stops[0] if stops else None
    early = log.t < 1.0
    tau = log.tau[early]
    rate = (
        np.max(np.abs(np.diff(tau, axis=0)), axis=0) / log.dt
        if len(tau) > 1
        else np.zeros(log.tau.shape[1])  # one value per joint, as for a longer run
    )
    return {
        "safety_stops": len(stops),
        "first_stop_s": None if first is None else float(first["time"]),
        "first_stop_kind": None if first is None else first["kind"],
        "first_stop_joint": None if first is None else first["joint"],
        "velocity_limit_events": sum(1 for e in log.events if e["kind"] == "velocity_limit"),
        "initial_torque_nm": [float(x) for x in np.abs(log.tau[0])],
        "torque_rate_peak_first_second": [float(x) for x in rate],
    }


#: The keys of :func:`effort_metrics` (per joint).
EFFORT_KEYS = (
    "patient_work_per_cycle_j",
    "patient_positive_work_per_cycle_j",
    "patient_power_peak_w",
    "robot_work_per_cycle_j",
    "robot_assist_fraction",
    "robot_resist_fraction",
)


def effort_metrics(log: RunLog, power_deadband_w: float = 0.01) -> dict[str, list[float]]:
    r"""The patient's and the robot's mechanical effort per joint, over whole gait cycles.

    The patient's power on joint j is P_h = τ_e,j θ̇_j (the cuff torque, which with the limb's
    inertia lumped into the links is the patient's muscle torque, times the joint velocity); the
    robot's is P_r = τ_j θ̇_j (applied torque). Works are ∫ P dt (rectangle rule on the grid)
    over the whole cycles of the run, divided by their number (all of the run if it is shorter
    than a cycle). The robot *assists* at a tick where P_r > ε and *resists* where P_r < −ε
    (ε = ``power_deadband_w``); the two fractions need not sum to one (|P_r| ≤ ε is neither).
    "Assist as needed" shows as a small assist fraction and a large patient work.
    """
    cycles = int(np.floor((log.t[-1] + log.dt) / log.period + 1e-9))
    whole = log.t < cycles * log.period if cycles >= 1 else np.ones_like(log.t, dtype=bool)
    count = max(cycles, 1)
    p_h = (log.tau_e * log.qd)[whole]
    p_r = (log.tau * log.qd)[whole]
    out = {
        "patient_work_per_cycle_j": p_h.sum(axis=0) * log.dt / count,
        "patient_positive_work_per_cycle_j": np.clip(p_h, 0.0, None).sum(axis=0) * log.dt / count,
        "patient_power_peak_w": np.max(np.abs(p_h), axis=0),
        "robot_work_per_cycle_j": p_r.sum(axis=0) * log.dt / count,
        "robot_assist_fraction": np.mean(p_r > power_deadband_w, axis=0),
        "robot_resist_fraction": np.mean(p_r < -power_deadband_w, axis=0),
    }
    return {key: [float(x) for x in out[key]] for key in EFFORT_KEYS}


#: The keys of :func:`stop_metrics`.
STOP_KEYS = ("stopped_at_s", "stop_kind", "stop_joint", "metrics_before_stop")


def truncated(log: RunLog, stop: int) -> RunLog:
    """The log of the ticks ``[0, stop)`` (every signal on the grid cut, the events kept)."""
    k = len(log.t)
    cut = {
        f.name: getattr(log, f.name)[:stop]
        for f in fields(log)
        if isinstance(getattr(log, f.name), np.ndarray) and getattr(log, f.name).shape[:1] == (k,)
    }
    extra = {key: v[:stop] for key, v in log.extra.items() if v.shape[:1] == (k,)}
    return replace(log, extra=extra, **cut)


def stop_metrics(log: RunLog) -> dict[str, object]:
    """The first safety stop of a run and the measures of the controller before it.

    Keys: ``stopped_at_s`` [s], ``stop_kind`` and ``stop_joint`` of the first event that stopped
    the robot (None without a stop) and ``metrics_before_stop``: :func:`compute_metrics` over the
    ticks t < t_stop, the last ones with the controller's torque (steady: after the first cycle,
    or all of them when the stop comes within it); None without a stop or with fewer than two
    ticks before it.
    """
    stops = log.stops
    if not stops:
        return dict.fromkeys(STOP_KEYS)
    first = stops[0]
    before = int(np.searchsorted(log.t, float(first["time"]), side="left"))
    return {
        "stopped_at_s": float(first["time"]),
        "stop_kind": first["kind"],
        "stop_joint": first["joint"],
        "metrics_before_stop": compute_metrics(truncated(log, before)) if before >= 2 else None,
    }
