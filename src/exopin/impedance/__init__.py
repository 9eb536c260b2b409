"""Certified variable impedance: profiles, targets, the Theorem-2 SDP and its certificate.

The path (docs/method/certificate.md): targets (:mod:`.targets`) ─► SDP, built then solved for
each α (:mod:`.design`, :mod:`.search`) ─► :class:`ImpedanceDesign` with its :class:`Certificate`
(dense check and Floquet test, :mod:`.certificate`) ─► ``.npz`` (:mod:`.result`) ─► the impedance
loop of a run (:func:`load_design`, :func:`default_design`).
"""

from exopin.impedance.certificate import Certificate, certify
from exopin.impedance.conditions import (
    CONDITION_SETS,
    CONDITIONS,
    Margins,
    alpha_bracket,
    condition_margins,
    condition_matrices,
    lyapunov,
    lyapunov_rate,
)
from exopin.impedance.default import default_design
from exopin.impedance.design import DesignProblem, build_design_problem
from exopin.impedance.floquet import floquet_radius, monodromy
from exopin.impedance.profiles import (
    ImpedanceProfile,
    ImpedanceSamples,
    PeriodicMatrixProfile,
    bspline_basis,
)
from exopin.impedance.result import ImpedanceDesign, load_design
from exopin.impedance.search import design_impedance, search_alpha
from exopin.impedance.solve import DesignSolution, solve_design
from exopin.impedance.targets import ImpedanceTargets, MatrixSchedule, default_rule

__all__ = [
    "CONDITIONS",
    "CONDITION_SETS",
    "Certificate",
    "DesignProblem",
    "DesignSolution",
    "ImpedanceDesign",
    "ImpedanceProfile",
    "ImpedanceSamples",
    "ImpedanceTargets",
    "Margins",
    "MatrixSchedule",
    "PeriodicMatrixProfile",
    "alpha_bracket",
    "bspline_basis",
    "build_design_problem",
    "certify",
    "condition_margins",
    "condition_matrices",
    "default_design",
    "default_rule",
    "design_impedance",
    "floquet_radius",
    "load_design",
    "lyapunov",
    "lyapunov_rate",
    "monodromy",
    "search_alpha",
    "solve_design",
]
