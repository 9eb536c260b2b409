"""The :class:`~exopin.simulation.loop.World` of a configuration.

The true plant, the patient, the disturbance and sensor noise, the observer, the motion limits
and the safety supervisor.

Seeding (common random numbers): one ``numpy.random.SeedSequence(seed)`` is spawned into one
stream per source of randomness, in a fixed order — true plant, disturbance, sensor noise,
patient — so that every controller of a comparison sees the same plant, disturbance, noise and
patient, and changing one source (say, the noise level) leaves the others' draws unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from exopin.control.observer import ExtendedStateObserver, nominal_b0
from exopin.control.shaping import MotionLimits, SmoothStart
from exopin.control.supervisor import SafetySupervisor
from exopin.errors import ConfigError
from exopin.human.patient import ActivePatient, PassivePatient, PatientIntent, ResistingPatient
from exopin.io.config import per_joint, require
from exopin.model.actuator import Actuator
from exopin.model.robot import Robot
from exopin.model.uncertainty import perturb_model
from exopin.reference import GaitTrajectory
from exopin.reference.checks import check_reference_range
from exopin.scenario.controllers import scales_for
from exopin.scenario.nominal import build_reference, build_robot, patient_gait
from exopin.simulation.disturbances import Disturbance, SensorNoise
from exopin.simulation.loop import World
from exopin.simulation.resources import check_run, run_size


def build_world(
    config: Mapping[str, Any],
    robot: Robot | None = None,
    reference: GaitTrajectory | None = None,
    streamed: bool = False,
) -> World:
    """Draw everything random for one comparison and tabulate it on the control grid.

    ``streamed``: the run will keep only its measures (a study's), which its memory check counts.
    """
    sc = config["scenario"]
    robot = build_robot(config) if robot is None else robot
    reference = build_reference(config, robot) if reference is None else reference
    names = robot.joint_names
    n = robot.n
    # Per-joint tables match a joint by its name, then by its clinical role (exopin.model.roles),
    # and the patient's, disturbance's and supervisor's torques are those of the reference adult
    # joint of that role, scaled to this joint (exopin.model.scales) unless scenario.scale_to_robot
    # is false.
    scales = scales_for(config, robot)

    def joints(value: Any, key: str) -> np.ndarray:
        return per_joint(value, names, key, aliases=scales.columns)

    scaled = bool(sc.get("scale_to_robot", True))
    size = scales.size_ratio if scaled else np.ones(n)
    drive = scales.drive_ratio if scaled else np.ones(n)
    duration, dt = float(sc["duration"]), float(sc["control_dt"])
    require(duration > 0.0, f"scenario.duration = {duration} must be positive [s]")
    require(0.0 < dt <= 0.01, f"scenario.control_dt = {dt} must be in (0, 0.01] s")
    require(sc["plant_substeps"] >= 1, "scenario.plant_substeps must be >= 1")
    # Refuse a run the memory (or the time bound) cannot hold, before tabulating anything.
    check_run(run_size(config, n, reference.period, streamed=streamed))
    steps = int(round(duration / dt))
    require(steps >= 2, f"scenario.duration = {duration} s is shorter than two control periods")
    t = np.arange(steps) * dt

    seeds = np.random.SeedSequence(int(sc["seed"])).spawn(4)
    plant_rng, dist_rng, noise_rng, patient_rng = (np.random.default_rng(s) for s in seeds)
    del patient_rng  # reserved: the patient model is deterministic for now

    perturbation = perturb_model(
        robot.plant, float(sc["uncertainty"]), plant_rng, sc.get("uncertainty_mode", "uniform")
    )
    q_d, qd_d, qdd_d = reference.evaluate(t)

    gait = (
        patient_gait(config, robot, reference) if config["patient"]["model"] == "active" else None
    )
    patient, q_h = _patient(config["patient"], reference, t, q_d, joints, size, gait)
    tau_d = _disturbance(config["disturbance"], t, joints, drive, dist_rng)
    sensors, encoder_noise, cuff_noise = _sensors(config["noise"], steps, n, noise_rng)

    make_observer, velocity0 = _observer(config["observer"], robot, joints, dt, qd_d[0])

    offset = np.radians(joints(sc["initial_offset_deg"], "scenario.initial_offset_deg"))
    limits, smooth, supervisor = _safety(config, robot, joints, size, scales.inertia)
    check_reference_range(config, robot, reference, limits, supervisor)
    actuator, friction = _actuator(config.get("actuator", {}), n, dt, joints)
    return World(
        robot=robot,
        true_model=perturbation.model,
        t=t,
        period=reference.period,
        q_d=q_d,
        qd_d=qd_d,
        qdd_d=qdd_d,
        patient=patient,
        q_h=q_h,
        tau_d=tau_d,
        encoder_noise=encoder_noise,
        cuff_noise=cuff_noise,
        encoder_resolution=sensors.resolution,
        q0=q_d[0] + offset,
        v0=qd_d[0].copy(),
        dt=dt,
        substeps=int(sc["plant_substeps"]),
        make_observer=make_observer,
        divergence_limit=float(sc.get("divergence_limit_rad", 10.0)),
        ideal_sensing=bool(sc.get("ideal_sensing", False)),
        motion_limits=limits,
        smooth_start=smooth,
        supervisor=supervisor,
        actuator=actuator,
        friction=friction,
        observer_velocity0=velocity0,
    )


def _patient(pat, reference, t, q_d, joints, size, gait=None):
    """The patient of ``[patient]`` prepared on the grid ``t``, and its intent θ_h there.

    ``gait`` is the patient's own gait (``patient.gait``, on θ_d's period), or None: θ_h is then
    drawn from the therapist's θ_d. Either way amplitude_scale and lag_fraction apply.
    """
    kind = pat["model"]
    if kind == "active":
        intent = PatientIntent(
            reference if gait is None else gait,
            amplitude_scale=joints(pat["amplitude_scale"], "patient.amplitude_scale"),
            lag_s=float(pat["lag_fraction"]) * reference.period,
            period=reference.period,
        )
        patient = ActivePatient(
            intent,
            K_h=joints(pat["stiffness"], "patient.stiffness") * size,
            B_h=joints(pat["damping"], "patient.damping") * size,
        )
        q_h = intent.evaluate(t)[0]
    elif kind == "passive":
        patient = PassivePatient(len(size))
        q_h = q_d.copy()
    else:
        raise ConfigError(f"patient.model = {kind!r} must be 'active' or 'passive'")
    resist = joints(pat.get("resist_torque", 0.0), "patient.resist_torque")
    if np.any(resist != 0.0):
        patient = ResistingPatient(
            patient,
            resist,
            start=float(pat.get("resist_start", 0.0)),
            duration=float(pat.get("resist_duration", 0.3)),
            rise=float(pat.get("resist_rise", 0.0)),
        )
    patient.prepare(t)
    return patient, q_h


def _disturbance(dist, t, joints, drive, rng) -> np.ndarray:
    """The bounded disturbance torque of ``[disturbance]`` on the grid ``t``."""
    disturbance = Disturbance(
        joints(dist["amplitude"], "disturbance.amplitude") * drive,
        rng=rng,
        freq_range=tuple(dist["frequencies_hz"]),
        noise_fraction=float(dist["noise_fraction"]),
        noise_cutoff_hz=float(dist["noise_cutoff_hz"]),
    )
    return disturbance.sample(t)


def _sensors(noise, steps: int, n: int, rng):
    """The sensors of ``[noise]`` and their encoder and cuff noise over ``steps`` ticks."""
    counts = int(noise["encoder_counts"])
    sensors = SensorNoise(
        encoder_std=np.radians(float(noise["encoder_std_deg"])),
        cuff_std=float(noise["cuff_std"]),
        counts_per_rev=counts if counts > 0 else None,
        rng=rng,
    )
    return sensors, sensors.sample_encoder(steps, n), sensors.sample_cuff(steps, n)


def _observer(obs, robot, joints, dt: float, qd_d0: np.ndarray):
    """The observer factory of ``[observer]`` (its parameters checked now) and ẑ2(0) or None."""
    b0 = joints(obs["b0"], "observer.b0") if "b0" in obs else nominal_b0(robot.model)
    omega0 = joints(obs["omega0"], "observer.omega0")
    h = float(obs["h"])

    def make_observer() -> ExtendedStateObserver:
        return ExtendedStateObserver(b0, omega0, h, dt)

    make_observer()  # validate the observer's parameters now, not in the middle of a run
    return make_observer, _observer_velocity0(obs, qd_d0, joints)


def _actuator(act, n: int, dt: float, joints):
    """The drive of ``[actuator]`` (delay, bandwidth, rate limit) and its friction, or None."""
    rate = joints(act.get("rate_limit", 0.0), "actuator.rate_limit")
    delay, bandwidth = int(act.get("delay_ticks", 0)), float(act.get("bandwidth_hz", 0.0))
    actuator = Actuator(n, dt, delay, bandwidth, rate)
    viscous = joints(act.get("viscous", 0.0), "actuator.viscous")
    coulomb = joints(act.get("coulomb", 0.0), "actuator.coulomb")
    friction = None
    if np.any(viscous != 0.0) or np.any(coulomb != 0.0):
        friction = (viscous, coulomb, float(act.get("coulomb_velocity", 0.01)))
    return (None if actuator.identity else actuator), friction


#: The observer's starting estimates (``[observer] initial_estimate``): ẑ2(0) = θ̇_d(0) or 0.
OBSERVER_STARTS = ("measured", "zero")


def _observer_velocity0(obs: Mapping[str, Any], qd_d0: np.ndarray, joints) -> np.ndarray | None:
    """The observer's ẑ2(0) [rad/s] of ``[observer]``, or None for the warm start θ̇_d(0).

    ``"measured"`` without an offset is None, so the default run is the very same computation
    as before the option existed (bit for bit); ``joints(value, key)`` expands a per-joint value.
    """
    start = str(obs.get("initial_estimate", "measured"))
    require(
        start in OBSERVER_STARTS,
        f"observer.initial_estimate = {start!r} must be one of "
        + ", ".join(repr(s) for s in OBSERVER_STARTS),
    )
    offset = joints(obs.get("initial_velocity_offset", 0.0), "observer.initial_velocity_offset")
    require(
        bool(np.all(np.isfinite(offset))),
        f"observer.initial_velocity_offset = {offset.tolist()} must be finite [rad/s]",
    )
    if start == "measured" and not np.any(offset != 0.0):
        return None
    base = qd_d0 if start == "measured" else np.zeros_like(qd_d0)
    return base + offset


def _safety(config: Mapping[str, Any], robot: Robot, joints, size: np.ndarray, inertia: np.ndarray):
    """Motion limits, smooth start and supervisor of ``[limits]`` and ``[safety]`` (or None).

    ``joints(value, key)`` expands a per-joint value; ``size`` scales the interaction limits and
    the stop damping from the reference adult joints to this robot's, ``inertia`` is the joints'
    effective inertia M̄ [kg·m²] (exopin.model.scales).
    """
    names = robot.joint_names
    lim = config.get("limits", {})
    lower = np.maximum(
        robot.lower_limits,
        np.radians(joints(lim.get("rom_lower_deg", -180.0), "limits.rom_lower_deg")),
    )
    upper = np.minimum(
        robot.upper_limits,
        np.radians(joints(lim.get("rom_upper_deg", 180.0), "limits.rom_upper_deg")),
    )
    require(
        bool(np.all(lower < upper)),
        "limits.rom_lower_deg/rom_upper_deg leave an empty range of motion for joint(s) "
        + ", ".join(n for n, ok in zip(names, lower < upper, strict=True) if not ok),
    )
    limits = None
    if lim.get("enabled", True):
        limits = MotionLimits(
            lower, upper, np.radians(float(lim.get("band_deg", 5.0))), robot.velocity_limits
        )
    start = float(lim.get("smooth_start_s", 0.0))
    require(start >= 0.0, f"limits.smooth_start_s = {start} must be >= 0 (0 = off)")
    smooth = SmoothStart(start) if start > 0.0 else None
    saf = config.get("safety", {})
    supervisor = None
    if saf.get("enabled", True):
        # The damping stop is capped by the joints' effective inertia and the bandwidth of the
        # velocity it feeds back (the observer's ω0), see exopin.control.supervisor.
        omega0 = config.get("observer", {}).get("omega0")
        bandwidth = None if omega0 is None else joints(omega0, "observer.omega0")
        windows = ("saturation_window", "chattering_limit", "chattering_window")
        options = {
            key: float(saf[key]) for key in windows if key in saf
        }  # else exopin.control.supervisor's
        supervisor = SafetySupervisor(
            names,
            tau_e_limit=joints(saf.get("interaction_limit", np.inf), "safety.interaction_limit")
            * size,
            tau_e_time=float(saf.get("interaction_time", 0.1)),
            rom_lower=lower,
            rom_upper=upper,
            saturation_time=float(saf.get("saturation_time", np.inf)),
            effort_limit=robot.effort_limits,
            velocity_limit=robot.velocity_limits,
            stop_mode=str(saf.get("stop_mode", "damping")),
            ramp_time=float(saf.get("ramp_time", 0.2)),
            damping=joints(saf.get("damping", 20.0), "safety.damping") * size,
            inertia=inertia,
            velocity_bandwidth=bandwidth,
            **options,
        )
    return limits, smooth, supervisor
