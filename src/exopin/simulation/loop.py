"""The closed loop: one run of one controller on the perturbed plant, with a patient in the cuffs.

Every control tick t_k = k·dt (1 kHz by default):

1. the encoders read θ (plus noise, quantised) and the cuff sensors τ_e (plus noise);
2. the extended state observer's estimate for t_k (predicted at the end of the previous tick from
   the data up to t_{k−1}, forward Euler) gives the velocity ẑ2 that every controller uses;
3. the controller maps (t, θ_meas, ẑ2, θ_d and derivatives, τ_e measured) to a torque; an
   impedance controller first replaces θ_d by θ_r (eq 31);
4. the plant saturates the torque at the effort limits and integrates the true dynamics over dt
   with τ, τ_e and τ_d held (zero-order hold; RK4, optionally with substeps);
5. the observer is advanced with the measured θ_k and the applied torque τ_k.

Optional stages (each off or neutral unless the World sets it; see :mod:`exopin.control.shaping`,
:mod:`exopin.control.supervisor`, :mod:`exopin.model.actuator`): before the controller, the
reference is blended from the measured posture (smooth start) and soft-clipped into the range of
motion (motion limits; for an impedance controller, θ_r after ξ is added); after it, the safety
supervisor may replace the torque (a stop); between the command and the plant, the actuator may
delay and lag it, and the plant may add joint friction. With an actuator model, the observer and the
controller's τ_prev get the saturated command (what the controller knows), not the torque the
drive really produced; without one the two are the same.

The true interaction torque τ_e = K_h(θ_h − θ) + B_h(θ̇_h − θ̇) is evaluated from the plant state at
the start of each period and held over it. Everything random (true plant, disturbance, encoder and
cuff noise) is drawn once per :class:`World` from one seed, so every controller of a comparison
sees the same plant, disturbance, noise and patient (common random numbers), and the same seed
gives bit-identical results.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from exopin.control.admittance import ImpedanceController
from exopin.control.base import Controller, Measurement
from exopin.control.batch import MixedBatch, stack_controllers
from exopin.control.shaping import MotionLimits, SmoothStart
from exopin.control.supervisor import SafetySupervisor
from exopin.errors import ConfigError, SimulationDiverged
from exopin.model.actuator import Actuator
from exopin.model.plant import Plant
from exopin.model.robot import Robot
from exopin.simulation.log import RunLog
from exopin.simulation.metrics import (
    METRIC_SIGNALS,
    METRICS_BLOCK,
    MetricsAccumulator,
    RunMetrics,
)


@dataclass(eq=False)
class World:
    """Everything a run shares with the other controllers of one comparison.

    Attributes:
        robot: the nominal robot (what model-based controllers know).
        true_model: the perturbed model the plant integrates.
        t: the control grid [s], shape (K,).
        period: the gait period T [s].
        q_d, qd_d, qdd_d: the therapist's trajectory θ_d on the grid, shape (K, n).
        patient: the interaction model, prepared on the grid (``torque_at(k, q, qd)``).
        q_h: the patient's intended trajectory on the grid (for logs), shape (K, n).
        tau_d: the disturbance on the grid [N·m].
        encoder_noise: additive encoder noise [rad]; cuff_noise: additive τ_e sensor noise [N·m].
        encoder_resolution: one encoder count [rad] (the measured θ is rounded to it), or 0.
        q0, v0: the initial plant state.
        dt: control period [s]; substeps: RK4 steps per control period.
        make_observer: a factory returning a fresh observer for a run.
        divergence_limit: ‖θ‖ [rad] beyond which a run is stopped as diverged.
        ideal_sensing: controllers get the true θ and θ̇ (no encoder noise, no observer in the
            loop; the observer still runs and is logged). For checks against closed forms.
        motion_limits: soft clip of the tracked reference into the range of motion, or None.
        smooth_start: blend of the reference from the measured posture, or None.
        supervisor: the safety supervisor, or None.
        actuator: delay and torque lag between command and joint, or None.
        friction: ``(viscous, coulomb, v_eps)`` joint friction in the plant, or None.
        log_impedance: log ξ, ξ̇, the measured τ_e and the tank of an impedance controller.
        observer_velocity0: the observer's initial velocity estimate ẑ2(0) [rad/s], shape (n,),
            or None for θ̇_d(0), the warm start (``[observer] initial_estimate``; ẑ1(0) is always
            the first measurement and ẑ3(0) = 0).
    """

    robot: Robot
    true_model: object
    t: np.ndarray
    period: float
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    patient: object
    q_h: np.ndarray
    tau_d: np.ndarray
    encoder_noise: np.ndarray
    cuff_noise: np.ndarray
    encoder_resolution: float
    q0: np.ndarray
    v0: np.ndarray
    dt: float
    substeps: int
    make_observer: object
    divergence_limit: float = 10.0
    ideal_sensing: bool = False
    motion_limits: MotionLimits | None = None
    smooth_start: SmoothStart | None = None
    supervisor: SafetySupervisor | None = None
    actuator: Actuator | None = None
    friction: tuple | None = None
    log_impedance: bool = False
    observer_velocity0: np.ndarray | None = None


def run(world: World, controller: Controller) -> RunLog:
    """Simulate one controller in ``world`` and return its log (a batch of one of run_batch).

    Raises:
        SimulationDiverged: the state became non-finite or left ``‖θ‖ < divergence_limit``; the
            message names the controller and the time.
    """
    result = run_batch([world], [controller])[0]
    if isinstance(result, SimulationDiverged):
        raise result
    return result


#: The signals every log holds, each (K, n).
SIGNALS = ("q", "qd", "q_r", "qd_r", "tau", "tau_cmd", "tau_e", "z1", "z2", "z3")
#: The signals the measures read (a study's loop keeps one block of these only).
_MEASURED = tuple(key for key in METRIC_SIGNALS if key != "q_d")


def run_batch(
    worlds: Sequence[World], controllers: Sequence[Controller], logs: bool = True
) -> list[RunLog | RunMetrics | SimulationDiverged]:
    """Simulate B runs together: run b is ``controllers[b]`` in ``worlds[b]``.

    The runs may differ in everything that is drawn or chosen per run (the true plant, the
    patient, the disturbance and noise, the gains, the reference, the initial state); they share
    the robot's structure, the time grid and the kinds of stage (a supervisor in every world or
    in none, and so on). Every stage works on (B, n) arrays with one implementation of each law
    (the components' ``stack``), so run b of a batch gives the same log, bit for bit, as the same
    run alone (tested). A run that diverges is frozen and reported; the others go on.

    With ``logs=False`` (what a study that needs only the measures asks) the loop keeps one block
    of :data:`~exopin.simulation.metrics.METRICS_BLOCK` ticks of logs and feeds each full block to
    the runs' :class:`~exopin.simulation.metrics.MetricsAccumulator`: the memory of the logs does
    not grow with the duration, and the measures equal those of the full log bit for bit.

    Returns:
        One entry per run, in order: its :class:`RunLog` (with ``logs=False``, its
        :class:`~exopin.simulation.metrics.RunMetrics`), or the :class:`SimulationDiverged` it
        ended with (not raised).

    Raises:
        ConfigError: the runs differ in structure (the message names what), or the lists differ
            in length.
    """
    batch = _Batch(worlds, controllers, logs)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        return batch.simulate()


def _same(worlds: Sequence[World], what: str, get) -> object:
    """The value ``get(world)`` every world of a batch shares (ConfigError if they differ)."""
    first = get(worlds[0])
    for w in worlds[1:]:
        value = get(w)
        equal = np.array_equal(value, first) if isinstance(first, np.ndarray) else value == first
        if not equal:
            raise ConfigError(
                f"the runs of a batch differ in {what}: run those worlds in separate batches"
            )
    return first


def _all_or_none(worlds: Sequence[World], attribute: str) -> bool:
    """Whether every world has the stage ``attribute`` (False if none; ConfigError if some)."""
    present = [getattr(w, attribute) is not None for w in worlds]
    if any(present) and not all(present):
        raise ConfigError(
            f"some runs of the batch have a {attribute} and some do not: batch them separately"
        )
    return all(present)


def _stack_grid(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Per-run grids (K, n) as one (K, B, n) array."""
    return np.ascontiguousarray(np.stack(arrays, axis=1))


class _Batch:
    """The B runs of :func:`run_batch`: stacked stages, the loop, and the split into logs."""

    def __init__(
        self, worlds: Sequence[World], controllers: Sequence[Controller], logs: bool = True
    ):
        worlds, controllers = list(worlds), list(controllers)
        self.keep_logs = bool(logs)
        if not worlds or len(worlds) != len(controllers):
            raise ConfigError(
                f"run_batch needs one controller per world, got {len(worlds)} worlds and "
                f"{len(controllers)} controllers"
            )
        self.worlds, self.members = worlds, controllers
        self.B = len(worlds)
        first = worlds[0]
        self.robot = first.robot
        _same(worlds, "the robot's joints", lambda w: w.robot.joint_names)
        _same(worlds, "the passive joints", lambda w: tuple(w.robot.passive))
        self.t = _same(worlds, "the time grid", lambda w: w.t)
        self.dt = _same(worlds, "the control period", lambda w: w.dt)
        _same(worlds, "the plant's substeps", lambda w: w.substeps)
        self.resolution = _same(worlds, "the encoder resolution", lambda w: w.encoder_resolution)
        self.ideal = _same(worlds, "ideal sensing", lambda w: w.ideal_sensing)
        self.log_impedance = _same(worlds, "log_impedance", lambda w: w.log_impedance)
        self.controller = stack_controllers(controllers)
        if isinstance(self.controller, MixedBatch):
            self.parts = list(zip(self.controller.parts, self.controller.slices, strict=True))
        else:
            self.parts = [(self.controller, slice(0, self.B))]
        #: per run: whether its controller is an impedance wrapper (θ_r is clipped inside it)
        self.impedance = np.zeros(self.B, dtype=bool)
        for part, rows in self.parts:
            self.impedance[rows] = isinstance(part, ImpedanceController)
        self.plant = Plant.stack([_plant(w) for w in worlds])
        self.plant.reset(
            np.stack([_full_state(w)[0] for w in worlds]),
            np.stack([_full_state(w)[1] for w in worlds]),
        )
        self.q_start = self.plant.q.copy()
        self.observer = type(obs := first.make_observer()).stack(
            [obs] + [w.make_observer() for w in worlds[1:]]
        )
        self.patient = type(first.patient).stack([w.patient for w in worlds])
        self.supervisor = None
        if _all_or_none(worlds, "supervisor"):
            self.supervisor = type(first.supervisor).stack([w.supervisor for w in worlds])
        self.actuator = None
        if _all_or_none(worlds, "actuator") and not all(w.actuator.identity for w in worlds):
            self.actuator = type(first.actuator).stack([w.actuator for w in worlds])
        self.has_limits = _all_or_none(worlds, "motion_limits")
        _all_or_none(worlds, "smooth_start")
        self.tau_d = _stack_grid([w.tau_d for w in worlds])
        self.encoder_noise = _stack_grid([w.encoder_noise for w in worlds])
        self.cuff_noise = _stack_grid([w.cuff_noise for w in worlds])
        self.limit2 = np.array([w.divergence_limit**2 for w in worlds])

    def _references(self, q_meas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The references handed to the controller, (K, B, n): θ_d, shaped where asked.

        The smooth start blends each run's θ_d from its measured posture and, for a pure
        controller, the motion limits soft-clip it into the range of motion; both are known at the
        start, so they are applied to the whole grid at once (no per-tick cost). An impedance
        controller's θ_r = θ_d + ξ is clipped tick by tick, inside it.
        """
        grids = [], [], []
        for b, w in enumerate(self.worlds):
            q_d, qd_d, qdd_d = w.q_d, w.qd_d, w.qdd_d
            smooth, limits = w.smooth_start, w.motion_limits
            clip = limits is not None and not self.impedance[b] and limits.active(q_d)
            if smooth is not None or clip:
                q_d, qd_d, qdd_d = q_d.copy(), qd_d.copy(), qdd_d.copy()
                if smooth is not None:
                    q0 = self.plant.active_state()[0][b] if self.ideal else q_meas[b]
                    smooth.prepare(w.t, q0, w.q_d[0])
                    smooth.apply_grid(q_d, qd_d, qdd_d)
                if clip:
                    limits.apply(q_d, qd_d, qdd_d)  # changes nothing where the band is not entered
            for grid, a in zip(grids, (q_d, qd_d, qdd_d), strict=True):
                grid.append(a)
        return tuple(_stack_grid(g) for g in grids)

    def _allocate_logs(self, K: int) -> tuple[dict, list, list, np.ndarray | None]:
        """The logs of K ticks: the signals, the controllers' own, the impedance loops', passive.

        Returns ``(log, extra_logs, imp_logs, log_passive)``: ``log`` by signal name, (K, B, n)
        each; ``extra_logs`` the controllers' signals (ASMC's S...) per group of one kind as
        ``(rows, name, array, getter)``; ``imp_logs`` ξ, ξ̇, the measured τ_e and the tank of
        each impedance group as ``(rows, part, logs)``; the passive joints' angles or None.
        """
        B, n, robot = self.B, self.robot.n, self.robot
        if not self.keep_logs:  # one block of the signals the measures read
            return {name: np.empty((K, B, n)) for name in _MEASURED}, [], [], None
        log = {name: np.empty((K, B, n)) for name in SIGNALS}
        extra_logs = [
            (rows, name, np.empty((K, rows.stop - rows.start, n)), getter)
            for part, rows in self.parts
            for name, getter in _loggable(part).items()
        ]
        imp_logs = []
        if self.log_impedance:
            for part, rows in self._impedance_parts():
                size = rows.stop - rows.start
                logs = {key: np.empty((K, size, n)) for key in ("xi", "xi_dot", "tau_e_meas")}
                logs["tank_energy"] = np.empty((K, size))
                imp_logs.append((rows, part, logs))
        log_passive = np.empty((K, B, len(robot.passive))) if robot.passive else None
        return log, extra_logs, imp_logs, log_passive

    def _impedance_parts(self) -> list[tuple[ImpedanceController, slice]]:
        return [(p, r) for p, r in self.parts if isinstance(p, ImpedanceController)]

    def _engage(self, q_meas: np.ndarray) -> None:
        """Engage the loop at the first measurement ``q_meas``: filters, supervisor, observer.

        The controllers and the patient are reset before (:meth:`simulate`), as the logs are
        allocated and the reference is shaped.
        """
        dt, worlds = self.dt, self.worlds
        for part, rows in self._impedance_parts():
            part.reference_filter = None
            if self.has_limits:
                stacked = [w.motion_limits for w in worlds[rows]]
                part.reference_filter = type(stacked[0]).stack(stacked).apply
        if self.supervisor is not None:
            self.supervisor.reset(dt)
        if self.actuator is not None:
            self.actuator.reset()
        # Warm start (the default): the observer begins at the first measurement with the
        # reference's velocity, the best prior a controller has when it engages on a leg already
        # moving along θ_d; [observer] initial_estimate / initial_velocity_offset start ẑ2
        # elsewhere (scenario/world.py). θ̇_d(0) = θ̇_ref(0): the blend has ḃ(0) = 0.
        start = np.stack(
            [w.qd_d[0] if w.observer_velocity0 is None else w.observer_velocity0 for w in worlds]
        )
        self.observer.reset(q_meas, start)

    def simulate(self) -> list[RunLog | SimulationDiverged]:
        """Run the loop over the grid; return each run's log or its divergence."""
        B, n, K = self.B, self.robot.n, len(self.t)
        plant, observer, controller = self.plant, self.observer, self.controller
        controller.reset(self.dt)
        self.patient.reset()
        # Logs of every tick, or (logs=False) of one block, fed to the measures as it fills.
        length = K if self.keep_logs else min(K, METRICS_BLOCK)
        log, extra_logs, imp_logs, log_passive = self._allocate_logs(length)
        accumulators = None
        if not self.keep_logs:
            accumulators = [
                MetricsAccumulator(w.t, w.period, w.robot.effort_limits) for w in self.worlds
            ]
        k0, flush = 0, (length - 1 if accumulators is not None else -1)  # the block's first, last
        log_q, log_qd, log_qr, log_z2 = log["q"], log["qd"], log["q_r"], log["z2"]
        log_tau, log_cmd, log_te = log["tau"], log["tau_cmd"], log["tau_e"]
        keep = self.keep_logs  # the signals no measure reads are logged only in a full log
        log_qdr, log_z1, log_z3 = (log["qd_r"], log["z1"], log["z3"]) if keep else (None,) * 3
        m = Measurement(n, B)
        m_q, m_qd, m_qref, m_qdref, m_qddref = m.q, m.qd, m.q_ref, m.qd_ref, m.qdd_ref
        m_tau_e, m_tau_prev = m.tau_e, m.tau_prev
        applied = np.zeros((B, n))
        resolution = self.resolution
        inv_resolution = 1.0 / resolution if resolution > 0.0 else 0.0
        q_meas = np.empty((B, n))
        encoder_noise, cuff_noise, tau_d = self.encoder_noise, self.cuff_noise, self.tau_d

        def measure(q: np.ndarray, k: int) -> None:
            np.add(q, encoder_noise[k], out=q_meas)
            if resolution > 0.0:  # quantise to the nearest encoder count
                np.multiply(q_meas, inv_resolution, out=q_meas)
                np.rint(q_meas, out=q_meas)
                np.multiply(q_meas, resolution, out=q_meas)

        active_state = plant.active_state
        measure(active_state()[0], 0)
        q_d, qd_d, qdd_d = self._references(q_meas)
        self._engage(q_meas)
        supervisor, actuator = self.supervisor, self.actuator
        z1, z2, z3 = observer.z1, observer.z2, observer.z3
        limit2, ideal = self.limit2, self.ideal
        times = self.t.tolist()  # Python floats: arithmetic on them is cheap in the step functions
        torque_at, step, plant_step, update = (
            self.patient.torque_at,
            controller.step,
            plant.step,
            observer.update,
        )
        outcome: list[SimulationDiverged | None] = [None] * B
        running = np.ones(B, dtype=bool)
        passive_index = self.robot.passive_index if log_passive is not None else None
        tau_e = np.empty((B, n))
        wall_start = time.perf_counter()
        for k in range(K):
            i = k - k0  # the row of the logs
            q, v = active_state()
            if log_passive is not None:
                log_passive[i] = plant.q[:, passive_index]
            norm2 = np.add.reduce(q * q, axis=-1)
            if not (norm2 < limit2).all():  # also catches NaN: a comparison with NaN is False
                self._diverged(~(norm2 < limit2) & running, outcome, running, k, q)
                if not running.any():
                    break
                q, v = active_state()
            torque_at(k, q, v, tau_e)
            measure(q, k)
            m.t = times[k]
            if ideal:
                m_q[:] = q
                m_qd[:] = v
            else:
                m_q[:] = q_meas
                m_qd[:] = z2
            m_qref[:] = q_d[k]
            m_qdref[:] = qd_d[k]
            m_qddref[:] = qdd_d[k]
            np.add(tau_e, cuff_noise[k], out=m_tau_e)
            m_tau_prev[:] = applied
            tau_cmd = step(m)
            finite = np.isfinite(np.add.reduce(tau_cmd * tau_cmd, axis=-1))
            if not finite.all():
                self._bad_torque(~finite & running, outcome, running, k, tau_cmd)
                if not running.any():
                    break
                tau_cmd = np.where(finite[:, None], tau_cmd, 0.0)
            if supervisor is not None:
                tau_cmd = supervisor.step(m.t, m_q, m_qd, m_tau_e, tau_cmd)
            for rows, part, logs in imp_logs:
                logs["xi"][i] = part.xi
                logs["xi_dot"][i] = part.xi_dot
                logs["tau_e_meas"][i] = m_tau_e[rows]
                logs["tank_energy"][i] = part.tank_energy
            log_q[i] = q
            log_qd[i] = v
            log_qr[i] = m_qref
            log_cmd[i] = tau_cmd
            log_te[i] = tau_e
            log_z2[i] = z2
            if keep:
                log_qdr[i] = m_qdref
                log_z1[i] = z1
                log_z3[i] = z3
            for _, _, array, getter in extra_logs:
                array[i] = getter()
            if actuator is None:
                applied = plant_step(tau_cmd, tau_e, tau_d[k])
                log_tau[i] = applied
            else:
                log_tau[i] = plant_step(actuator.step(tau_cmd), tau_e, tau_d[k])
                applied = plant.saturate(tau_cmd)
            update(q_meas, applied)  # Euler step: the estimates now predict t_{k+1}
            if k == flush:  # a block of logs is full (or the run ends): feed the measures
                self._feed(accumulators, log, k0, i + 1, outcome)
                k0, flush = k + 1, min(k + length, K - 1)
        wall = (time.perf_counter() - wall_start) / B
        if accumulators is not None:
            return self._summaries(accumulators, outcome, wall)
        return self._collect(log, extra_logs, imp_logs, log_passive, outcome, wall)

    def _feed(self, accumulators, log, k0: int, m: int, outcome) -> None:
        """Feed the ticks ``[k0, k0 + m)`` of every run still going to its measures."""
        for b, accumulator in enumerate(accumulators):
            if outcome[b] is None:
                signals = {key: log[key][:m, b] for key in _MEASURED}
                accumulator.add(k0, q_d=self.worlds[b].q_d[k0 : k0 + m], **signals)

    def _summaries(self, accumulators, outcome, wall: float) -> list:
        """Each run's :class:`RunMetrics` (or its divergence)."""
        supervisor = self.supervisor
        events = [[] for _ in range(self.B)]
        if supervisor is not None:
            events = _events_per_run(supervisor, self.B)
        return [
            outcome[b]
            if outcome[b] is not None
            else RunMetrics(self.members[b].name, accumulators[b].result(), events[b], wall)
            for b in range(self.B)
        ]

    def _collect(self, log, extra_logs, imp_logs, log_passive, outcome, wall: float) -> list:
        """Each run's :class:`RunLog` (or its divergence) from the batch's logs."""
        B = self.B
        extra: list[dict[str, np.ndarray]] = [{} for _ in range(B)]
        for rows, name, array, _ in extra_logs:
            for b in range(rows.start, rows.stop):
                extra[b][name] = np.ascontiguousarray(array[:, b - rows.start])
        if log_passive is not None:
            for b in range(B):
                extra[b]["q_passive"] = np.ascontiguousarray(log_passive[:, b])
        for rows, _, logs in imp_logs:
            for b in range(rows.start, rows.stop):
                extra[b].update(
                    {key: np.ascontiguousarray(a[:, b - rows.start]) for key, a in logs.items()}
                )
        supervisor = self.supervisor
        events = [[] for _ in range(B)] if supervisor is None else _events_per_run(supervisor, B)
        return [
            outcome[b] if outcome[b] is not None else self._log(b, log, extra[b], events[b], wall)
            for b in range(B)
        ]

    def _diverged(self, bad, outcome, running, k: int, q: np.ndarray) -> None:
        """Record and freeze the runs ``bad`` whose state ran away at tick k."""
        for b in np.flatnonzero(bad).tolist():
            w = self.worlds[b]
            outcome[b] = SimulationDiverged(
                self.members[b].name,
                float(self.t[k]),
                _divergence_detail(w, q[b], w.divergence_limit),
            )
            self._freeze(b, running)

    def _bad_torque(self, bad, outcome, running, k: int, tau: np.ndarray) -> None:
        """Record and freeze the runs ``bad`` whose controller returned a non-finite torque."""
        for b in np.flatnonzero(bad).tolist():
            outcome[b] = SimulationDiverged(
                self.members[b].name,
                float(self.t[k]),
                f"the controller returned a non-finite torque {tau[b]}",
            )
            self._freeze(b, running)

    def _freeze(self, b: int, running: np.ndarray) -> None:
        """Stop integrating run b; park it at its (finite) start so its rows stay finite."""
        running[b] = False
        self.plant.deactivate(b)
        self.plant.q[b] = self.q_start[b]

    def _log(self, b: int, log, extra, events, wall: float) -> RunLog:
        """Run b's RunLog: its rows of the batch's (K, B, ...) logs, as (K, n) arrays."""
        w = self.worlds[b]
        return RunLog(
            controller=self.members[b].name,
            joint_names=w.robot.joint_names,
            period=w.period,
            t=w.t,
            q_d=w.q_d,
            qd_d=w.qd_d,
            qdd_d=w.qdd_d,
            q_h=w.q_h,
            tau_d=w.tau_d,
            effort_limit=w.robot.effort_limits,
            wall_time_s=wall,
            extra=extra,
            events=events,
            **{name: np.ascontiguousarray(a[:, b]) for name, a in log.items()},
        )


def _events_per_run(supervisor, B: int) -> list[list[dict]]:
    """The supervisor's events as B lists of dicts."""
    events = supervisor.event_dicts()
    if B == 1 and (not events or isinstance(events[0], dict)):
        return [events]
    return [list(e) for e in events]


def _plant(world: World) -> Plant:
    """The plant of one world: its true model, limits, passive springs and friction."""
    robot = world.robot
    passive = None
    if robot.passive:
        springs = list(robot.passive.values())
        passive = (
            robot.passive_index,
            [p.stiffness for p in springs],
            [p.rest for p in springs],
            [p.damping for p in springs],
        )
    return Plant(
        world.true_model,
        dt=world.dt,
        substeps=world.substeps,
        effort_limit=robot.effort_limits,
        actuated=robot.actuated_index if robot.passive else None,
        passive=passive,
        friction=world.friction,
    )


def _full_state(world: World) -> tuple[np.ndarray, np.ndarray]:
    """The plant's initial (θ, θ̇) over all its joints: the passive ones at rest."""
    robot = world.robot
    if not robot.passive:
        return np.asarray(world.q0, dtype=float), np.asarray(world.v0, dtype=float)
    q_full, v_full = pin.neutral(world.true_model), np.zeros(world.true_model.nv)
    q_full[robot.actuated_index] = world.q0
    v_full[robot.actuated_index] = world.v0
    q_full[robot.passive_index] = [p.rest for p in robot.passive.values()]
    return q_full, v_full


def _divergence_detail(world: World, q: np.ndarray, limit: float) -> str:
    """What ran away, and the likely cause: the reference itself when it is out of range.

    A reference beyond ‖θ‖ < ``limit`` or outside the joints' range of motion (the motion
    limits', else the URDF's) by more than the motion-limit band would send any controller
    there: the message then blames the reference, not the gains.
    """
    detail = f"joint angles {np.round(q, 3).tolist()} rad left ‖θ‖ < {limit} rad"
    q_d = world.q_d
    limits = world.motion_limits
    if limits is not None:
        lower, upper, band = limits.lower, limits.upper, limits.band
    else:
        lower, upper, band = world.robot.lower_limits, world.robot.upper_limits, np.radians(5.0)
    excess = np.maximum(q_d - upper, lower - q_d)  # (K, n): > 0 outside the range
    worst = np.unravel_index(int(np.argmax(excess)), excess.shape)
    norm = np.sqrt(np.einsum("ij,ij->i", q_d, q_d))
    if excess[worst] > band or norm.max() >= limit:
        k, j = (int(i) for i in worst)
        if norm.max() >= limit and not excess[worst] > band:
            k = int(np.argmax(norm))
            why = f"‖θ_d‖ reaches {norm[k]:.3g} rad at t = {world.t[k]:.3f} s, beyond {limit} rad"
        else:
            why = (
                f"θ_d of {world.robot.joint_names[j]} reaches {q_d[k, j]:.3g} rad at "
                f"t = {world.t[k]:.3f} s, {excess[k, j]:.3g} rad outside its range of motion "
                f"[{lower[j]:.3g}, {upper[j]:.3g}] rad"
            )
        return (
            f"{detail}; the reference itself is implausible ({why}): fix the reference (its "
            "units, degrees not radians, or the [trajectory.mapping] sign and offset_deg), not "
            "the gains"
        )
    return f"{detail}; lower the gains or the uncertainty, or check the reference"


def _loggable(controller: Controller) -> dict[str, object]:
    """Controller signals worth logging, as getters (the sliding variable S of ASMC...)."""
    out = {}
    target = getattr(controller, "inner", controller)
    for attr in getattr(target, "log_signals", ()):
        out[attr] = lambda t=target, a=attr: getattr(t, a)
    return out
