"""Tests of the disturbance and sensor-noise models (docs/method/plant.md#disturbance)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exopin.errors import ConfigError
from exopin.simulation.disturbances import DEFAULT_ENCODER_CPR, Disturbance, SensorNoise

GRID = np.arange(20000) * 1e-3  # 20 s at 1 kHz


def test_disturbance_respects_its_bound():
    bound = np.array([3.0, 5.0, 3.0])
    for seed in range(5):
        tau_d = Disturbance(bound, rng=np.random.default_rng(seed)).sample(GRID)
        assert tau_d.shape == (GRID.size, 3)
        # the bound itself, 1e-12 N·m of rounding slack (measured ≥ 0.77 N·m inside it)
        assert np.all(np.abs(tau_d) <= bound + 1e-12)
        # ... and it is not trivially inside it (measured peaks ≥ 0.70 of the bound).
        assert np.all(np.max(np.abs(tau_d), axis=0) > 0.3 * bound)


def test_disturbance_noise_alone_is_bounded_and_band_limited():
    dist = Disturbance([1.0], rng=np.random.default_rng(3), noise_fraction=1.0, noise_cutoff_hz=5.0)
    noise = dist.sample(GRID)[:, 0]
    assert np.max(np.abs(noise)) <= 1.0  # the bound itself (measured peak 0.26)
    # A first-order low-pass at 5 Hz: little power left well above the cutoff. Its gain² at
    # 100 Hz is 1/(1 + 20²) = 2.5e-3 and falls beyond; measured 8.0e-4 of the low band's power.
    # White noise (no filter) would give ~1.
    spectrum = np.abs(np.fft.rfft(noise)) ** 2
    freqs = np.fft.rfftfreq(noise.size, 1e-3)
    assert spectrum[freqs > 100].mean() < 0.01 * spectrum[(freqs > 0) & (freqs < 2)].mean()


def test_disturbance_is_reproducible_and_seed_dependent():
    a = Disturbance(rng=np.random.default_rng(7)).sample(GRID)
    b = Disturbance(rng=np.random.default_rng(7)).sample(GRID)
    c = Disturbance(rng=np.random.default_rng(8)).sample(GRID)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)  # other seed, other draws: measured up to 7.1 N·m apart
    dist = Disturbance(rng=np.random.default_rng(7))
    np.testing.assert_array_equal(dist.sample(GRID), dist.sample(GRID))  # common random numbers


def test_disturbance_needs_a_uniform_grid():
    dist = Disturbance(rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match="uniform"):
        dist.sample(np.array([0.0, 1e-3, 3e-3]))
    with pytest.raises(ConfigError):
        Disturbance([-1.0], rng=np.random.default_rng(0))
    with pytest.raises(ConfigError, match="Generator"):
        Disturbance(rng=np.random.RandomState(0))


def test_sensor_noise_statistics():
    noise = SensorNoise(encoder_std=5e-5, cuff_std=0.2, rng=np.random.default_rng(0))
    k, n = 100000, 3
    for sample, std in ((noise.sample_encoder(k, n), 5e-5), (noise.sample_cuff(k, n), 0.2)):
        assert sample.shape == (k, n)
        # Sampling tolerance: the std of the sample std is σ/√(2N), of the mean σ/√N; allow 5
        # of those (measured at most 1.5 and 1.3 of them).
        np.testing.assert_allclose(sample.std(axis=0), std, rtol=5 / math.sqrt(2 * k))
        np.testing.assert_allclose(sample.mean(axis=0), 0.0, atol=5 * std / math.sqrt(k))


def test_sensor_noise_is_reproducible_and_its_streams_independent():
    a = SensorNoise(rng=np.random.default_rng(11))
    b = SensorNoise(rng=np.random.default_rng(11))
    np.testing.assert_array_equal(a.sample_encoder(1000, 3), b.sample_encoder(1000, 3))
    np.testing.assert_array_equal(a.sample_cuff(1000, 3), a.sample_cuff(1000, 3))
    other = SensorNoise(rng=np.random.default_rng(12))
    # other seed, other draws (differences of order σ ≫ np.allclose's default 1e-8 + 1e-5·|x|)
    assert not np.allclose(a.sample_encoder(1000, 3), other.sample_encoder(1000, 3))
    enc = a.sample_encoder(1000, 3) / a.encoder_std
    cuff = a.sample_cuff(1000, 3) / a.cuff_std
    # the correlation of 3000 independent pairs has std 1/√3000 = 0.018: 0.1 is 5.5 of those
    # (measured 0.008)
    assert abs(np.corrcoef(enc.ravel(), cuff.ravel())[0, 1]) < 0.1


def test_quantisation_error_is_at_most_half_a_count():
    noise = SensorNoise(rng=np.random.default_rng(0))
    count = 2 * math.pi / DEFAULT_ENCODER_CPR
    q = np.random.default_rng(1).uniform(-2.0, 2.0, (10000, 3))
    quantised = noise.quantise(q)
    # half a count, with 1e-9 relative rounding slack (measured 0.499996 counts)
    assert np.max(np.abs(quantised - q)) <= 0.5 * count * (1 + 1e-9)
    # of 30000 errors uniform on [0, ½) count, all below 0.4 has probability 0.8^30000 ≈ 0
    assert np.max(np.abs(quantised - q)) > 0.4 * count
    # whole counts: values up to 4e4 counts round to ~1e-11 (measured 3.6e-12); a half-count
    # offset would be 0.5
    np.testing.assert_allclose(quantised / count, np.round(quantised / count), atol=1e-6)
    exact = SensorNoise(counts_per_rev=None, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(exact.quantise(q), q)


def test_sensor_noise_inputs_are_checked():
    with pytest.raises(ConfigError):
        SensorNoise(encoder_std=-1.0, rng=np.random.default_rng(0))
    with pytest.raises(ConfigError):
        SensorNoise(counts_per_rev=0, rng=np.random.default_rng(0))
