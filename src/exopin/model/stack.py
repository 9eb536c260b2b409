"""B robots as one Pinocchio model: the subtrees of one kinematic tree, side by side.

A batch of runs (:func:`exopin.simulation.loop.run_batch`) integrates B plants that share a joint
structure but not their parameters (the sampled perturbations). Calling ``pinocchio.aba`` once per
run costs a Python call each time; one call on a model that holds the B robots as independent
subtrees of the universe computes all B forward dynamics in C++ (Pinocchio stays the plant, and
nothing is hand-written).

The subtrees do not interact: ABA and RNEA pass articulated inertias and forces only from a joint
to its parent, and nothing to the universe, which is fixed. Each joint is copied with its own
``JointModel``, placement and inertia *assigned* (not appended: adding an inertia to the empty
body rounds its centre of mass), so the floating-point operations on subtree b are those of robot
b alone, and the results agree bit for bit (``tests/test_batch.py``). The configuration and
velocity of the stack are the B robots' vectors concatenated in order: ``q.reshape(-1)`` of a
(B, nq) array.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from exopin.errors import ConfigError

__all__ = ["STACK", "stacked_model", "stacks"]

STACK = 16
"""Most robots in one stacked model.

Measured on the 3-DOF leg: one ABA of a stack costs 1.31, 0.94, 0.84 and 0.82 µs per robot for 1,
4, 16 and 64 robots, while the stack's Pinocchio ``Data`` grows with the cube of its size (10 MB
at 16 robots, 0.5 GB at 64, 3.4 GB at 128), so larger stacks buy little and cost memory."""


def stacked_model(models: Sequence[pin.Model]) -> pin.Model:
    """One model whose subtree b is ``models[b]`` (joints named ``"<b>/<name>"``).

    Every member must have the same joint structure (the same joint types and parents) and the
    same gravity; their placements, inertias, limits and armatures may differ.

    Raises:
        ConfigError: an empty list, or members that differ in structure or gravity.
    """
    models = list(models)
    if not models:
        raise ConfigError("a stack of models needs at least one member")
    first = models[0]
    shape = [(j.shortname(), int(p)) for j, p in zip(first.joints, first.parents, strict=True)]
    stack = pin.Model()
    stack.name = f"{len(models)} x {first.name}"
    stack.gravity = pin.Motion(first.gravity)
    for b, model in enumerate(models):
        same = [(j.shortname(), int(p)) for j, p in zip(model.joints, model.parents, strict=True)]
        if same != shape or not np.array_equal(model.gravity.vector, first.gravity.vector):
            raise ConfigError(
                f"model {b} of the stack differs from model 0 in its joints or gravity; "
                "stack only robots of one structure"
            )
        ids = {0: 0}
        for j in range(1, model.njoints):
            joint = model.joints[j]
            iv, iq = joint.idx_v, joint.idx_q
            new = stack.addJoint(
                ids[model.parents[j]],
                joint,
                model.jointPlacements[j],
                f"{b}/{model.names[j]}",
                model.effortLimit[iv : iv + joint.nv],
                model.velocityLimit[iv : iv + joint.nv],
                model.lowerPositionLimit[iq : iq + joint.nq],
                model.upperPositionLimit[iq : iq + joint.nq],
            )
            stack.appendBodyToJoint(new, pin.Inertia.Zero(), pin.SE3.Identity())
            stack.inertias[new] = model.inertias[j]
            ids[j] = new
    stack.armature = np.concatenate([model.armature for model in models])
    return stack


def stacks(
    models: Sequence[pin.Model], size: int = STACK
) -> list[tuple[slice, pin.Model, pin.Data]]:
    """``models`` in consecutive stacks of at most ``size``: ``(rows, stacked model, its data)``.

    A batch's (B, nv) array ``x`` gives stack ``rows`` its vector as ``x[rows].ravel()``.
    """
    models = list(models)
    out = []
    for start in range(0, len(models), size):
        rows = slice(start, min(start + size, len(models)))
        model = stacked_model(models[rows])
        out.append((rows, model, model.createData()))
    return out
