"""How far the paper reproduction's numbers move with the BLAS kernels of a machine.

The reproduction is bit for bit in one numerical environment
(:mod:`exopin.reports.environment`). On another machine OpenBLAS picks other kernels for the
processor, the last bits of the impedance design and of its step matrices change, and a
sliding-mode loop can carry that into the printed digits. :func:`kernel_spread` measures by how
much on one machine: it runs ``exopin reproduce`` once per OpenBLAS kernel named
(``OPENBLAS_CORETYPE``; each must be one this processor can run), each with an empty design
cache so that the design is solved again, and compares each run's compact files with a reference
gallery, number by number (:func:`exopin.reports.readme.number_differences`). ``exopin reproduce
--kernel-spread KERNELS --gallery viz`` writes the table of docs/results/paper.md; its largest
figure is what a check of the committed tables must allow on a machine whose environment differs
from theirs (:data:`exopin.reports.readme.REPRODUCTION_RTOL`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from exopin.errors import ExopinError

#: The gallery file of ``exopin reproduce --kernel-spread``.
SPREAD_FILE = "kernel_spread.md"


def kernel_spread(
    kernel: str, reference: str | Path, options: Sequence[str] = ()
) -> dict[str, Any]:
    """Reproduce under the OpenBLAS kernel ``kernel`` and compare with the gallery ``reference``.

    Args:
        kernel: an ``OPENBLAS_CORETYPE`` value (Haswell, Sandybridge, Nehalem, Prescott...).
        reference: the folder of the committed compact files (viz).
        options: more options of ``exopin reproduce`` (``--config``, ``--seed``...), the ones
            the reference was made with.

    Returns:
        ``{"kernel", "blas" (what OpenBLAS reports it used), "text_differences",
        "numbers_differing", "largest_relative_difference", "worst" (the five largest, with
        where)}``.

    Raises:
        ExopinError: the reproduction failed (its last error line is quoted).
    """
    from exopin.reports.readme import number_differences
    from exopin.studies.paper import GALLERY_FILES

    with tempfile.TemporaryDirectory() as tmp:
        env = {
            **os.environ,
            "OPENBLAS_CORETYPE": kernel,
            "EXOPIN_CACHE_DIR": str(Path(tmp) / "cache"),  # the design is solved again
            "TQDM_DISABLE": "1",
        }
        gallery = Path(tmp) / "gallery"
        command = [sys.executable, "-m", "exopin", "reproduce", "--out", str(Path(tmp) / "out"),
                   "--gallery", str(gallery), "--no-plots", *options]  # fmt: skip
        done = subprocess.run(command, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise ExopinError(f"the reproduction under the OpenBLAS kernel {kernel} failed: {last}")
        probe = subprocess.run(
            [sys.executable, "-c", "from exopin.reports.environment import numerical_environment "
             "as e; print(e()['blas'])"], env=env, capture_output=True, text=True,
        )  # fmt: skip
        text, numbers = number_differences(gallery, reference, GALLERY_FILES)
    numbers.sort(reverse=True)
    return {
        "kernel": kernel,
        "blas": probe.stdout.strip() or "unknown",
        "text_differences": text,
        "numbers_differing": len(numbers),
        "largest_relative_difference": numbers[0][0] if numbers else 0.0,
        "worst": [f"{where} ({value:.2%})" for value, where in numbers[:5]],
    }


def _kernel(blas: str) -> str:
    """The kernel of the first BLAS of :func:`exopin.reports.environment.numerical_environment`."""
    return blas.split(";")[0].split()[-1] if blas.split() else "unknown"


def spread_markdown(rows: Sequence[dict[str, Any]], default_blas: str, command: str) -> str:
    """The table of docs/results/paper.md: each kernel's reproduction against the committed one."""
    from exopin.reports.readme import REPRODUCTION_RTOL

    lines = [
        f"Measured by `{command}` on this machine (OpenBLAS's own choice: "
        f"{_kernel(default_blas)}): the paper reproduction again under each kernel, each with "
        "the impedance design solved again, compared number by number with the committed "
        "files (a difference counts beyond one unit of the number's last printed digit).",
        "",
        "| OpenBLAS kernel | numbers that differ | largest relative difference | where |",
        "|---|---|---|---|",
    ]
    for row in rows:
        worst = row["worst"][0].rsplit(" (", 1)[0] if row["worst"] else "none"
        lines.append(
            f"| {_kernel(row['blas'])} | {row['numbers_differing']} | "
            f"{row['largest_relative_difference']:.1%} | `{worst}` |"
        )
    texts = sum(len(row["text_differences"]) for row in rows)
    lines += [
        "",
        f"Lines whose text differs (a verdict, a name): {texts}. A check of the committed files on "
        f"a machine whose environment differs from theirs allows {REPRODUCTION_RTOL:.0%} "
        "(`exopin.reports.readme.REPRODUCTION_RTOL`).",
        "",
    ]
    return "\n".join(lines)
