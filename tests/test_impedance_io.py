import numpy as np
import pytest

from exopin.errors import ImpedanceError, UncertifiedImpedance
from exopin.impedance import ImpedanceDesign, ImpedanceTargets, design_impedance, load_design
from exopin.impedance.default import default_design

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")


@pytest.fixture(scope="module")
def design():
    return design_impedance(ImpedanceTargets.default(JOINTS), 1.1, grid=100)


def test_saved_file_holds_the_documented_arrays(design, tmp_path):
    path = design.save(tmp_path / "imp.npz")
    with np.load(path, allow_pickle=False) as data:
        k = 100 * 10
        for key in ("Md", "dMd", "ddMd", "Cd", "dCd", "Kd", "dKd", "Kd_target"):
            assert data[key].shape == (k, 3, 3)
        assert data["t"].shape == (k,) and float(data["period"]) == 1.1
        assert tuple(data["joint_names"]) == JOINTS
        assert str(data["conditions"]) == "corrected" and bool(data["certified"])
        # the stored float itself (measured equal); approx's default rel 1e-6 is slack only
        assert float(data["margin_32"]) == pytest.approx(design.certificate.margin_32)
        assert float(data["floquet_radius"]) < 1.0  # stable: 1 is the boundary (measured 3.8e-5)
        # time derivatives in the file are those of the profile at that period
        t, kd, dkd = data["t"], data["Kd"], data["dKd"]
        dt = t[1] - t[0]
        fd = (kd[2:] - kd[:-2]) / (2 * dt)
        # central difference at dt = 1.1 ms: O(dt²) truncation, measured 1.2e-4 of the largest
        # K̇_d (8.6× margin); a K̇_d at another period would be off by ≥ 10 %
        assert np.abs(fd - dkd[1:-1]).max() < 1e-3 * np.abs(dkd).max()


def test_load_rebuilds_the_profile_and_redoes_the_certificate(design, tmp_path):
    path = design.save(tmp_path / "imp.npz")
    loaded = load_design(path, joint_names=JOINTS)
    phase = np.linspace(0, 1, 77)
    for name in ("M_d", "C_d", "K_d"):
        np.testing.assert_array_equal(
            getattr(loaded.profile, name)(phase), getattr(design.profile, name)(phase)
        )
    assert loaded.certified and loaded.alpha == design.alpha
    # redone from the same arrays: measured equal; approx's default rel 1e-6 is slack only
    assert loaded.certificate.margin_33 == pytest.approx(design.certificate.margin_33)
    with pytest.raises(UncertifiedImpedance, match="designed for joints"):
        load_design(path, joint_names=("a", "b", "c"))


def test_a_profile_is_recertified_at_the_run_period(design, tmp_path):
    path = design.save(tmp_path / "imp.npz")
    slower = load_design(path, period=1.3)
    assert slower.certified and slower.period == 1.3
    # a much faster gait scales K̇ by 1/T: the same phase profile fails there
    fast = design.recertify(0.25)
    assert not fast.certified
    with pytest.raises(UncertifiedImpedance, match="not certified at the gait period"):
        load_design(path, period=0.25)


def test_nothing_uncertified_or_inconsistent_is_accepted(design, tmp_path):
    out = tmp_path / "fast.npz"
    with pytest.raises(UncertifiedImpedance):
        design.recertify(0.25).save(out)
    assert not out.exists() and list(tmp_path.iterdir()) == []
    path = design.save(tmp_path / "imp.npz")
    arrays = dict(np.load(path))
    arrays["Kd"] = arrays["Kd"] * 1.01
    np.savez(tmp_path / "tampered.npz", **arrays)
    with pytest.raises(ImpedanceError, match="inconsistent"):
        ImpedanceDesign.load(tmp_path / "tampered.npz")
    with pytest.raises(ImpedanceError, match="does not exist"):
        load_design(tmp_path / "missing.npz")


def test_default_design_is_cached_and_certified(tmp_path, monkeypatch):
    monkeypatch.setenv("EXOPIN_CACHE_DIR", str(tmp_path))
    first = default_design(JOINTS, 1.1)
    files = list(tmp_path.glob("impedance-default-*.npz"))
    assert first.certified and len(files) == 1
    again = default_design(JOINTS, 1.1)
    np.testing.assert_array_equal(again.profile.K_d.coefficients, first.profile.K_d.coefficients)
    assert again.certified
    # a damaged cache file is designed again, never trusted
    files[0].write_bytes(b"not a npz")
    assert default_design(JOINTS, 1.1).certified
    # stance-stiff, swing-compliant: the default K_d drops in swing at every joint
    k = first.profile.K_d([0.3, 0.7])
    assert np.all(np.diagonal(k[0]) > np.diagonal(k[1]))
    # ASTSM's fixed impedance is the cycle mean of the variable one
    mean = first.profile.cycle_mean()
    # default rtol 1e-7: a constant profile evaluated, measured 5.7e-14 off on values ~300
    np.testing.assert_allclose(mean.K_d([0.0])[0], first.profile.K_d.mean())
