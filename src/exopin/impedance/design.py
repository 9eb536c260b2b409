"""The Theorem-2 design as a semidefinite program: build once, then solve for each α.

See docs/method/certificate.md#the-design-sdp.

This module builds the problem; :mod:`.solve` solves it at a given α, :mod:`.search` searches α.

Decision variables: the spline coefficients X_j of M_d, C_d, K_d (:mod:`.profiles`). On a design
grid of N phases φ_i = i/N the profile values and their time derivatives are linear maps of the
coefficients, (B_ν/T^ν) X with B_ν the basis matrix (N, m) of the ν-th phase derivative, so for a
fixed α every condition of :data:`~exopin.impedance.conditions.CONDITIONS` is an LMI in the
coefficients. The problem::

    minimise   Σ_X w_X/s_X² · (1/m) Σ_j ‖X_j − X*_j‖_F²    (X*_j: least-squares fit of the target)
    subject to (32'), (33') ⪯ −f·ε I and (μ) ⪰ f·μ_min I on the grid   (or (32), (33): "paper")
               lo_X I ⪯ X_j ⪯ hi_X I for every coefficient                (bounds)
               (1 − tol_X) X*_j ⪯ X_j ⪯ (1 + tol_X) X*_j for every j      (tolerance band)

with s_X the RMS Frobenius norm of the target and f the design factor (default 2): the grid only
samples the cycle, so the design asks for twice the margins that the dense certificate requires.
Bounds and band are imposed on the coefficients, so by the convex-hull property of the B-spline
basis they hold at every phase: lo I ⪯ X(φ) ⪯ hi I and (1 − tol) X̂*(φ) ⪯ X(φ) ⪯ (1 + tol) X̂*(φ)
around the spline fit X̂* of the target (and they cost m, not N, small cones). A bound that the
band already implies ((1 − tol) λ_min(X*_j) ≥ lo, or (1 + tol) λ_max(X*_j) ≤ hi for every j) is
left out: the same feasible set with fewer cones, which is most of a coupled design's solve time.
A compliance goal (:mod:`.compliance`) replaces the objective and the band of C_d and K_d.

α multiplies the variables, so it is searched outside the SDP; α and α² are cvxpy Parameters (as
are the margins), the problem is DPP, compiles once, and each α costs one Clarabel solve. The LMIs
of all grid points are stacked: one batched PSD constraint of shape (N, n, n) per condition, built
from matrix products, not a Python loop of small constraints.

**Uncoupled joints.** When every target is diagonal (targets given per joint), the problem is
invariant under X ↦ DXD for every sign matrix D = diag(±1) (congruence keeps the LMIs, the bounds,
the band and the Frobenius distance), and its objective is strictly convex, so its unique optimum
is diagonal. ``structure="auto"`` then restricts the variables to diagonals: each LMI becomes n
scalar inequalities per grid point, the same optimum at a fraction of the cost (the 1×1 blocks of
the LMI). ``structure="full"`` keeps full symmetric matrices (coupled targets).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from exopin.errors import ConfigError, ImpedanceError, SolverError
from exopin.impedance.compliance import ComplianceGoal, span_maxima
from exopin.impedance.conditions import CONDITIONS, Margins, check_conditions
from exopin.impedance.everywhere import bernstein_rows, span_nodes
from exopin.impedance.profiles import (
    ImpedanceProfile,
    PeriodicMatrixProfile,
    bspline_basis,
    coefficient_phase,
)
from exopin.impedance.stacking import Lift
from exopin.impedance.targets import PROFILE_NAMES, ImpedanceTargets

if TYPE_CHECKING:  # cvxpy is imported where a problem is built: a run never needs it
    import cvxpy as cp

#: Solvers that cvxpy can use for this SDP.
SDP_SOLVERS = ("CLARABEL", "SCS", "MOSEK", "CVXOPT", "COPT", "SDPA")


def check_solver(solver: str) -> str:
    """Return the cvxpy name of an installed SDP solver, or raise SolverError."""
    import cvxpy as cp

    name = str(solver).upper()
    installed = [s for s in SDP_SOLVERS if s in cp.installed_solvers()]
    if name not in installed:
        raise SolverError(
            f"solver {solver!r} cannot solve the impedance SDP here; installed SDP solvers: "
            + ", ".join(installed)
        )
    return name


def _check_fit(fit: np.ndarray, name: str, n_basis: int) -> None:
    """Refuse a target whose spline fit has a non-positive-definite coefficient (band undefined)."""
    eig = np.linalg.eigvalsh(fit)[:, 0]
    if np.any(eig <= 0.0):
        j = int(np.argmin(eig))
        raise ImpedanceError(
            f"target {name} changes too sharply for {n_basis} spline knots: its least-squares fit "
            f"is not positive definite near phase {coefficient_phase(j, n_basis):.3f}; smooth the "
            "target there or raise knots"
        )


@dataclass
class DesignProblem:
    """The built (and, after :meth:`compile`, compiled) design SDP; inspect it freely.

    Attributes:
        problem: the cvxpy problem.
        variables: coefficient variables per profile, shape (m, n) diagonal or (m, p) full.
        alpha, alpha2: the Parameters α [1/s] and α² [1/s²].
        margin_parameters: Parameters of the design margins (``eps_32``, ``eps_33``, ``mu_min``).
        constraints: the cvxpy constraints by name (``"32"``, ``"33"``, ``"mu"``, ``"bounds"``,
            ``"band"``).
        targets, period, grid, n_basis, conditions, margins, design_factor, structure, solver:
            the inputs (``margins`` are those the certificate requires).
        phase: the design grid φ_i = i/N.
        target_coefficients: least-squares spline fit of each target, (m, n, n).
        slacks: the slack variables of an elastic problem, by condition key.
        constraint_form: ``"bernstein"`` (the conditions on every span's Bernstein coefficients:
            for every instant) or ``"grid"`` (at the grid phases).
        goal: the patient-centred objective (:mod:`.compliance`), or None (fit the targets).
        build_s, compile_s: wall times [s].
    """

    problem: cp.Problem
    variables: dict[str, cp.Variable]
    alpha: cp.Parameter
    alpha2: cp.Parameter
    margin_parameters: dict[str, cp.Parameter]
    constraints: dict[str, list[cp.Constraint]]
    targets: ImpedanceTargets
    period: float
    grid: int
    n_basis: int
    conditions: str
    margins: Margins
    design_factor: float
    structure: str
    solver: str
    phase: np.ndarray
    target_coefficients: dict[str, np.ndarray]
    lift: Lift = field(repr=False)
    slacks: dict[str, cp.Variable] = field(default_factory=dict)
    constraint_form: str = "grid"
    goal: ComplianceGoal | None = None
    build_s: float = 0.0
    compile_s: float | None = None

    def set_design_factor(self, factor: float) -> None:
        """Set the margin Parameters to ``factor`` times the certificate margins."""
        self.design_factor = float(factor)
        for name, param in self.margin_parameters.items():
            param.value = getattr(self.margins, name) * factor

    def compile(self) -> float:
        """Compile the problem for the solver (once); return the compile time [s]."""
        if self.compile_s is None:
            if self.alpha.value is None:
                self.alpha.value, self.alpha2.value = 1.0, 1.0
            start = time.perf_counter()
            self.problem.get_problem_data(self.solver, enforce_dpp=True, canon_backend="SCIPY")
            self.compile_s = time.perf_counter() - start
        return self.compile_s

    def profile(self) -> ImpedanceProfile:
        """The profile of the current variable values."""
        mats = {}
        for name in PROFILE_NAMES:
            value = self.variables[name].value
            mats[name] = PeriodicMatrixProfile(self.lift.to_matrices(np.asarray(value)), name)
        return ImpedanceProfile(mats["M_d"], mats["C_d"], mats["K_d"], self.targets.joint_names)

    def target_profile(self) -> ImpedanceProfile:
        """The least-squares spline fit of the targets (what the objective pulls towards)."""
        mats = {
            name: PeriodicMatrixProfile(self.target_coefficients[name], name)
            for name in PROFILE_NAMES
        }
        return ImpedanceProfile(mats["M_d"], mats["C_d"], mats["K_d"], self.targets.joint_names)


def check_design_settings(
    targets: ImpedanceTargets,
    period: float,
    grid: int,
    conditions: str = "corrected",
    *,
    n_basis: int = 20,
    design_factor: float = 2.0,
    structure: str = "auto",
    solver: str = "CLARABEL",
) -> tuple[str, str]:
    """Check the settings of :func:`build_design_problem` (``exopin design`` does it first).

    Returns:
        The cvxpy name of the solver and the structure (``"auto"`` resolved).

    Raises:
        ConfigError: a setting out of range (the grid shorter than twice the knots, ...).
        SolverError: the solver is not an installed SDP solver.
    """
    check_conditions(conditions)
    solver = check_solver(solver)
    if not (np.isfinite(period) and period > 0):
        raise ConfigError(f"period must be a positive number of seconds, got {period}")
    if int(grid) != grid or grid < 2 * n_basis:
        raise ConfigError(
            f"grid must be an integer of at least 2 × knots = {2 * n_basis}, got {grid}"
        )
    if not design_factor >= 1.0:
        raise ConfigError(f"design_factor must be >= 1, got {design_factor}")
    if structure == "auto":
        structure = "diagonal" if targets.is_diagonal else "full"
    if structure not in ("diagonal", "full"):
        raise ConfigError(f"structure must be 'auto', 'diagonal' or 'full', got {structure!r}")
    if structure == "diagonal" and not targets.is_diagonal:
        raise ConfigError("structure 'diagonal' needs diagonal targets; use 'full' or 'auto'")
    return solver, structure


def build_design_problem(
    targets: ImpedanceTargets,
    period: float,
    grid: int = 200,
    conditions: str = "corrected",
    margins: Margins | None = None,
    *,
    n_basis: int = 20,
    design_factor: float = 2.0,
    structure: str = "auto",
    solver: str = "CLARABEL",
    elastic: bool = False,
    constraints: str = "bernstein",
    goal: ComplianceGoal | None = None,
) -> DesignProblem:
    """Build the design SDP for given targets and gait period (not solved, not compiled).

    Args:
        targets: target schedules, bounds, tolerances and weights.
        period: gait period T [s] the design is made for.
        grid: number N of design-grid phases.
        conditions: ``"corrected"`` (default) or ``"paper"``.
        margins: margins the certificate requires (default :class:`Margins`).
        n_basis: spline coefficients m per profile (``knots``).
        design_factor: the grid constraints ask for this multiple of the margins (≥ 1).
        structure: ``"auto"`` (diagonal when every target is), ``"diagonal"`` or ``"full"``.
        solver: cvxpy solver name (an installed SDP solver).
        elastic: build the phase-I problem used to explain infeasibility instead: every
            condition gets a slack s_i ≥ 0 per grid point (⪯ (−ε + s_i) I) and the objective is
            the total slack (normalised by the margins). Feasible whenever the bounds and the
            tolerance band leave room; the slacks say which condition binds where
            (:mod:`.diagnosis`).
        constraints: where the conditions are imposed: ``"bernstein"`` (default) on the four
            Bernstein coefficient matrices of every knot span, which makes them hold at every
            instant (:mod:`.everywhere`); ``"grid"`` at the N grid phases only. An elastic
            problem always uses the grid (its slacks say where a condition binds).
        goal: minimise the swing's stiffness and damping under a deviation bound instead of
            fitting the targets (:mod:`.compliance`; diagonal targets only). None: fit them.

    Returns:
        The :class:`DesignProblem`.
    """
    import cvxpy as cp

    start = time.perf_counter()
    solver, structure = check_design_settings(
        targets, period, grid, conditions, n_basis=n_basis, design_factor=design_factor,
        structure=structure, solver=solver,
    )  # fmt: skip
    margins = Margins() if margins is None else margins
    grid, n = int(grid), targets.n
    if goal is not None and structure != "diagonal":
        raise ConfigError(
            "the compliant objective needs per-joint (diagonal) targets: with coupled K_d the "
            "per-joint deviation bound is not linear in K_d; give the targets per joint"
        )
    if goal is not None and goal.n != n:
        raise ConfigError(f"the compliance goal has {goal.n} joints, the targets {n}")
    lift = Lift(n, structure)
    phase = np.arange(grid) / grid
    basis = [bspline_basis(n_basis, phase, nu) / period**nu for nu in range(3)]
    wanted = targets.sample(phase)

    variables = {name: cp.Variable((n_basis, lift.width), name=name) for name in PROFILE_NAMES}
    alpha = cp.Parameter(nonneg=True, name="alpha")
    alpha2 = cp.Parameter(nonneg=True, name="alpha2")
    margin_params = {k: cp.Parameter(nonneg=True, name=k) for k in ("eps_32", "eps_33", "mu_min")}

    if constraints not in ("bernstein", "grid"):
        raise ConfigError(f"constraints must be 'bernstein' or 'grid', got {constraints!r}")
    if constraints == "bernstein" and not elastic:
        # The conditions' Bernstein coefficients, span by span. A span's last coefficient is its
        # value at the right knot, the next span's first one: each is imposed once (3 per span).
        rows = bernstein_rows(n_basis)[np.arange(4 * n_basis) % 4 != 3]
        where = [rows @ bspline_basis(n_basis, span_nodes(n_basis), nu) / period**nu
                 for nu in range(3)]  # fmt: skip
    else:
        constraints, where = "grid", basis
    values: dict[tuple[str, int], cp.Expression] = {}

    def value(profile: str, order: int) -> cp.Expression:
        key = (profile, order)
        if key not in values:
            values[key] = lift.expr(where[order], variables[profile + "_d"])
        return values[key]

    eye_grid = lift.identity(where[0].shape[0])
    slacks: dict[str, cp.Variable] = {}

    def slack(key: str, like: np.ndarray) -> cp.Expression | float:
        # s_i times the stacked matrices ``like`` (zero unless elastic)
        if not elastic:
            return 0.0
        k = like.shape[0]
        slacks[key] = cp.Variable(k, nonneg=True, name=f"slack_{key}")
        return cp.multiply(cp.reshape(slacks[key], (k, 1), order="C"), like)

    cons: dict[str, list[cp.Constraint]] = {}
    for cond in CONDITIONS[conditions]:
        parts: list[cp.Expression | float] = [0.0, 0.0, 0.0]
        for term in cond.terms:
            parts[term.power] = parts[term.power] + term.coeff * value(term.profile, term.order)
        expr = parts[0] + alpha * parts[1] + alpha2 * parts[2]
        eps = margin_params[cond.margin] * eye_grid - slack(cond.key, eye_grid)
        cons[cond.key] = [lift.psd(-(expr + eps)) if cond.sense == "nsd" else lift.psd(expr - eps)]

    cons["bounds"], cons["band"] = [], []
    eye_coef = lift.identity(n_basis)
    target_coef, objective, fits = {}, 0.0, {}
    for name in PROFILE_NAMES:
        var = variables[name]
        coef_expr = lift.expr(np.eye(n_basis), var)
        lo, hi = targets.bounds[name]
        fit = PeriodicMatrixProfile.fit(phase, wanted[name], n_basis, name).coefficients
        target_coef[name] = fit
        tol = targets.tolerance[name]
        banded = np.isfinite(tol) and (goal is None or name == "M_d")
        # A bound the band already implies is left out (the same feasible set, fewer cones).
        eig = np.linalg.eigvalsh(fit) if banded else None
        if not (banded and tol < 1.0 and (1.0 - tol) * eig[:, 0].min() >= lo):
            cons["bounds"].append(lift.psd(coef_expr - lo * eye_coef))
        if not (banded and (1.0 + tol) * eig[:, -1].max() <= hi):
            cons["bounds"].append(lift.psd(hi * eye_coef - coef_expr))
        if banded:  # (a compliance goal's floors replace the band of C_d and K_d)
            _check_fit(fit, name, n_basis)
            star = lift.layout(fit)
            cons["band"].append(lift.psd((1.0 + tol) * star - coef_expr))
            if tol < 1.0:
                cons["band"].append(lift.psd(coef_expr - (1.0 - tol) * star))
        scale2 = np.mean(np.sum(wanted[name] ** 2, axis=(1, 2)))
        weight = targets.weights[name] / (scale2 * n_basis)
        fits[name] = weight * cp.sum_squares(var - lift.to_coords(fit))
        objective = objective + fits[name]

    if goal is not None:
        measure, cons["compliance"] = _compliance(goal, targets, variables, target_coef, lift)
        objective = measure + fits["M_d"] + goal.regularisation * (fits["C_d"] + fits["K_d"])
    if elastic:
        objective = 0.0
        for cond in CONDITIONS[conditions]:
            objective = objective + cp.sum(slacks[cond.key]) / getattr(margins, cond.margin)
    all_cons = [c for group in cons.values() for c in group]
    problem = cp.Problem(cp.Minimize(objective), all_cons)
    design = DesignProblem(
        problem=problem,
        variables=variables,
        alpha=alpha,
        alpha2=alpha2,
        margin_parameters=margin_params,
        constraints=cons,
        targets=targets,
        period=float(period),
        grid=grid,
        n_basis=n_basis,
        conditions=conditions,
        margins=margins,
        design_factor=design_factor,
        structure=structure,
        solver=solver,
        phase=phase,
        target_coefficients=target_coef,
        lift=lift,
        slacks=slacks,
        constraint_form=constraints,
        goal=goal,
    )
    design.set_design_factor(design_factor)
    design.build_s = time.perf_counter() - start
    return design


def _compliance(goal, targets, variables, target_coef, lift):
    """The compliance measure and the floors of :mod:`.compliance` (diagonal structure)."""
    import cvxpy as cp

    m = variables["K_d"].shape[0]
    fine = np.arange(16 * m) / (16 * m)
    on_bernstein = bernstein_rows(m) @ bspline_basis(m, span_nodes(m), 0)  # (4m, m)
    stance = goal.span_stance(m)[:, None]
    sampled = targets.sample(fine)
    floors, cons = {}, []
    for name in ("K_d", "C_d"):
        diagonal = np.einsum("kii->ki", sampled[name])
        floors[name] = np.where(stance, goal.stance_fraction * -span_maxima(fine, -diagonal, m), 0)
        if name == "K_d":
            floors[name] = np.maximum(
                floors[name], span_maxima(goal.phase, goal.stiffness_floor(), m)
            )
        cons.append(on_bernstein @ variables[name] >= np.repeat(floors[name], 4, axis=0))
        tol = targets.tolerance[name]
        if np.isfinite(tol) and np.any(stance):  # stance keeps the band's upper side
            cap = (1.0 + tol) * span_maxima(fine, diagonal, m)[stance[:, 0]]
            rows = on_bernstein.reshape(m, 4, m)[stance[:, 0]].reshape(-1, m)
            cons.append(
                rows @ variables[name]
                <= np.repeat(np.maximum(cap, floors[name][stance[:, 0]]), 4, axis=0)
            )
    swing = bspline_basis(m, fine[goal.in_swing(fine)], 0).mean(axis=0)  # (m,)
    measure = 0.0
    for name in ("K_d", "C_d"):
        scale = swing @ lift.to_coords(target_coef[name])  # the target's swing mean, (n,)
        measure = measure + cp.sum(cp.multiply(swing @ variables[name], 1.0 / scale))
    return measure / (2 * goal.n), cons
