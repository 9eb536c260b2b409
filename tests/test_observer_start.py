"""The observer's starting estimate ([observer] initial_estimate, initial_velocity_offset).

The default start (``"measured"``: ẑ1 = the first encoder reading, ẑ2 = θ̇_d(0), ẑ3 = 0) is the
warm start every shipped result was made with, and must stay bit for bit what it was; the other
starts must converge as the linear ESO predicts (paper Fig 4).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from exopin.errors import ConfigError
from exopin.io.config import load_config
from exopin.scenario import build_impedance, build_reference, build_robot, impedance_table
from exopin.simulation.comparison import assemble_run
from exopin.simulation.loop import run

DURATION = 0.3  # [s]: 60/ω0, long enough for the start's transient (10/ω0) and a window after it
OMEGA0 = 200.0  # [rad/s] the shipped observer bandwidth (configs/default.toml)
DT = 1e-3  # [s] the shipped control period


@pytest.fixture(scope="module")
def parts():
    """The nominal robot, θ_d and the tabulated impedance, built once (each run draws its world)."""
    config = load_config(None, {"scenario.duration": DURATION})
    robot = build_robot(config)
    reference = build_reference(config, robot)
    design = build_impedance(config, robot, reference.period)
    return robot, reference, impedance_table(design, reference.period, DT)


def _assemble(parts, overrides=None, controller="imp-asmc"):
    robot, reference, impedance = parts
    config = load_config(None, {"scenario.duration": DURATION, **(overrides or {})})
    return assemble_run(config, controller, robot=robot, reference=reference, impedance=impedance)


def _run(parts, overrides=None, controller="imp-asmc"):
    return run(*_assemble(parts, overrides, controller))


def _same_logs(a, b) -> bool:
    names = [f.name for f in dataclasses.fields(a) if f.name not in ("wall_time_s", "extra")]
    arrays = all(np.array_equal(getattr(a, k), getattr(b, k)) for k in names if k != "controller")
    extras = a.extra.keys() == b.extra.keys() and all(
        np.array_equal(a.extra[k], b.extra[k]) for k in a.extra
    )
    return arrays and extras


def test_default_start_is_the_warm_start_and_leaves_the_run_unchanged_bit_for_bit(parts):
    world, controller = _assemble(parts)
    assert world.observer_velocity0 is None  # the code path that existed before the option
    default = run(world, controller)
    # The warm start: ẑ2(0) is θ̇_d(0), which is also the plant's true θ̇(0), exactly.
    assert np.array_equal(default.z2[0], world.qd_d[0])
    assert np.array_equal(default.z2[0], default.qd[0])
    assert np.array_equal(default.z3[0], np.zeros(3))
    # The same start given as an explicit array runs the very same computation.
    world, controller = _assemble(parts)
    explicit = run(dataclasses.replace(world, observer_velocity0=world.qd_d[0].copy()), controller)
    assert _same_logs(default, explicit)
    # And so do the default's keys written out.
    spelled = _run(
        parts, {"observer.initial_estimate": "measured", "observer.initial_velocity_offset": 0.0}
    )
    assert _same_logs(default, spelled)


def test_zero_start_and_per_joint_offsets(parts):
    zero = _run(parts, {"observer.initial_estimate": "zero"}, controller="ctc")
    assert np.array_equal(zero.z2[0], np.zeros(3)) and np.array_equal(zero.z3[0], np.zeros(3))
    # ẑ1(0) is the first measurement: the true θ(0) within the encoder's noise and one count.
    assert np.abs(zero.z1[0] - zero.q[0]).max() < 1e-3  # [rad] noise 5e-5 rad, count 4.8e-5 rad
    offsets = {"hip_abduction": 0.5, "hip_flexion": -1.0, "knee": 2.0}
    world, _ = _assemble(parts, {"observer.initial_velocity_offset": offsets})
    assert np.array_equal(world.observer_velocity0, world.qd_d[0] + [0.5, -1.0, 2.0])
    world, _ = _assemble(
        parts, {"observer.initial_estimate": "zero", "observer.initial_velocity_offset": 0.25}
    )
    assert np.array_equal(world.observer_velocity0, np.full(3, 0.25))


def test_unknown_start_is_a_config_error_naming_the_choices(parts):
    with pytest.raises(ConfigError, match=r"initial_estimate = 'true'.*'measured', 'zero'"):
        _assemble(parts, {"observer.initial_estimate": "true"})


def _start_response(k: np.ndarray, omega0: float = OMEGA0, dt: float = DT) -> np.ndarray:
    r"""e2_k / e2(0): the forward-Euler linear ESO's velocity error from an error in ẑ2 alone.

    Derivation (by hand, independent of the code). In the linear region |ε| ≤ h the error
    e = ẑ − z obeys e_{k+1} = (I + dt A) e_k with det(sI − A) = (s + ω0)³. Continuous time:
    from e(0) = (0, e2, 0), E2(s) = e2 s(s + 3ω0)/(s + ω0)³. Forward Euler maps s = (z − 1)/dt
    exactly, and Σ e_k z^−k = (z/dt)(sI − A)^−1 e(0), so with p = 1 − ω0 dt, c = ω0 dt and
    u = z − p: E2(z) = e2 z (z − 1)(z − 1 + 3c)/u³ = e2 z (u² + c u − 2c²)/u³, whose inverse
    (z/u ↔ p^k, z/u² ↔ k p^(k−1), z/u³ ↔ k(k−1)/2 p^(k−2)) is

        e2_k / e2(0) = p^k (1 + (c/p) k − (c/p)² k (k − 1)),

    → e^(−ω0 t)(1 + ω0 t − (ω0 t)²) as dt → 0.
    """
    p, c = 1.0 - omega0 * dt, omega0 * dt
    return p**k * (1.0 + (c / p) * k - (c / p) ** 2 * k * (k - 1))


def test_start_transient_decays_as_the_linear_eso_predicts(parts):
    # With ideal sensing the controller gets the true θ, θ̇ and the observer only watches, so the
    # plant's trajectory is the same whatever the observer's start: the difference of two runs'
    # ẑ2 is exactly the start's transient (the steady observer error, about 0.2 rad/s at the knee
    # here, cancels). An offset of 1 rad/s keeps |ε| ≤ 2e-3 rad < h = 5e-3 rad (measured), so the
    # observer stays linear and the closed form above holds to rounding.
    ideal = {"scenario.ideal_sensing": True}
    warm = _run(parts, ideal)
    started = _run(parts, ideal | {"observer.initial_velocity_offset": 1.0})
    assert np.array_equal(started.qd, warm.qd)  # the same plant trajectory
    assert np.abs(started.z1 - started.q).max() < 5e-3  # inside fal's linear region [rad]
    delta = started.z2 - warm.z2  # [rad/s], per unit of offset
    k = np.arange(len(delta))
    expected = _start_response(k)
    assert np.abs(delta - expected[:, None]).max() < 1e-9  # rounding of ~300 updates
    # The bound: after 10/ω0 = 50 ms the transient is below 5 % of its start. Continuous time
    # gives e^−10 |1 + 10 − 100| = 0.40 % at 10/ω0 (and less after: e^−x x² falls for x > 2);
    # forward Euler at ω0 dt = 0.2 gives 0.8^50 |1 + 12.5 − 0.0625·2450| = 0.20 %. 5 % leaves
    # a factor 25 for fal's slower start outside |ε| ≤ h at larger offsets.
    after = k >= round(10.0 / OMEGA0 / DT)
    assert np.abs(delta[after]).max() < 0.05
    # the closed form's own 0.20 % (above), to the two digits quoted: measured 0.2007 %
    assert np.abs(expected[after]).max() == pytest.approx(0.0020, abs=1e-4)


def test_estimate_started_away_converges_in_closed_loop(parts):
    # In closed loop IMP-ASMC uses ẑ2 at once, so the wrong start also kicks the plant; the
    # estimation error after 10/ω0 must be back at the warm start's own error (the observer's
    # steady error, which no start removes) within 5 % of the initial error, for offsets on
    # either side and large enough to leave fal's linear region (5 rad/s: |ε| up to 1e-2 rad).
    warm = _run(parts)
    floor = np.abs(warm.z2 - warm.qd)[round(10.0 / OMEGA0 / DT) :].max(axis=0)  # [rad/s]
    for offset in (-2.0, 1.0, 5.0):
        log = _run(parts, {"observer.initial_velocity_offset": offset})
        error = np.abs(log.z2 - log.qd)
        # ẑ2(0) − θ̇(0) is the offset itself: one addition, measured ≤ 2.2e-16 off; slack only
        assert np.allclose(error[0], abs(offset), rtol=1e-12)
        late = error[round(10.0 / OMEGA0 / DT) :].max(axis=0)
        # measured: at most floor + 1.7 % of |e0| (knee), against 5 %
        assert np.all(late <= floor + 0.05 * abs(offset)), (offset, late, floor)
