"""The numerical environment a result is computed in: what can move its last bits.

A run is reproducible bit for bit from its seed in one environment. Across machines, its last
bits can move with:

- the BLAS and LAPACK kernels: OpenBLAS picks them when it loads, for the processor it finds
  (``OPENBLAS_CORETYPE`` overrides the choice). The impedance design (through cvxpy and
  Clarabel) and the impedance's step matrices (``scipy.linalg.expm``) go through them; the
  control laws, the observer and the patient are element-wise numpy and the plant is
  Pinocchio's compiled ABA, so the controllers without impedance do not;
- the instruction sets NumPy's element-wise loops dispatch to (AVX-512 or not, say): its tanh,
  exp and power may differ in the last bit from one set to another;
- the versions of the libraries that compute: NumPy, SciPy, Pinocchio, cvxpy, Clarabel.

A difference in the last bits of the impedance is physically nothing, but a sliding-mode loop
switches on the sign of S, so it can move a run's chattering or peak torque in the second or
third printed digit. :func:`numerical_environment` names these so that a result can record them
(``exopin.reports.readme.provenance``), and a check of a committed table can tell an exact
reproduction (same environment) from a reproduction on another machine
(``tests/test_readme.py``).
"""

from __future__ import annotations

import platform
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path

#: The distributions whose versions are part of the environment.
PACKAGES = ("numpy", "scipy", "pin", "cvxpy", "clarabel")


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def _cpu() -> str:
    """The processor's model name (Linux's /proc/cpuinfo), else what ``platform`` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _blas() -> str:
    """The BLAS of NumPy and SciPy and the kernels it chose, e.g. "openblas 0.3.31 Haswell".

    Those a wheel of NumPy or SciPy brings (loaded from their own folders); without such, every
    BLAS loaded (a conda or system NumPy links a shared one). Other packages may load a BLAS of
    their own (cvxpy's SCS does) that no computation of exopin calls: it is not counted, so that
    the answer does not depend on what happens to be imported.
    """
    import numpy  # noqa: F401 - loads NumPy's BLAS
    import scipy.linalg  # noqa: F401 - loads SciPy's
    from threadpoolctl import threadpool_info

    loaded = [info for info in threadpool_info() if info.get("user_api") == "blas"]
    own = [
        info
        for info in loaded
        if any(part in ("numpy.libs", "scipy.libs", "numpy", "scipy")
               for part in Path(info.get("filepath", "")).parts)
    ]  # fmt: skip
    found = sorted(
        {
            " ".join(str(x) for x in (info.get("internal_api"), info.get("version"),
                                      info.get("architecture")) if x)
            for info in own or loaded
        }
    )  # fmt: skip
    return "; ".join(found) or "unknown"


def _simd() -> str:
    """The instruction sets among NumPy's runtime-dispatch targets that this processor has.

    NumPy picks the loops of its element-wise functions (tanh, exp, power...) among these when
    it loads; two processors of one model name can differ in them (a virtual machine's "AMD
    EPYC"). Empty if NumPy does not say.
    """
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # a NumPy that keeps them elsewhere
        return ""
    return " ".join(name for name in __cpu_dispatch__ if __cpu_features__.get(name))


def numerical_environment() -> dict[str, str]:
    """The processor, its BLAS kernels and the versions of the computing libraries, by name."""
    out = {"python": platform.python_version()}
    out.update({name: _version(name) for name in PACKAGES})
    out["blas"] = _blas()
    out["cpu"] = _cpu()
    out["simd"] = _simd()
    return out


def differences(recorded: Mapping[str, str] | None, current: Mapping[str, str]) -> list[str]:
    """What differs between a recorded environment and this one, e.g. ``blas: a -> b``.

    A result that records no environment (made before exopin recorded it) differs in all.
    """
    if not recorded:
        return ["the result records no numerical environment"]
    keys = sorted(set(recorded) | set(current))
    return [
        f"{key}: {recorded.get(key, 'unknown')} -> {current.get(key, 'unknown')}"
        for key in keys
        if recorded.get(key) != current.get(key)
    ]
