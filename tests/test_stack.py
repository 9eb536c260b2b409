"""B robots as one Pinocchio model: each subtree computes what its robot alone does, bit for bit.

:func:`exopin.model.stack.stacked_model` copies B models of one structure as independent subtrees
of the universe; the batched plant integrates B sampled plants with one ABA call per stack, and a
batch of CTC runs evaluates the nominal model with one RNEA call per stack. The comparisons below
use ``assert_array_equal`` (no tolerance), on every shipped leg (revolute joints about unaligned
axes, a passive joint), with armature, and across several stacks.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exopin.control.base import Measurement
from exopin.control.ctc import CTC
from exopin.errors import ConfigError
from exopin.model.plant import Plant
from exopin.model.robot import load_robot, urdf_dir
from exopin.model.stack import STACK, stacked_model, stacks
from exopin.model.uncertainty import perturb_model

LEGS = sorted(p.name for p in urdf_dir().glob("*.urdf"))


def _sampled(model, count, seed=0, armature=False):
    rng = np.random.default_rng(seed)
    models = [perturb_model(model, 0.2, rng).model for _ in range(count)]
    if armature:
        for m in models:
            m.armature = rng.uniform(0.0, 0.05, m.nv)
    return models


@pytest.mark.parametrize("urdf", LEGS)
@pytest.mark.parametrize("armature", [False, True])
def test_aba_and_rnea_of_each_subtree_equal_the_robot_alone(urdf, armature):
    models = _sampled(pin.buildModelFromUrdf(str(urdf_dir() / urdf)), 5, armature=armature)
    stack = stacked_model(models)
    data = stack.createData()
    nv = models[0].nv
    assert stack.nq == 5 * models[0].nq and stack.nv == 5 * nv and stack.njoints == 5 * nv + 1
    rng = np.random.default_rng(1)
    q, v, x = (rng.normal(size=(5, nv)) for _ in range(3))
    aba = pin.aba(stack, data, q.ravel(), v.ravel(), 10.0 * x.ravel()).reshape(5, nv)
    rnea = pin.rnea(stack, data, q.ravel(), v.ravel(), x.ravel()).reshape(5, nv)
    for b, model in enumerate(models):
        alone = model.createData()
        np.testing.assert_array_equal(aba[b], pin.aba(model, alone, q[b], v[b], 10.0 * x[b]))
        np.testing.assert_array_equal(rnea[b], pin.rnea(model, alone, q[b], v[b], x[b]))
    # each subtree has its own robot: the rows differ, and the stack's limits are the members'
    assert not np.array_equal(aba[0], aba[1])
    np.testing.assert_array_equal(
        stack.effortLimit, np.concatenate([m.effortLimit for m in models])
    )
    np.testing.assert_array_equal(stack.armature, np.concatenate([m.armature for m in models]))


def test_the_subtrees_do_not_interact():
    """A NaN state in one subtree leaves the others' accelerations unchanged, bit for bit."""
    models = _sampled(load_robot().model, 3)
    stack = stacked_model(models)
    q, v, tau = np.zeros((3, 3)), np.ones((3, 3)), np.full((3, 3), 5.0)
    clean = pin.aba(stack, stack.createData(), q.ravel(), v.ravel(), tau.ravel()).reshape(3, 3)
    q[1] = np.nan
    dirty = pin.aba(stack, stack.createData(), q.ravel(), v.ravel(), tau.ravel()).reshape(3, 3)
    assert np.isnan(dirty[1]).all()
    np.testing.assert_array_equal(dirty[[0, 2]], clean[[0, 2]])


def test_stacks_split_a_batch_into_consecutive_stacks_of_at_most_stack():
    models = _sampled(load_robot().model, 2 * STACK + 3)
    parts = stacks(models)
    assert [(r.start, r.stop) for r, _, _ in parts] == [
        (0, STACK),
        (STACK, 2 * STACK),
        (2 * STACK, 2 * STACK + 3),
    ]
    assert [m.nv for _, m, _ in parts] == [3 * STACK, 3 * STACK, 9]


def test_a_stack_refuses_robots_of_another_structure_or_gravity():
    leg = load_robot().model
    other = pin.buildModelFromUrdf(str(urdf_dir() / "exo_leg_2dof_sagittal.urdf"))
    with pytest.raises(ConfigError, match="joints or gravity"):
        stacked_model([leg, other])
    moon = pin.Model(leg)
    moon.gravity = pin.Motion(np.array([0.0, 0.0, -1.62, 0.0, 0.0, 0.0]))
    with pytest.raises(ConfigError, match="joints or gravity"):
        stacked_model([leg, moon])
    with pytest.raises(ConfigError, match="at least one"):
        stacked_model([])


@pytest.mark.parametrize("urdf", LEGS)
def test_a_plant_of_several_stacks_with_a_frozen_member_integrates_each_run_as_alone(urdf):
    # (on the ankle leg the neutral posture is no equilibrium: a frozen run's θ̈ is really zeroed)
    B = STACK + 3  # two stacks
    models = _sampled(pin.buildModelFromUrdf(str(urdf_dir() / urdf)), B, seed=2)
    plants = [Plant(m, effort_limit=np.inf) for m in models]  # (the ankle has no drive)
    nv = models[0].nv
    rng = np.random.default_rng(3)
    q0, v0 = rng.normal(size=(B, nv)) * 0.3, rng.normal(size=(B, nv))
    taus = rng.normal(size=(30, B, nv)) * 20.0
    batch = Plant.stack(plants)
    batch.reset(q0, v0)
    frozen = STACK + 1
    for k in range(30):
        if k == 10:
            batch.q[frozen] = np.nan  # as a diverged run: frozen, and its state is not finite
            batch.deactivate(frozen)
        batch.step(taus[k])
    assert np.isnan(batch.q[frozen]).all() and not batch.v[frozen].any()
    for b, plant in enumerate(plants):
        if b == frozen:
            continue
        plant.reset(q0[b], v0[b])
        for k in range(30):
            plant.step(taus[k, b])
        np.testing.assert_array_equal(batch.q[b], plant.q, err_msg=f"run {b}")
        np.testing.assert_array_equal(batch.v[b], plant.v, err_msg=f"run {b}")


def test_a_batch_of_ctc_over_several_stacks_equals_each_run_alone():
    model = load_robot().model
    B = STACK + 2
    members = [CTC(model) for _ in range(B)]
    batch = CTC.stack(members)
    rng = np.random.default_rng(4)
    m = Measurement(3, B)
    for name in ("q", "qd", "q_ref", "qd_ref", "qdd_ref"):
        getattr(m, name)[:] = rng.normal(size=(B, 3))
    tau = batch.step(m).copy()
    for b, ctrl in enumerate(members):
        one = Measurement(3)
        for name in ("q", "qd", "q_ref", "qd_ref", "qdd_ref"):
            getattr(one, name)[:] = getattr(m, name)[b]
        np.testing.assert_array_equal(tau[b], ctrl.step(one), err_msg=f"run {b}")


def test_a_stack_of_one_robot_is_that_robot():
    """The last stack of a batch may hold one run (B = 17 with stacks of 16)."""
    (model,) = _sampled(load_robot().model, 1, seed=5)
    stack = stacked_model([model])
    assert stack.nv == model.nv and list(stack.names)[1:] == [f"0/{n}" for n in model.names[1:]]
    q, v, tau = np.full(3, 0.3), np.full(3, -0.5), np.full(3, 4.0)
    np.testing.assert_array_equal(
        pin.aba(stack, stack.createData(), q, v, tau), pin.aba(model, model.createData(), q, v, tau)
    )
    assert [(r.start, r.stop) for r, _, _ in stacks([model] * (STACK + 1))][-1] == (
        STACK,
        STACK + 1,
    )
