"""Experiment: profiles that the paper's conditions accept and the corrected ones reject.

Are any of them actually unstable? The Floquet test answers exactly. Random periodic impedance
profiles (log-normal spline coefficients around clinical magnitudes, seeded) are classified by
whether *some* α on a grid satisfies (32)–(33) ("paper") and (32')–(33')–(μ) ("corrected"),
strictly, on a dense grid; each gets its Floquet radius. Then, from the paper-only profiles with
the largest radius (then those both sets accept), a seeded hill climb perturbs the coefficients
to raise the Floquet radius while the paper's conditions keep accepting the profile: a radius
≥ 1 would be a profile that the printed Theorem 2 declares stable and that is not.

A sanity check rides along: a profile that the corrected conditions accept must have a Floquet
radius < 1 (they are a proof); a violation would be a bug in exopin.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from exopin.impedance.certificate import floquet_radius
from exopin.impedance.conditions import CONDITIONS, coefficient_matrices
from exopin.impedance.profiles import ImpedanceProfile, ImpedanceSamples, PeriodicMatrixProfile

_BASE = {"M_d": (0.5, 3.0), "C_d": (2.0, 60.0), "K_d": (20.0, 600.0)}


def random_log_coefficients(rng: np.random.Generator, n: int, n_basis: int) -> np.ndarray:
    """Log-coefficients (3, m, n) of a random diagonal profile: log base + amplitude · N(0, 1).

    Half of the draws vary all three profiles (amplitudes U(0, 1.5)); the other half vary mostly
    M_d (amplitude U(0.5, 2.5), C_d and K_d U(0, 0.5)), because the two condition sets differ
    only through Ṁ_d (docs/method/impedance.md#comparing-the-two-sets): where Ṁ_d ⪯ 0 the
    paper's set is the weaker one.
    """
    out = np.empty((3, n_basis, n))
    vary_mass = rng.random() < 0.5
    for i, (lo, hi) in enumerate(_BASE.values()):
        base = rng.uniform(np.log(lo), np.log(hi), size=n)
        if vary_mass:
            amp = rng.uniform(0.5, 2.5, size=n) if i == 0 else rng.uniform(0.0, 0.5, size=n)
        else:
            amp = rng.uniform(0.0, 1.5, size=n)
        out[i] = base + amp * rng.standard_normal((n_basis, n))
    return out


def profile_from_log(log_coef: np.ndarray) -> ImpedanceProfile:
    """The diagonal profile whose coefficients are exp(log_coef), (3, m, n)."""
    n = log_coef.shape[2]
    mats = [
        PeriodicMatrixProfile(np.exp(c)[:, :, None] * np.eye(n), name)
        for c, name in zip(log_coef, _BASE, strict=True)
    ]
    return ImpedanceProfile(*mats, tuple(f"joint{i}" for i in range(n)))


def accepting_alphas(samples: ImpedanceSamples, conditions: str, alphas: np.ndarray) -> np.ndarray:
    """Boolean (len(alphas),): every condition of the set holds strictly at every sample."""
    ok = np.ones(len(alphas), dtype=bool)
    a = alphas[:, None, None, None]
    for cond in CONDITIONS[conditions]:
        a0, a1, a2 = coefficient_matrices(samples, cond)
        eig = np.linalg.eigvalsh(a0[None] + a * a1[None] + a**2 * a2[None])  # (α, k, n)
        if cond.sense == "nsd":
            ok &= eig[..., -1].max(axis=1) < 0.0
        else:
            ok &= eig[..., 0].min(axis=1) > 0.0
    return ok


def classify(
    log_coef: np.ndarray, period: float, alphas: np.ndarray, n_points: int, steps: int
) -> tuple[bool, bool, float]:
    """(paper accepts, corrected accepts, Floquet radius) of one profile."""
    profile = profile_from_log(log_coef)
    samples = profile.evaluate_phase(np.arange(n_points) / n_points, period)
    paper = bool(accepting_alphas(samples, "paper", alphas).any())
    corrected = bool(accepting_alphas(samples, "corrected", alphas).any())
    return paper, corrected, floquet_radius(profile, period, steps)


def run_experiment(
    seed: int = 0,
    samples: int = 2000,
    n: int = 1,
    n_basis: int = 8,
    period: float = 1.1,
    climb_starts: int = 5,
    climb_steps: int = 150,
    n_points: int = 400,
    steps: int = 800,
    progress: Callable[[], None] | None = None,
) -> dict:
    """Run the experiment; return counts, Floquet radii and the hill-climb result.

    Args:
        seed: seed of the numpy Generator (the whole run is reproducible from it).
        samples: random profiles.
        n: joints per profile (diagonal profiles).
        n_basis: spline coefficients per profile.
        period: gait period T [s].
        climb_starts: paper-only profiles the hill climb starts from.
        climb_steps: hill-climb steps from each.
        n_points: dense-grid points of the condition checks.
        steps: RK4 steps of the Floquet test.
        progress: called after each profile is classified (``samples`` random ones, then up to
            ``climb_starts × climb_steps`` hill-climb trials), for a progress bar.
    """
    rng = np.random.default_rng(seed)
    alphas = np.logspace(-2, 2, 41)
    cats = {"both": [], "paper_only": [], "corrected_only": [], "neither": []}
    logs = []
    for _ in range(samples):
        log_coef = random_log_coefficients(rng, n, n_basis)
        paper, corrected, radius = classify(log_coef, period, alphas, n_points, steps)
        key = (
            ("both" if corrected else "paper_only")
            if paper
            else ("corrected_only" if corrected else "neither")
        )
        cats[key].append(radius)
        logs.append((key, radius, log_coef))
        if progress is not None:
            progress()
    result: dict = {"seed": seed, "samples": samples, "n": n, "period": period}
    for key, radii in cats.items():
        r = np.array(radii)
        result[key] = {
            "count": len(r),
            "max_radius": float(r.max()) if len(r) else float("nan"),
            "unstable": int(np.sum(r >= 1.0)),
        }
    accepted = [x for x in logs if x[0] in ("paper_only", "both")]
    starts = sorted(accepted, key=lambda x: (x[0] != "paper_only", -x[1]))[:climb_starts]
    best_radius, best_corrected = float("nan"), None
    for _, radius, log_coef in starts:
        current, current_r, current_c = log_coef, radius, False
        for _ in range(climb_steps):
            trial = current + 0.15 * rng.standard_normal(current.shape)
            paper, corrected, r = classify(trial, period, alphas, n_points, steps)
            if progress is not None:
                progress()
            if paper and r > current_r:
                current, current_r, current_c = trial, r, corrected
        if not current_r <= best_radius:  # also true for the first (nan)
            best_radius, best_corrected = current_r, current_c
    result["climb"] = {
        "starts": len(starts),
        "steps": climb_steps,
        "max_radius": best_radius,
        "corrected_accepts_it": best_corrected,
    }
    return result


def format_experiment(result: dict) -> str:
    """The result of :func:`run_experiment` as text."""
    lines = [
        f"seed {result['seed']}, {result['samples']} random {result['n']}-joint profiles, "
        f"T = {result['period']} s; accepted = some α in [0.01, 100] 1/s satisfies the set strictly"
    ]
    for key in ("both", "paper_only", "corrected_only", "neither"):
        r = result[key]
        lines.append(
            f"  {key:>15}: {r['count']:5d} profiles, max Floquet radius {r['max_radius']:.4g}, "
            f"unstable {r['unstable']}"
        )
    c = result["climb"]
    lines.append(
        f"  hill climb on paper-accepted profiles ({c['starts']} starts × {c['steps']} steps): "
        f"largest Floquet radius {c['max_radius']:.4g} (corrected set "
        + ("accepts" if c["corrected_accepts_it"] else "rejects")
        + " that profile)"
        + (" — UNSTABLE yet accepted by (32)–(33)" if c["max_radius"] >= 1.0 else "")
    )
    return "\n".join(lines)


#: The README's table of the experiment, in the --gallery folder.
GALLERY_NAME = "impedance_experiment.md"
#: The rows of the table: the result's key and its label.
CATEGORIES = (
    ("both", "both sets"),
    ("paper_only", "the paper's only"),
    ("corrected_only", "the corrected only"),
    ("neither", "neither"),
)


def experiment_markdown(result: dict) -> str:
    """The README's table: the profiles each condition set accepts, and their Floquet radii.

    ``exopin conditions --gallery DIR`` writes it to ``DIR/impedance_experiment.md``.
    """
    lines = [
        f"Written by `scripts/impedance_experiment.py --gallery` ({result['samples']} random "
        f"{result['n']}-joint profiles, "
        f"seed {result['seed']}, T = {result['period']:g} s; accepted = some α in [0.01, 100] "
        "1/s satisfies the set strictly): do not edit.",
        "",
        "| accepted by | profiles | largest Floquet radius | unstable |",
        "|---|---:|---:|---:|",
    ]
    for key, label in CATEGORIES:
        r = result[key]
        lines.append(f"| {label} | {r['count']} | {r['max_radius']:.3g} | {r['unstable']} |")
    count = {key: result[key]["count"] for key, _ in CATEGORIES}
    neither = result["neither"]
    c = result["climb"]
    lines += [
        "",
        f"The paper's set accepts {count['both'] + count['paper_only']} profiles, the corrected "
        f"set {count['both'] + count['corrected_only']}; "
        f"{neither['count'] - neither['unstable']} stable profiles are rejected by both. A hill "
        f"climb ({c['starts']} starts × {c['steps']} steps) that pushed the Floquet radius up "
        f"while keeping the paper's conditions satisfied reached {c['max_radius']:.2g} (the "
        "corrected set " + ("accepts" if c["corrected_accepts_it"] else "rejects") + " that "
        "profile).",
    ]
    return "\n".join(lines) + "\n"
