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

Optional stages (each off or neutral unless the World sets it; see :mod:`exopin.shaping`,
:mod:`exopin.safety`, :mod:`exopin.actuator`): before the controller, the reference is blended
from the measured posture (smooth start) and soft-clipped into the range of motion (motion
limits; for an impedance controller, θ_r after ξ is added); after it, the safety supervisor may
replace the torque (a stop); between the command and the plant, the actuator may delay and lag
it, and the plant may add joint friction. With an actuator model, the observer and the
controller's τ_prev get the saturated command (what the controller knows), not the torque the
drive really produced; without one the two are the same.

The true interaction torque τ_e = K_h(θ_h − θ) + B_h(θ̇_h − θ̇) is evaluated from the plant state at
the start of each period and held over it. Everything random (true plant, disturbance, encoder and
cuff noise) is drawn once per :class:`World` from one seed, so every controller of a comparison
sees the same plant, disturbance, noise and patient (common random numbers), and the same seed
gives bit-identical results.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from exopin.actuator import Actuator
from exopin.controllers.base import Controller, Measurement
from exopin.controllers.impedance import ImpedanceController
from exopin.errors import SimulationDiverged
from exopin.log import RunLog
from exopin.plant import Plant
from exopin.robot import Robot
from exopin.safety import SafetySupervisor
from exopin.shaping import MotionLimits, SmoothStart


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
    """Simulate one controller in ``world`` and return its log.

    Raises:
        SimulationDiverged: the state became non-finite or left ``‖θ‖ < divergence_limit``; the
            message names the controller and the time.
    """
    n, K, dt = world.robot.n, len(world.t), world.dt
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
    plant = Plant(
        world.true_model,
        dt=dt,
        substeps=world.substeps,
        effort_limit=robot.effort_limits,
        actuated=robot.actuated_index if robot.passive else None,
        passive=passive,
        friction=world.friction,
    )
    q_full, v_full = pin.neutral(world.true_model), np.zeros(world.true_model.nv)
    if robot.passive:
        q_full[robot.actuated_index] = world.q0
        v_full[robot.actuated_index] = world.v0
        q_full[robot.passive_index] = passive[2]
    else:
        q_full, v_full = world.q0, world.v0
    plant.reset(q_full, v_full)
    active_state = plant.active_state
    observer = world.make_observer()
    controller.reset(dt)
    patient = world.patient
    if hasattr(patient, "reset"):
        patient.reset()

    log = {
        name: np.empty((K, n))
        for name in ("q", "qd", "q_r", "qd_r", "tau", "tau_cmd", "tau_e", "z1", "z2", "z3")
    }
    # Local names for the hot loop (no dictionary or attribute look-ups per tick).
    log_q, log_qd, log_qr, log_qdr = log["q"], log["qd"], log["q_r"], log["qd_r"]
    log_tau, log_cmd, log_te = log["tau"], log["tau_cmd"], log["tau_e"]
    log_z1, log_z2, log_z3 = log["z1"], log["z2"], log["z3"]
    inner_logs = _loggable(controller)
    extra = {name: np.empty((K, n)) for name in inner_logs}
    extra_logs = [(extra[name], getter) for name, getter in inner_logs.items()]
    m = Measurement(n)
    m_q, m_qd, m_qref, m_qdref, m_qddref = m.q, m.qd, m.q_ref, m.qd_ref, m.qdd_ref
    m_tau_e, m_tau_prev = m.tau_e, m.tau_prev
    applied = np.zeros(n)
    resolution = world.encoder_resolution
    inv_resolution = 1.0 / resolution if resolution > 0.0 else 0.0
    q_meas = np.empty(n)

    def measure(q: np.ndarray, k: int) -> None:
        np.add(q, world.encoder_noise[k], out=q_meas)
        if resolution > 0.0:  # quantise to the nearest encoder count
            np.multiply(q_meas, inv_resolution, out=q_meas)
            np.rint(q_meas, out=q_meas)
            np.multiply(q_meas, resolution, out=q_meas)

    measure(active_state()[0], 0)
    # The reference handed to the controller: θ_d, blended from the measured posture (smooth
    # start) and, for a pure controller, soft-clipped into the range of motion; both are known at
    # the start, so they are applied to the whole grid at once (no per-tick cost). An impedance
    # controller's θ_r = θ_d + ξ is clipped tick by tick, inside it.
    q_d, qd_d, qdd_d = world.q_d, world.qd_d, world.qdd_d
    smooth, limits = world.smooth_start, world.motion_limits
    impedance = isinstance(controller, ImpedanceController)
    if impedance:
        controller.reference_filter = None if limits is None else limits.apply
    if smooth is not None or (limits is not None and not impedance and limits.active(q_d)):
        q_d, qd_d, qdd_d = q_d.copy(), qd_d.copy(), qdd_d.copy()
        if smooth is not None:
            q0 = active_state()[0] if world.ideal_sensing else q_meas
            smooth.prepare(world.t, q0, world.q_d[0])
            smooth.apply_grid(q_d, qd_d, qdd_d)
        if limits is not None and not impedance:
            limits.apply(q_d, qd_d, qdd_d)  # changes nothing where the band is not entered
    supervisor = world.supervisor
    if supervisor is not None:
        supervisor.reset(dt)
    actuator = world.actuator
    if actuator is not None:
        actuator.reset()
        if actuator.identity:
            actuator = None
    imp_logs = None
    if world.log_impedance and isinstance(controller, ImpedanceController):
        imp_logs = {key: np.empty((K, n)) for key in ("xi", "xi_dot", "tau_e_meas")}
        imp_logs["tank_energy"] = np.empty(K)
        log_xi, log_xid, log_tem, log_tank = imp_logs.values()
    # Warm start (the default): the observer begins at the first measurement with the reference's
    # velocity, the best prior a controller has when it engages on a leg already moving along θ_d;
    # [observer] initial_estimate / initial_velocity_offset start ẑ2 elsewhere (world.py).
    start = world.qd_d[0] if world.observer_velocity0 is None else world.observer_velocity0
    observer.reset(q_meas, start)  # θ̇_d(0) = θ̇_ref(0): the blend has ḃ(0) = 0
    z1, z2, z3 = observer.z1, observer.z2, observer.z3
    limit = world.divergence_limit
    limit2 = limit * limit
    ideal = world.ideal_sensing
    times = world.t.tolist()  # Python floats: arithmetic on them is cheap in the step functions
    tau_d, cuff_noise = world.tau_d, world.cuff_noise
    torque_at, step, plant_step, update = (
        patient.torque_at,
        controller.step,
        plant.step,
        observer.update,
    )
    start = time.perf_counter()
    log_passive = np.empty((K, len(robot.passive))) if robot.passive else None
    for k in range(K):
        q, v = active_state()
        if log_passive is not None:
            log_passive[k] = plant.q[robot.passive_index]
        if not q.dot(q) < limit2:  # also catches NaN: a comparison with NaN is False
            raise SimulationDiverged(
                controller.name, float(times[k]), _divergence_detail(world, q, limit)
            )
        tau_e = torque_at(k, q, v)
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
        if not math.isfinite(tau_cmd.dot(tau_cmd)):
            raise SimulationDiverged(
                controller.name,
                float(times[k]),
                f"the controller returned a non-finite torque {tau_cmd}",
            )
        if supervisor is not None:
            tau_cmd = supervisor.step(m.t, m_q, m_qd, m_tau_e, tau_cmd)
        if imp_logs is not None:
            log_xi[k] = controller.xi
            log_xid[k] = controller.xi_dot
            log_tem[k] = m_tau_e
            log_tank[k] = controller.tank_energy
        log_q[k] = q
        log_qd[k] = v
        log_qr[k] = m_qref
        log_qdr[k] = m_qdref
        log_cmd[k] = tau_cmd
        log_te[k] = tau_e
        log_z1[k] = z1
        log_z2[k] = z2
        log_z3[k] = z3
        for array, getter in extra_logs:
            array[k] = getter()
        if actuator is None:
            applied = plant_step(tau_cmd, tau_e, tau_d[k])
            log_tau[k] = applied
        else:
            log_tau[k] = plant_step(actuator.step(tau_cmd), tau_e, tau_d[k])
            applied = plant.saturate(tau_cmd)
        update(q_meas, applied)  # Euler step: the estimates now predict t_{k+1}
    wall = time.perf_counter() - start
    if log_passive is not None:
        extra["q_passive"] = log_passive
    if imp_logs is not None:
        extra.update(imp_logs)
    events = [] if supervisor is None else supervisor.event_dicts()
    return RunLog(
        controller=controller.name,
        joint_names=world.robot.joint_names,
        period=world.period,
        t=world.t,
        q_d=world.q_d,
        qd_d=world.qd_d,
        qdd_d=world.qdd_d,
        q_h=world.q_h,
        tau_d=world.tau_d,
        effort_limit=world.robot.effort_limits,
        wall_time_s=wall,
        extra=extra,
        events=events,
        **log,
    )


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
