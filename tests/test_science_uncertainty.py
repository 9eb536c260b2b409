"""The perturbed plant is the nominal one scaled by exactly the δ it reports, by hand.

Each parameter group of each link is checked against (1 + δ) × nominal using the δ the
Perturbation records; the second-moment scaling is worked by hand on diag(1, 2, 3):
s = ½ tr I − I_k = (2, 1, 0), scaled by (1.1, 0.9, 1.2) → (2.2, 0.9, 0), so
I_k = Σ_{j≠k} s_j = (0.9, 2.2, 3.1). Tolerances: a few float operations, rel = 1e-12.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from exopin.model.uncertainty import _scale_second_moments, perturb_model

REL = 1e-12  # float rounding only


def test_second_moments_by_hand_on_a_rotated_body():
    rot = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    inertia = rot @ np.diag([1.0, 2.0, 3.0]) @ rot.T
    got = _scale_second_moments(inertia, {"second_moments": np.array([0.1, -0.1, 0.2])})
    np.testing.assert_allclose(got, rot @ np.diag([0.9, 2.2, 3.1]) @ rot.T, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode", ["uniform", "extreme"])
def test_every_parameter_is_nominal_times_one_plus_its_delta(leg, mode):
    nominal = leg.model
    pert = perturb_model(nominal, 0.2, 7, mode=mode)
    true = pert.model
    assert pert.level == 0.2 and pert.mode == mode
    assert set(pert.deltas) == {nominal.names[i] for i in range(1, nominal.njoints)}
    for i in range(1, nominal.njoints):
        d = pert.deltas[nominal.names[i]]
        for group in ("mass", "com", "second_moments", "placement"):
            assert np.all(np.abs(d[group]) <= 0.2 + 1e-15), group
            if mode == "extreme":
                np.testing.assert_allclose(np.abs(d[group]), 0.2, rtol=REL)
        nom_i, true_i = nominal.inertias[i], true.inertias[i]
        assert true_i.mass == pytest.approx(nom_i.mass * (1 + d["mass"][0]), rel=REL)
        np.testing.assert_allclose(
            true_i.lever, np.asarray(nom_i.lever) * (1 + d["com"]), rtol=REL, atol=1e-15
        )
        nom_p, true_p = nominal.jointPlacements[i], true.jointPlacements[i]
        np.testing.assert_allclose(
            true_p.translation,
            np.asarray(nom_p.translation) * (1 + d["placement"]),
            rtol=REL,
            atol=1e-15,
        )
        np.testing.assert_array_equal(true_p.rotation, nom_p.rotation)
        # Principal moments: each I_k = s_i + s_j changes by a factor within [0.8, 1.2].
        nom_moments = np.linalg.eigvalsh(nom_i.inertia)
        true_moments = np.linalg.eigvalsh(true_i.inertia)
        assert np.all(true_moments >= 0.8 * nom_moments - 1e-12)
        assert np.all(true_moments <= 1.2 * nom_moments + 1e-12)


def test_level_zero_is_the_nominal_model(leg):
    nominal = leg.model
    true = perturb_model(nominal, 0.0, 3).model
    for i in range(1, nominal.njoints):
        assert true.inertias[i].mass == nominal.inertias[i].mass
        np.testing.assert_allclose(
            true.inertias[i].inertia, nominal.inertias[i].inertia, rtol=0, atol=1e-15
        )
        np.testing.assert_array_equal(
            true.jointPlacements[i].translation, nominal.jointPlacements[i].translation
        )


def test_uniform_deltas_fill_the_box(leg):
    # 40 draws × 3 links × 10 parameters = 1200 uniform δ on [−0.2, 0.2]: the sample max and
    # min are within 0.2·(1 − 1e-2) of the bounds with probability 1 − 2·0.995^1200 ≈ 1 − 5e-3;
    # the mean is 0 ± 3·0.115/√1200 = ±0.01 (3 standard errors).
    deltas = []
    for seed in range(40):
        for d in perturb_model(leg.model, 0.2, seed).deltas.values():
            deltas.extend(
                np.concatenate([d[g] for g in ("mass", "com", "second_moments", "placement")])
            )
    deltas = np.array(deltas)
    assert deltas.max() > 0.198 and deltas.min() < -0.198
    assert abs(deltas.mean()) < 0.01
    # Uniform on [−a, a] has standard deviation a/√3 = 0.1155; extreme mode would give 0.2.
    assert deltas.std() == pytest.approx(0.2 / np.sqrt(3), rel=0.05)


def test_defaults_are_twenty_percent_and_seed_zero(leg):
    default = perturb_model(leg.model)
    explicit = perturb_model(leg.model, 0.2, 0)
    assert default.level == 0.2 and default.mode == "uniform"
    for name, d in default.deltas.items():
        for group, value in d.items():
            np.testing.assert_array_equal(value, explicit.deltas[name][group])
