"""Sampled scenarios: every sample of a study is a configuration that goes through ``build_world``.

A sample perturbs the base configuration's scenario within stated distributions around its
defaults. Every draw of sample i comes from its own seed sequence,

    SeedSequence(entropy=(seed, stream), spawn_key=(i,))

which is child i of ``SeedSequence((seed, stream)).spawn(N)`` for every N > i: sample i does not
depend on the number of samples, and a study can be extended without changing its first samples.
``stream`` names the purpose (:data:`STREAMS`): the robustness study, the tuning's training set and
its held-out set draw from different streams, so they never share a sample for a given seed.

The draws of one sample, in this order (per joint where the key is per joint; "base" is the value
of the base configuration; U uniform, LogU log-uniform):

===========================  =================================================================
key                          distribution
===========================  =================================================================
``scenario.seed``            an integer uniform in [0, 2³¹): the true plant (every parameter
                             scaled by 1 + δ, δ uniform in ±X, X = ``scenario.uncertainty``),
                             the disturbance's frequencies, phases and noise, and the sensor
                             noise, drawn by :func:`exopin.scenario.build_world`
``patient.amplitude_scale``  base × U(0.85, 1.15): the patient's own amplitude (default 0.8–0.9)
``patient.lag_fraction``     U(0, 0.08) of the gait cycle (0–88 ms at 1.1 s; the default 0.04
                             is the middle)
``patient.stiffness``        base × LogU(0.5, 2): K_h from loose cuffs and a relaxed patient to
                             tight cuffs and a stiff one
``patient.damping``          base × the same factor as K_h (B_h/K_h ≈ 0.03 s is kept)
``disturbance.amplitude``    base × U(0.5, 1.5): the bound of τ_d (Assumption 1)
===========================  =================================================================
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from exopin.io.config import per_joint, require

#: The independent sample streams of one seed, by purpose.
STREAMS = {"study": 0, "train": 1, "test": 2}

Value = float | int | list[float]


@dataclass(frozen=True)
class ScenarioDistribution:
    """The ranges a sample is drawn from (see the module docstring).

    Attributes:
        amplitude_scale: factor range on the patient's amplitude scale (uniform).
        lag_fraction: range of the patient's lag, a fraction of the gait cycle (uniform).
        stiffness_scale: factor range on K_h and B_h [1] (log-uniform).
        disturbance_scale: factor range on the disturbance bound (uniform).
    """

    amplitude_scale: tuple[float, float] = (0.85, 1.15)
    lag_fraction: tuple[float, float] = (0.0, 0.08)
    stiffness_scale: tuple[float, float] = (0.5, 2.0)
    disturbance_scale: tuple[float, float] = (0.5, 1.5)

    def __post_init__(self):
        for name, (low, high) in asdict(self).items():
            require(
                np.isfinite(low) and np.isfinite(high) and low <= high,
                f"sample distribution {name} = ({low}, {high}) must be a finite range low <= high",
            )
            require(low >= 0.0, f"sample distribution {name} must not be negative, got {low}")
        require(self.stiffness_scale[0] > 0.0, "sample distribution stiffness_scale must be > 0")
        require(self.lag_fraction[1] < 0.5, "sample distribution lag_fraction must stay below 0.5")

    def to_json(self) -> dict[str, list[float]]:
        """The ranges as plain lists (for hashes and ``summary.json``)."""
        return {k: [float(x) for x in v] for k, v in asdict(self).items()}


@dataclass(frozen=True)
class Sample:
    """One sampled scenario.

    Attributes:
        index: its index i in its stream.
        stream: its purpose (a key of :data:`STREAMS`).
        overrides: the dotted configuration keys it sets, per-joint values in joint order.
    """

    index: int
    stream: str
    overrides: dict[str, Value] = field(default_factory=dict)

    @property
    def scenario_seed(self) -> int:
        """The seed of the world's own draws (true plant, disturbance, sensor noise)."""
        return int(self.overrides["scenario.seed"])

    def apply(self, config: Mapping[str, Any]) -> dict[str, Any]:
        """A copy of ``config`` with this sample's values set."""
        out = copy.deepcopy(dict(config))
        for dotted, value in self.overrides.items():
            section, _, key = dotted.partition(".")
            out[section] = {**out.get(section, {}), key: copy.deepcopy(value)}
        return out


def sample_seed(seed: int, stream: str, index: int) -> np.random.SeedSequence:
    """The seed sequence of sample ``index`` of ``stream`` (child ``index`` of the stream's)."""
    require(stream in STREAMS, f"unknown sample stream {stream!r}; known: {', '.join(STREAMS)}")
    require(int(seed) >= 0, f"the study seed must be a non-negative integer, got {seed}")
    require(int(index) >= 0, f"a sample index must be non-negative, got {index}")
    return np.random.SeedSequence(entropy=(int(seed), STREAMS[stream]), spawn_key=(int(index),))


def draw_sample(
    base: Mapping[str, Any],
    joint_names: Sequence[str],
    seed: int,
    index: int,
    stream: str = "study",
    distribution: ScenarioDistribution | None = None,
) -> Sample:
    """Draw sample ``index`` of ``stream`` around the base configuration.

    Args:
        base: a validated configuration (its per-joint values are the centres).
        joint_names: the robot's active joints (per-joint values are written in this order).
        seed: the study seed (not the base's ``scenario.seed``, which the sample replaces).
        index: the sample's index i.
        stream: ``"study"``, ``"train"`` or ``"test"``.
        distribution: the ranges (default :class:`ScenarioDistribution`).
    """
    dist = ScenarioDistribution() if distribution is None else distribution
    rng = np.random.default_rng(sample_seed(seed, stream, index))
    n = len(joint_names)
    pat, disturbance = base["patient"], base["disturbance"]

    def joints(section: Mapping[str, Any], key: str, prefix: str) -> np.ndarray:
        return per_joint(section[key], joint_names, f"{prefix}.{key}")

    scenario_seed = int(rng.integers(0, 2**31))
    amplitude = joints(pat, "amplitude_scale", "patient") * rng.uniform(*dist.amplitude_scale, n)
    lag = float(rng.uniform(*dist.lag_fraction))
    log_low, log_high = np.log(dist.stiffness_scale)
    stiffness_factor = np.exp(rng.uniform(log_low, log_high, n))
    bound = joints(disturbance, "amplitude", "disturbance") * rng.uniform(
        *dist.disturbance_scale, n
    )
    overrides: dict[str, Value] = {
        "scenario.seed": scenario_seed,
        "patient.amplitude_scale": amplitude.tolist(),
        "patient.lag_fraction": lag,
        "patient.stiffness": (joints(pat, "stiffness", "patient") * stiffness_factor).tolist(),
        "patient.damping": (joints(pat, "damping", "patient") * stiffness_factor).tolist(),
        "disturbance.amplitude": bound.tolist(),
    }
    return Sample(int(index), stream, overrides)


def draw_samples(
    base: Mapping[str, Any],
    joint_names: Sequence[str],
    seed: int,
    count: int,
    stream: str = "study",
    distribution: ScenarioDistribution | None = None,
) -> list[Sample]:
    """Samples 0 … count − 1 of ``stream`` (each independent of ``count``)."""
    require(int(count) >= 1, f"the number of samples must be at least 1, got {count}")
    return [
        draw_sample(base, joint_names, seed, i, stream, distribution) for i in range(int(count))
    ]
