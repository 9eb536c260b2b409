"""The perturbed 'true' model: bounds, reproducibility, the nominal untouched, physical inertias."""

import numpy as np
import pinocchio as pin
import pytest

from exopin.errors import ConfigError
from exopin.model.uncertainty import perturb_model


def _params(m):
    return [
        (
            m.inertias[i].mass,
            np.array(m.inertias[i].lever),
            np.linalg.eigvalsh(m.inertias[i].inertia),
            np.array(m.jointPlacements[i].translation),
        )
        for i in range(1, m.njoints)
    ]


@pytest.mark.parametrize("mode", ["uniform", "extreme"])
def test_bounds_hold_for_every_parameter(leg, mode):
    level = 0.2
    nominal = _params(leg.model)
    for seed in range(20):
        true = _params(perturb_model(leg.model, level, seed, mode).model)
        for (m0, c0, i0, p0), (m1, c1, i1, p1) in zip(nominal, true, strict=True):
            # The level is the claim; 1e-12 is rounding slack of a ratio of order 1 (measured
            # excess 0).
            assert abs(m1 / m0 - 1) <= level + 1e-12
            for a, b in ((c0, c1), (i0, i1), (p0, p1)):
                # 1e-12 tells a zero entry from the smallest real one (1e-3 here)
                nz = np.abs(a) > 1e-12
                # 1e-9: the eigenvalues of the rotated second moments round to ~1e-15
                # relative (measured excess 1.4e-15 in extreme mode)
                assert np.all(np.abs(b[nz] / a[nz] - 1) <= level + 1e-9)
                assert np.all(np.abs(b[~nz]) <= 1e-12)  # zero stays zero (measured exactly 0)


def test_extreme_mode_sits_on_the_vertices(leg):
    pert = perturb_model(leg.model, 0.2, 3, "extreme")
    for d in pert.deltas.values():
        for values in d.values():
            # default rtol 1e-7: ±level exactly on a vertex (measured exact), rounding slack
            np.testing.assert_allclose(np.abs(values), 0.2)
    # ... and the model itself carries them, not only the record of the draw: each link's mass
    # is its nominal mass times 1 ± 0.2 with the recorded sign (measured 4e-17 off)
    for i, name in enumerate(leg.joint_names, start=1):
        ratio = pert.model.inertias[i].mass / leg.model.inertias[i].mass
        assert ratio - 1.0 == pytest.approx(pert.deltas[name]["mass"][0], abs=1e-12)


def test_perturbation_actually_changes_the_model(leg):
    true = perturb_model(leg.model, 0.2, 1).model
    q = np.array([0.1, 0.4, 0.6])
    m_nom = pin.crba(leg.model, leg.model.createData(), q)
    m_true = pin.crba(true, true.createData(), q)
    # measured 2.57 kg·m² on entries up to 5.1; 0.01 is far above rounding (1e-15)
    assert np.max(np.abs(m_true - m_nom)) > 0.01


def test_seed_reproducible_and_nominal_untouched(leg):
    before = _params(leg.model)
    a = _params(perturb_model(leg.model, 0.2, 42).model)
    b = _params(perturb_model(leg.model, 0.2, np.random.default_rng(42)).model)
    c = _params(perturb_model(leg.model, 0.2, 43).model)
    for x, y in zip(a, b, strict=True):
        for u, v in zip(x, y, strict=True):
            assert np.array_equal(u, v)  # bit for bit
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c, strict=True))
    after = _params(leg.model)
    for x, y in zip(before, after, strict=True):
        for u, v in zip(x, y, strict=True):
            assert np.array_equal(u, v)


def test_perturbed_inertias_are_physical(leg):
    for seed in range(50):
        true = perturb_model(leg.model, 0.2, seed, "extreme").model
        for i in range(1, true.njoints):
            moments = np.linalg.eigvalsh(true.inertias[i].inertia)
            assert moments[0] > 0
            # triangle inequality; 1e-12 is rounding slack (smallest measured margin 8e-4)
            assert moments[0] + moments[1] >= moments[2] - 1e-12
        # the joint-space inertia stays positive definite
        assert np.linalg.eigvalsh(pin.crba(true, true.createData(), np.zeros(3)))[0] > 0


@pytest.mark.parametrize("level", [-0.1, 1.0, float("nan")])
def test_bad_level(leg, level):
    with pytest.raises(ConfigError, match="fraction"):
        perturb_model(leg.model, level, 0)
