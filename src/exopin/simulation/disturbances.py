"""The world around the robot: bounded disturbances and sensor noise.

See docs/method/plant.md#disturbance and docs/method/plant.md#sensing.

Every random quantity is drawn from a ``numpy.random.Generator`` passed in, and sampling is a
pure function of what the object drew at construction: calling :meth:`Disturbance.sample` or
:meth:`SensorNoise.sample_encoder` twice with the same arguments returns the same arrays, bit
for bit. This is what common random numbers need: every controller of one comparison sees the
same disturbance and the same noise.

Defaults (reasoned):

- Disturbance bound (3, 5, 3) N·m (hip abduction, hip flexion, knee): the order of the
  unmodelled friction and ripple of geared hip/knee drives (1–3 N·m) plus harness and cable
  forces; a few per cent of the hip's 90 N·m gravity load, a seventh of the knee's 21 N·m.
- Encoder: a 17-bit absolute encoder (2¹⁷ counts per revolution, one count = 4.8e-5 rad =
  0.0027°) with a 5e-5 rad (about one count) electrical/mounting jitter.
- Cuff torque sensing: 0.2 N·m standard deviation (a strain-gauge cuff sensor of about 1 N
  resolution at a 0.2 m lever arm).
"""

from __future__ import annotations

import math

import numpy as np

from exopin.errors import ConfigError

__all__ = [
    "DEFAULT_CUFF_STD",
    "DEFAULT_DISTURBANCE_BOUND",
    "DEFAULT_ENCODER_CPR",
    "DEFAULT_ENCODER_STD",
    "Disturbance",
    "SensorNoise",
]

#: Bound on |τ_d| per joint [N·m].
DEFAULT_DISTURBANCE_BOUND = (3.0, 5.0, 3.0)
#: Encoder noise standard deviation [rad].
DEFAULT_ENCODER_STD = 5e-5
#: Encoder counts per revolution (17 bit).
DEFAULT_ENCODER_CPR = 2**17
#: Cuff torque-sensor noise standard deviation [N·m].
DEFAULT_CUFF_STD = 0.2


def _check_rng(rng: object) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(
            "pass a numpy.random.Generator (e.g. numpy.random.default_rng(seed)), got "
            f"{type(rng).__name__}"
        )
    return rng


class Disturbance:
    r"""Bounded, time-varying disturbance torques τ_d [N·m] (Assumption 1 of the paper).

    Per joint j, a sum of ``n_sines`` sinusoids with random frequencies in ``freq_range`` and
    random phases, plus band-limited noise (uniform white noise on [−1, 1] through a first-order
    low-pass filter of cutoff ``noise_cutoff_hz``, which keeps it in [−1, 1]):

    .. math::

        τ_{d,j}(t) = \sum_i a_{ij} \sin(2π f_{ij} t + φ_{ij}) + b_j\, ν_j(t), \quad
        \sum_i |a_{ij}| + b_j = \bar τ_{d,j},

    so |τ_d,j(t)| ≤ τ̄_d,j (the ``bound``) at every t. The noise takes the share
    ``noise_fraction`` of the bound; the sinusoids share the rest with random weights.

    Args:
        bound: τ̄_d per joint [N·m] (default :data:`DEFAULT_DISTURBANCE_BOUND`).
        rng: the generator all parameters and the noise are drawn from.
        n_sines: sinusoids per joint.
        freq_range: (f_min, f_max) [Hz]; default 0.3–3 Hz (the gait rate and its harmonics).
        noise_fraction: share of the bound taken by the noise, in [0, 1].
        noise_cutoff_hz: the noise filter's cutoff [Hz].
    """

    def __init__(
        self,
        bound: object = DEFAULT_DISTURBANCE_BOUND,
        *,
        rng: np.random.Generator,
        n_sines: int = 3,
        freq_range: tuple[float, float] = (0.3, 3.0),
        noise_fraction: float = 0.3,
        noise_cutoff_hz: float = 5.0,
    ):
        rng = _check_rng(rng)
        bound_arr = np.atleast_1d(np.asarray(bound, dtype=float))
        if bound_arr.ndim != 1 or not np.all(np.isfinite(bound_arr)) or np.any(bound_arr < 0):
            raise ConfigError(f"disturbance bound must be >= 0 per joint, got {bound!r}")
        if n_sines < 1 or not 0.0 <= noise_fraction <= 1.0 or noise_cutoff_hz <= 0.0:
            raise ConfigError(
                "disturbance needs n_sines >= 1, 0 <= noise_fraction <= 1 and a positive "
                f"cutoff, got {n_sines}, {noise_fraction}, {noise_cutoff_hz}"
            )
        f_lo, f_hi = freq_range
        if not 0.0 < f_lo <= f_hi:
            raise ConfigError(
                f"disturbance freq_range must be 0 < f_min <= f_max, got {freq_range}"
            )
        n = bound_arr.shape[0]
        self.n = n
        self.bound = bound_arr
        self.freqs = rng.uniform(f_lo, f_hi, size=(n_sines, n))
        self.phases = rng.uniform(0.0, 2.0 * math.pi, size=(n_sines, n))
        weights = rng.dirichlet(np.ones(n_sines), size=n).T  # (n_sines, n), columns sum to 1
        self.amplitudes = (1.0 - noise_fraction) * bound_arr * weights
        self.noise_amplitude = noise_fraction * bound_arr
        self.noise_cutoff_hz = float(noise_cutoff_hz)
        self._noise_seed = int(rng.integers(0, 2**63))

    def sample(self, t_grid: np.typing.ArrayLike) -> np.ndarray:
        """τ_d on a uniform time grid [s], shape (k, n) [N·m]; the same grid gives the same array.

        Raises:
            ConfigError: a grid that is not 1-D, increasing and uniform (the noise filter needs
                a fixed step).
        """
        t = np.asarray(t_grid, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ConfigError(f"t_grid must be a 1-D array of times, got shape {t.shape}")
        sines = np.einsum(
            "ij,kij->kj",
            self.amplitudes,
            np.sin(2.0 * math.pi * self.freqs[None] * t[:, None, None] + self.phases[None]),
        )
        if t.size < 2:
            return sines
        steps = np.diff(t)
        dt = float(steps.mean())
        if dt <= 0.0 or np.max(np.abs(steps - dt)) > 1e-6 * dt:
            raise ConfigError("t_grid must be increasing with a uniform step for the disturbance")
        white = np.random.default_rng(self._noise_seed).uniform(-1.0, 1.0, size=(t.size, self.n))
        a = math.exp(-2.0 * math.pi * self.noise_cutoff_hz * dt)
        import scipy.signal  # here, not at the top: it, and scipy.stats with it, is slow to import

        noise = scipy.signal.lfilter([1.0 - a], [1.0, -a], white, axis=0)
        return sines + self.noise_amplitude * noise


class SensorNoise:
    """Encoder and cuff torque-sensor noise, each from its own random stream.

    The closed loop is expected to measure y = quantise(θ + n_enc) and τ_e,meas = τ_e + n_cuff.

    Args:
        encoder_std: encoder noise standard deviation [rad], ≥ 0.
        cuff_std: cuff torque-sensor noise standard deviation [N·m], ≥ 0.
        counts_per_rev: encoder resolution (counts per revolution), or None for no
            quantisation.
        rng: the generator the two streams' seeds are drawn from.
    """

    def __init__(
        self,
        encoder_std: float = DEFAULT_ENCODER_STD,
        cuff_std: float = DEFAULT_CUFF_STD,
        counts_per_rev: int | None = DEFAULT_ENCODER_CPR,
        *,
        rng: np.random.Generator,
    ):
        rng = _check_rng(rng)
        for name, value in (("encoder_std", encoder_std), ("cuff_std", cuff_std)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a non-negative standard deviation, got {value}")
        if counts_per_rev is not None and (
            int(counts_per_rev) != counts_per_rev or counts_per_rev < 1
        ):
            raise ConfigError(f"counts_per_rev must be a positive integer, got {counts_per_rev!r}")
        self.encoder_std = float(encoder_std)
        self.cuff_std = float(cuff_std)
        self.counts_per_rev = None if counts_per_rev is None else int(counts_per_rev)
        self.resolution = 0.0 if counts_per_rev is None else 2.0 * math.pi / float(counts_per_rev)
        self._encoder_seed, self._cuff_seed = (int(s) for s in rng.integers(0, 2**63, size=2))

    def sample_encoder(self, k: int, n: int) -> np.ndarray:
        """Encoder noise for a whole run, shape (k, n) [rad] (same arguments, same array)."""
        return np.random.default_rng(self._encoder_seed).normal(0.0, self.encoder_std, (k, n))

    def sample_cuff(self, k: int, n: int) -> np.ndarray:
        """Cuff-sensor noise for a whole run, shape (k, n) [N·m] (same arguments, same array)."""
        return np.random.default_rng(self._cuff_seed).normal(0.0, self.cuff_std, (k, n))

    def quantise(self, q: np.typing.ArrayLike) -> np.ndarray:
        """Round angles [rad] to the nearest encoder count (error ≤ half a count)."""
        q = np.asarray(q, dtype=float)
        if self.counts_per_rev is None:
            return q.copy()
        return np.round(q / self.resolution) * self.resolution
