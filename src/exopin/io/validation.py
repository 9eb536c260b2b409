"""Checks of user-given numbers, once, at the boundary (gains, observer and patient parameters)."""

from __future__ import annotations

import numpy as np

from exopin.errors import ConfigError


def joint_array(value: object, n: int, name: str, *, allow_zero: bool = False) -> np.ndarray:
    """Validate a gain given as a scalar or one value per joint; return a float array (n,).

    Shared by the controllers' gains, the observer and the patient models (the check happens
    once, at construction). The values are in model order (``Robot.joint_names``); a list from a
    configuration, which follows ``[robot] joints``, is permuted into model order by
    :func:`exopin.io.config.per_joint` before it gets here.

    Raises:
        ConfigError: wrong shape, non-finite, negative, or zero when ``allow_zero`` is False.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number or an array, got {value!r}") from None
    try:
        arr = np.broadcast_to(arr, (n,)).copy()
    except ValueError:
        raise ConfigError(
            f"{name} must be a scalar or one value per joint ({n}), got shape {arr.shape}"
        ) from None
    bad = ~np.isfinite(arr) | (arr < 0.0 if allow_zero else arr <= 0.0)
    if np.any(bad):
        need = "non-negative" if allow_zero else "positive"
        raise ConfigError(f"{name} must be {need} and finite, got {arr.tolist()}")
    return arr
