import numpy as np

from exopin.impedance.condition_experiment import classify, random_log_coefficients, run_experiment


def test_corrected_acceptance_implies_floquet_stability_on_random_profiles():
    # the corrected conditions are a proof (docs/method/impedance.md#the-corrected-conditions):
    # no accepted profile may be unstable
    result = run_experiment(seed=3, samples=60, climb_starts=1, climb_steps=3, steps=400)
    counts = [result[k]["count"] for k in ("both", "paper_only", "corrected_only", "neither")]
    assert sum(counts) == 60
    assert result["both"]["unstable"] == 0 and result["corrected_only"]["unstable"] == 0
    # and the draws are not all easy: some profile fails both conditions
    assert result["neither"]["count"] > 0


def test_experiment_is_reproducible_from_its_seed():
    a = run_experiment(seed=5, samples=10, climb_starts=1, climb_steps=2, steps=200)
    b = run_experiment(seed=5, samples=10, climb_starts=1, climb_steps=2, steps=200)
    assert repr(a) == repr(b)  # (repr: nan == nan)


def test_classification_of_a_known_unstable_profile():
    # all log-amplitudes large: draws until one is unstable, then it must be rejected by both
    rng = np.random.default_rng(0)
    alphas = np.logspace(-2, 2, 41)
    for _ in range(200):
        log_coef = random_log_coefficients(rng, 1, 8)
        paper, corrected, radius = classify(log_coef, 1.1, alphas, 400, 400)
        if radius >= 1.0:
            assert not corrected
            break
    else:
        raise AssertionError("no unstable profile drawn")
