"""Why a target cannot be met: which condition binds, at which phase, and what to relax.

When the design SDP is infeasible for every α tried, the elastic (phase-I) version of the same
problem (``build_design_problem(..., elastic=True)``) is solved at those α: each condition may
miss its margin at grid point i by a slack s_i ≥ 0, and the total slack is minimised. At the α
with the least total slack, the condition with the largest normalised slack s_i/ε is the one that
binds, φ_i is where, and the eigenvector of the violated eigenvalue names the joint.
"""

from __future__ import annotations

import numpy as np

from exopin.errors import InfeasibleImpedance, SolverError
from exopin.impedance.conditions import CONDITIONS, condition_matrices
from exopin.impedance.design import DesignProblem, build_design_problem
from exopin.impedance.profiles import coefficient_phase
from exopin.impedance.targets import PROFILE_NAMES


def gait_part(phase: float) -> str:
    """``"stance"`` or ``"swing"`` for a phase (φ = 0 at heel strike, stance ≈ 0–60 %)."""
    return "stance" if phase % 1.0 < 0.6 else "swing"


def _bindings(problem: DesignProblem, elastic: DesignProblem, alpha: float) -> list[tuple]:
    """(normalised slack, condition, phase, joint, slack) of each violated condition, worst 1st."""
    slacks = {k: np.asarray(v.value) for k, v in elastic.slacks.items()}
    profile = elastic.profile()
    out = []
    for cond in CONDITIONS[problem.conditions]:
        need = getattr(problem.margins, cond.margin)
        i = int(np.argmax(slacks[cond.key]))
        miss = float(slacks[cond.key][i])
        if miss / need <= 1e-6:
            continue
        phase = float(problem.phase[i])
        samples = profile.evaluate_phase([phase], problem.period)
        mat = condition_matrices(samples, alpha, problem.conditions)[cond.key][0]
        _, v = np.linalg.eigh(mat)
        vec = v[:, -1] if cond.sense == "nsd" else v[:, 0]
        joint = problem.targets.joint_names[int(np.argmax(np.abs(vec)))]
        out.append((miss / need, cond, phase, joint, miss))
    return sorted(out, key=lambda b: -b[0])


def _band_conflict(problem: DesignProblem) -> InfeasibleImpedance:
    """The error for tolerance bands that leave no room within the bounds."""
    worst = None
    for name in PROFILE_NAMES:
        tol = problem.targets.tolerance[name]
        if not np.isfinite(tol):
            continue
        lo, hi = problem.targets.bounds[name]
        eig = np.linalg.eigvalsh(problem.target_coefficients[name])
        gap = np.maximum(lo - (1.0 + tol) * eig[:, -1], (1.0 - tol) * eig[:, 0] - hi)
        j = int(np.argmax(gap))
        if worst is None or gap[j] > worst[0]:
            worst = (gap[j], name, coefficient_phase(j, problem.n_basis))
    name, phase = (worst[1], worst[2]) if worst is not None else ("K_d", 0.0)
    exc = InfeasibleImpedance(
        f"the tolerance band of the {name} target (±{problem.targets.tolerance[name]:g}) and its "
        f"bounds leave no admissible profile, worst near phase φ = {phase:.3f} "
        f"({gait_part(phase)}): widen tolerance.{name} or bounds.{name}, or change the target"
    )
    exc.condition, exc.phase, exc.joint, exc.alpha, exc.bindings = (
        f"band {name}",
        phase,
        None,
        None,
        [],
    )
    return exc


def diagnose_infeasible(
    problem: DesignProblem, alphas: list[float], fixed: bool = False
) -> InfeasibleImpedance:
    """Build the InfeasibleImpedance error for a design that no α in ``alphas`` could solve.

    The error carries ``condition`` (its label), ``phase``, ``joint``, ``alpha`` and
    ``bindings`` (label, phase, joint of every violated condition at that α) attributes.
    """
    import cvxpy as cp

    elastic = build_design_problem(
        problem.targets, problem.period, problem.grid, problem.conditions, problem.margins,
        n_basis=problem.n_basis, design_factor=problem.design_factor,
        structure=problem.structure, solver=problem.solver, elastic=True,
    )  # fmt: skip
    results = []  # (total slack, α, bindings)
    for alpha in sorted(set(alphas)):
        elastic.alpha.value, elastic.alpha2.value = alpha, alpha**2
        try:
            elastic.problem.solve(solver=elastic.solver, enforce_dpp=True, canon_backend="SCIPY")
        except cp.error.SolverError:
            continue
        if elastic.problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            value = float(elastic.problem.value)
            results.append((value, alpha, _bindings(problem, elastic, alpha)))
    where = (
        f"α = {alphas[0]:.4g} 1/s"
        if fixed
        else (f"any α in [{min(alphas):.4g}, {max(alphas):.4g}] 1/s ({len(alphas)} values tried)")
    )
    head = f"the impedance target cannot be met under the {problem.conditions} conditions for "
    if not results:
        if elastic.problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            return _band_conflict(problem)
        raise SolverError(
            head + where + ", and the solver failed on the relaxed problem too: check the bounds "
            "and targets, or try another solver"
        )
    _, alpha, bindings = min(results, key=lambda r: r[0])
    if not bindings:  # the solver called it infeasible, yet no slack is needed
        raise SolverError(
            head + where + ": the solver reports infeasibility, but the relaxed problem needs no "
            "slack; the problem is badly scaled or at a margin's edge: try another solver or "
            "slightly smaller margins"
        )
    _, cond, phase, joint, miss = bindings[0]
    others = "".join(
        f"; {c.label} also binds at φ = {p:.3f} ({gait_part(p)}), joint {j!r}"
        for _, c, p, j, _ in bindings[1:]
    )
    sides, relax = "", [f"{cond.label}: {cond.relax}"]
    for side, pool in (("smaller", [r for r in results if r[1] < alpha][::-1]),
                       ("larger", [r for r in results if r[1] > alpha])):  # fmt: skip
        for _, a, other in pool:
            if other and (other[0][1].key, other[0][3]) != (cond.key, joint):
                _, c, p, j, _ = other[0]
                sides += (
                    f"; with a {side} α ({a:.4g} 1/s) {c.label} binds instead, at φ = {p:.3f} "
                    f"({gait_part(p)}), joint {j!r}"
                )
                if c.key != cond.key:
                    relax.append(f"{c.label}: {c.relax}")
                break
    exc = InfeasibleImpedance(
        head
        + where
        + f": {cond.label} {cond.formula} "
        + ("⪯ −ε I" if cond.sense == "nsd" else "⪰ μ_min I")
        + f" binds at phase φ = {phase:.3f} ({gait_part(phase)}), joint {joint!r}, where it misses "
        f"by {miss:.4g} even at the best α = {alpha:.4g} 1/s{others}{sides}. To relax, "
        + "; ".join(relax)
        + ("; or let exopin choose α (--alpha auto)" if fixed else "")
    )
    exc.condition, exc.phase, exc.joint, exc.alpha = cond.label, phase, joint, alpha
    exc.bindings = [(c.label, p, j) for _, c, p, j, _ in bindings]
    return exc
