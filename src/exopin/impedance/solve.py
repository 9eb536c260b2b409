"""One solve of the design SDP at a fixed α, and its self-checking result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from exopin.errors import ConfigError
from exopin.impedance.conditions import CONDITIONS, condition_margins
from exopin.impedance.design import DesignProblem
from exopin.impedance.profiles import ImpedanceProfile

#: cvxpy's statuses of a solved problem (``cvxpy.OPTIMAL``, ``cvxpy.OPTIMAL_INACCURATE``).
_FEASIBLE = ("optimal", "optimal_inaccurate")


@dataclass
class DesignSolution:
    """One solve of the design problem at a fixed α.

    Attributes:
        alpha: α [1/s].
        status: the cvxpy status (``"optimal"``, ``"infeasible"``, ... or ``"solver_error"``).
        objective: the optimal value (inf when not solved).
        profile: the designed profile (None when not solved).
        solve_s: the solver's own time [s].
        residuals: per condition key, max over the design grid of (required design margin −
            achieved margin), computed from the profile, not from the solver: ≤ 0 when the LMIs
            hold; positive values are violations.
    """

    alpha: float
    status: str
    objective: float
    profile: ImpedanceProfile | None
    solve_s: float
    residuals: dict[str, float] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """True when the solver returned a solution."""
        return self.status in _FEASIBLE and self.profile is not None

    def is_optimal(self, tol: float = 1e-6) -> bool:
        """True when solved and no grid LMI is violated by more than ``tol`` (relative)."""
        return self.feasible and all(r <= tol for r in self.residuals.values())


def solve_design(problem: DesignProblem, alpha: float) -> DesignSolution:
    """Solve the design problem at a fixed α [1/s] (only a solve: the problem compiles once)."""
    import cvxpy as cp

    if not (np.isfinite(alpha) and alpha > 0.0):
        raise ConfigError(f"alpha must be a positive number [1/s], got {alpha}")
    problem.compile()
    problem.alpha.value, problem.alpha2.value = float(alpha), float(alpha) ** 2
    try:
        problem.problem.solve(solver=problem.solver, enforce_dpp=True, canon_backend="SCIPY")
    except cp.error.SolverError:
        return DesignSolution(float(alpha), "solver_error", np.inf, None, 0.0)
    stats = problem.problem.solver_stats
    solve_s = float(stats.solve_time or 0.0)
    status = problem.problem.status
    if status not in _FEASIBLE:
        return DesignSolution(float(alpha), status, np.inf, None, solve_s)
    profile = problem.profile()
    samples = profile.evaluate_phase(problem.phase, problem.period)
    achieved = condition_margins(samples, float(alpha), problem.conditions)
    residuals = {}
    for cond in CONDITIONS[problem.conditions]:
        need = problem.margin_parameters[cond.margin].value
        residuals[cond.key] = float((need - achieved[cond.key].min()) / need)
    return DesignSolution(
        float(alpha), status, float(problem.problem.value), profile, solve_s, residuals
    )
