import cvxpy as cp
import numpy as np
import pytest

from exopin.errors import ConfigError, ImpedanceError, InfeasibleImpedance, SolverError
from exopin.impedance import (
    ImpedanceTargets,
    MatrixSchedule,
    build_design_problem,
    condition_margins,
    design_impedance,
    solve_design,
)
from exopin.impedance.targets import default_joint_schedule

JOINTS = ("hip_abduction", "hip_flexion", "knee_flexion")


def sharp_knee(rise=(0.88, 0.92)):
    """Default schedules, but the knee stiffness rises sharply in terminal swing."""

    def schedule(joint, profile):
        if joint == "knee_flexion" and profile == "K_d":
            return np.array([0.0, 0.45, 0.6, *rise]), np.array([350.0, 350, 80, 80, 350])
        return default_joint_schedule(joint, profile)

    return schedule


@pytest.fixture(scope="module")
def demanding():
    """A target that violates (33') as given, so the design must move away from it."""
    targets = ImpedanceTargets.default(JOINTS, schedule=sharp_knee())
    problem = build_design_problem(targets, 1.1, grid=100, n_basis=20)
    return problem, solve_design(problem, 14.0)


def test_solved_problem_satisfies_its_lmis_on_the_design_grid(demanding):
    problem, sol = demanding
    # no grid LMI violated by more than 1e-6 relative: 100× Clarabel's feasibility tolerance
    assert sol.feasible and sol.is_optimal(1e-6)
    s = sol.profile.evaluate_phase(problem.phase, problem.period)
    margins = condition_margins(s, 14.0, "corrected")
    f = problem.design_factor
    # (32') and (33') are active at the optimum (measured 4.9e-8 and 4.3e-7 above the margin,
    # μ 7.5× above): (1 − 1e-6) is the solver-accuracy slack of a constraint met with equality
    assert margins["32"].min() >= f * problem.margins.eps_32 * (1 - 1e-6)
    assert margins["33"].min() >= f * problem.margins.eps_33 * (1 - 1e-6)
    assert margins["mu"].min() >= f * problem.margins.mu_min * (1 - 1e-6)
    # cvxpy's own residuals of every constraint agree
    for con in problem.problem.constraints:
        # relative 1e-6, the same slack as above; measured 0
        assert np.max(con.residual) <= 1e-6 * max(1.0, np.abs(con.args[0].value).max())
    # and the target itself violates (33'), so the design had to move
    t = problem.target_profile().evaluate_phase(problem.phase, problem.period)
    assert condition_margins(t, 14.0)["33"].min() < 0.0  # measured −614: violated
    # objective measured 5.3e-5, 50× above 1e-6, which is above the solver's ~1e-8 zero
    assert sol.objective > 1e-6


def test_bounds_and_tolerance_band_hold_at_every_phase(demanding):
    problem, sol = demanding
    phase = np.linspace(0, 1, 2001)
    for name in ("M_d", "C_d", "K_d"):
        x = getattr(sol.profile, name)(phase)
        lo, hi = problem.targets.bounds[name]
        eig = np.linalg.eigvalsh(x)
        # 1e-6 (absolute, and relative to the fit below): the solver-accuracy slack of a
        # constraint met with equality. Here none is active: measured ≥ 0.55 from the bounds
        # and ≥ 0.05 of the scale inside the band, so any violation is real.
        assert eig.min() >= lo - 1e-6 and eig.max() <= hi + 1e-6
        tol = problem.targets.tolerance[name]
        fit = problem.target_profile().__getattribute__(name)(phase)
        assert np.linalg.eigvalsh((1 + tol) * fit - x).min() >= -1e-6 * np.abs(fit).max()
        assert np.linalg.eigvalsh(x - (1 - tol) * fit).min() >= -1e-6 * np.abs(fit).max()


def test_problem_is_dpp_and_vectorised():
    targets = ImpedanceTargets.default(JOINTS)
    small = build_design_problem(targets, 1.1, grid=50, n_basis=10, structure="full")
    large = build_design_problem(targets, 1.1, grid=400, n_basis=10, structure="full")
    assert small.problem.is_dcp(dpp=True)
    assert {p.name() for p in small.problem.parameters()} >= {"alpha", "alpha2"}
    # one batched constraint per condition, whatever the grid
    assert len(small.problem.constraints) == len(large.problem.constraints) <= 15
    # the conditions on the Bernstein coefficients of each of the 10 knot spans (for every
    # instant: 3 per span, the 4th being the next span's 1st), or on the 50 grid phases when
    # asked for the grid form
    assert small.constraint_form == "bernstein"
    assert small.constraints["32"][0].args[0].shape == (30, 3, 3)
    on_grid = build_design_problem(targets, 1.1, grid=50, n_basis=10, structure="full",
                                   constraints="grid")  # fmt: skip
    assert on_grid.constraints["32"][0].args[0].shape == (50, 3, 3)


def test_diagonal_restriction_gives_the_same_optimum_as_full_matrices():
    # exact by the sign-flip symmetry of the problem (design.py docstring). At α = 6 the target
    # violates the conditions, so the optimum is not the target itself (at the former α = 12
    # the target was feasible, objective 2.6e-14, and both sides returned it unchanged).
    targets = ImpedanceTargets.default(JOINTS[1:], schedule=sharp_knee((0.85, 0.95)))
    kw = dict(grid=40, n_basis=10)
    diag = solve_design(build_design_problem(targets, 1.1, structure="diagonal", **kw), 6.0)
    full = solve_design(build_design_problem(targets, 1.1, structure="full", **kw), 6.0)
    assert diag.feasible and full.feasible
    assert diag.objective > 1e-6  # measured 4.5e-3: the design had to move
    # two Clarabel solves of problems with one optimum: measured 3.8e-16 relative; 1e-5 is
    # the slack for solver accuracy (~1e-8) on another machine
    assert abs(diag.objective - full.objective) <= 1e-5 * max(diag.objective, 1e-8)
    k_full = full.profile.K_d.coefficients
    # coefficients of order 400 N·m/rad: measured 1.1e-13 apart; 1e-3 (2.5e-6 relative) is
    # still far below the 50 % band the design may move in
    np.testing.assert_allclose(k_full, diag.profile.K_d.coefficients, atol=1e-3)


def test_coupled_target_gives_a_certified_coupled_design():
    n = 2
    k = np.array([[300.0, 60.0], [60.0, 200.0]])
    targets = ImpedanceTargets(
        ("hip_flexion", "knee_flexion"),
        M_d=MatrixSchedule([0.0, 0.5], [np.eye(n), 0.7 * np.eye(n)], "M_d"),
        C_d=MatrixSchedule.constant(np.array([[25.0, 3.0], [3.0, 15.0]]), "C_d"),
        K_d=MatrixSchedule([0.0, 0.6], [k, 0.5 * k], "K_d"),
    )
    design = design_impedance(targets, 1.1, grid=40, n_basis=10, alpha=8.0)
    assert design.structure == "full" and design.certified
    # the target's coupling is 60 → 30 N·m/rad; measured ≥ 28 in the design, so 10 says the
    # coupling was kept, not merely nonzero
    assert abs(design.profile.K_d.coefficients[:, 0, 1]).min() > 10.0


def test_auto_alpha_lies_inside_the_search_range_and_is_certified(demanding):
    problem, _ = demanding
    design = design_impedance(problem.targets, 1.1, grid=100)
    assert design.certified
    feasible = [a for a, status, _ in design.trials if status in (cp.OPTIMAL, "optimal_inaccurate")]
    assert min(feasible) <= design.alpha <= max(feasible)
    best = min(obj for _, status, obj in design.trials if status == cp.OPTIMAL)
    # the best trial is the design (measured equal); 1e-4 relative / 1e-7 absolute allow a
    # final re-solve at that α to differ within the solver's accuracy
    assert design.objective <= best * (1 + 1e-4) + 1e-7


def test_infeasible_target_names_the_binding_condition_and_phase():
    # tight tolerance and a fixed, small α: the sharp knee rise cannot satisfy (33')
    targets = ImpedanceTargets.default(JOINTS, schedule=sharp_knee(), tolerance=0.1)
    with pytest.raises(InfeasibleImpedance) as info:
        design_impedance(targets, 1.1, grid=100, alpha=4.0)
    exc = info.value
    assert exc.condition == "(33')" and exc.joint == "knee_flexion"
    # the rise is at φ = 0.88 to 0.92, ± the spline's spread (measured φ = 0.88)
    assert 0.8 <= exc.phase <= 0.95
    message = str(exc)
    for words in ("(33')", "knee_flexion", "φ = ", "swing", "To relax", "--alpha auto"):
        assert words in message


def test_infeasible_with_auto_alpha_explains_both_sides():
    targets = ImpedanceTargets.default(JOINTS, schedule=sharp_knee(), tolerance=0.1)
    with pytest.raises(InfeasibleImpedance) as info:
        design_impedance(targets, 1.1, grid=100)
    labels = str(info.value)
    assert "(33')" in labels and "(32')" in labels and "knee_flexion" in labels


def test_bad_inputs_are_refused():
    targets = ImpedanceTargets.default(JOINTS)
    with pytest.raises(SolverError, match="installed SDP solvers"):
        build_design_problem(targets, 1.1, solver="NO_SUCH_SOLVER")
    with pytest.raises(ConfigError, match="conditions"):
        build_design_problem(targets, 1.1, conditions="wrong")
    with pytest.raises(ConfigError, match="grid"):
        build_design_problem(targets, 1.1, grid=10, n_basis=20)
    with pytest.raises(ConfigError, match="alpha"):
        design_impedance(targets, 1.1, alpha="sometimes")
    with pytest.raises(ImpedanceError, match="not symmetric"):
        MatrixSchedule.constant([[1.0, 2.0], [0.0, 1.0]], "K_d")
    with pytest.raises(ImpedanceError, match="not positive definite"):
        MatrixSchedule.constant([[1.0, 2.0], [2.0, 1.0]], "K_d")
    with pytest.raises(ImpedanceError, match="not periodic"):
        MatrixSchedule([0.0, 1.0], [[[100.0]], [[200.0]]], "K_d")
    with pytest.raises(ImpedanceError, match="outside its bounds"):
        ImpedanceTargets.default(JOINTS, bounds={"K_d": (5.0, 300.0)})


def test_bounds_the_band_implies_are_left_out_without_changing_the_optimum():
    import cvxpy as cp

    targets = ImpedanceTargets.default(JOINTS)
    problem = build_design_problem(targets, 1.1, grid=50, n_basis=10, structure="full")
    # the default band (±50 %) keeps every coefficient inside the default bounds: none is needed
    assert problem.constraints["bounds"] == []
    lift, eye = problem.lift, problem.lift.identity(10)
    explicit = list(problem.problem.constraints)
    for name, var in problem.variables.items():
        lo, hi = targets.bounds[name]
        coef = lift.expr(np.eye(10), var)
        explicit += [lift.psd(coef - lo * eye), lift.psd(hi * eye - coef)]
    with_bounds = cp.Problem(problem.problem.objective, explicit)
    lean = solve_design(problem, 6.0)
    with_bounds.solve(solver="CLARABEL")
    assert lean.feasible and with_bounds.status == "optimal"
    assert lean.objective == pytest.approx(with_bounds.value, rel=1e-6, abs=1e-9)
    # a bound tighter than the band is kept (60 > (1 − 0.5) × the knee's swing target of 80)
    from exopin.impedance.targets import DEFAULT_BOUNDS

    tight = ImpedanceTargets.default(JOINTS, bounds={**DEFAULT_BOUNDS, "K_d": (60.0, 3000.0)})
    assert len(build_design_problem(tight, 1.1, grid=50, n_basis=10).constraints["bounds"]) == 1


def test_a_solve_counts_as_feasible_exactly_on_cvxpys_solved_statuses():
    from exopin.impedance.solve import _FEASIBLE  # spelled out: cvxpy is imported only to solve

    assert _FEASIBLE == (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    assert cp.INFEASIBLE not in _FEASIBLE and cp.UNBOUNDED not in _FEASIBLE
