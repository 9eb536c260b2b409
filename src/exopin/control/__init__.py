"""Controllers behind one protocol (reset, then one step from measurements to torque).

``ASMC`` is the paper's model-free adaptive sliding mode controller; ``CTC``, ``SMC`` and
``ASTSM`` are its model-based baselines; ``ImpedanceController`` wraps any of them in the
variable-impedance outer loop ("IMP-X").
"""

from exopin.control.admittance import (
    FixedImpedance,
    Impedance,
    ImpedanceController,
    TabulatedImpedance,
)
from exopin.control.asmc import ASMC, ASMCGains
from exopin.control.astsm import ASTSM, ASTSMGains
from exopin.control.base import Controller, Measurement
from exopin.control.ctc import CTC, CTCGains
from exopin.control.smc import SMC, SMCGains

__all__ = [
    "ASMC",
    "ASMCGains",
    "ASTSM",
    "ASTSMGains",
    "CTC",
    "CTCGains",
    "Controller",
    "FixedImpedance",
    "Impedance",
    "ImpedanceController",
    "Measurement",
    "SMC",
    "SMCGains",
    "TabulatedImpedance",
]
