"""The robot's visual geometry, ready to draw: mesh files resolved, a missing one named.

A :class:`~exopin.model.robot.Robot` loaded without geometry (what the simulator uses) is drawn
from its URDF: Pinocchio's ``buildGeomFromUrdf`` parses the ``<visual>`` elements against the
robot's own (possibly reduced) model, so the locked joints of a reduction are drawn where they are
locked. Mesh paths are resolved by Pinocchio; this module only chooses the folders it searches and
turns its "could not be found" into :class:`~exopin.errors.RobotFileNotFound`, naming the mesh and
the folders searched.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin

from exopin.errors import RobotError, RobotFileNotFound
from exopin.model.robot import Robot

#: Mesh formats that Pinocchio's Meshcat visualiser can draw.
MESH_SUFFIXES = (".stl", ".dae", ".obj")

_MISSING = re.compile(r"Mesh (.+?) could not be found")


def mesh_search_dirs(robot: Robot) -> tuple[str, ...]:
    """The folders searched for the robot's meshes, in order.

    A relative mesh path (``meshes/thigh.stl``) is looked up in each folder, a ``package://NAME/...``
    path as ``FOLDER/NAME/...``. The folders are the URDF's own folder, the robot's
    ``package_dirs`` and every ancestor of the URDF's folder (the ROS convention: a package is a
    folder that contains the URDF, so one of its ancestors is the package's parent).
    """
    urdf_dir = Path(robot.urdf_path).resolve().parent
    dirs = [urdf_dir, *(Path(d) for d in robot.package_dirs), *urdf_dir.parents]
    out: list[str] = []
    for d in dirs:
        if str(d) not in out:
            out.append(str(d))
    return tuple(out)


def is_mesh_file(obj: pin.GeometryObject) -> bool:
    """True if a geometry object is drawn from a mesh file (rather than a primitive)."""
    return bool(obj.meshPath) and Path(obj.meshPath).suffix.lower() in MESH_SUFFIXES


def drawable_geometry(robot: Robot) -> pin.GeometryModel:
    """The visual geometry of ``robot`` for its plant model, every mesh file checked to exist.

    Args:
        robot: the robot; its ``visual_model`` is used when it was loaded with geometry and has
            no passive joints, otherwise the visuals are read from its URDF for ``robot.plant``
            (the actuated and the passive joints), so that a passive joint is drawn moving.

    Returns:
        A copy of the visual :class:`pinocchio.GeometryModel` (the caller may recolour it).

    Raises:
        RobotFileNotFound: a mesh that does not exist (the message names it and the folders
            searched).
        RobotError: a URDF whose visuals Pinocchio cannot parse.
    """
    dirs = mesh_search_dirs(robot)
    if robot.visual_model is not None and not robot.passive:
        visual = robot.visual_model.copy()
    else:
        try:
            visual = pin.buildGeomFromUrdf(
                robot.plant, str(robot.urdf_path), pin.GeometryType.VISUAL, package_dirs=list(dirs)
            )
        except (ValueError, RuntimeError) as exc:  # a missing mesh: "Mesh X could not be found."
            found = _MISSING.search(str(exc))
            if found:
                raise _missing(found.group(1), robot, dirs) from exc
            raise RobotError(
                f"Pinocchio cannot read the visual geometry of {str(robot.urdf_path)!r}: {exc}"
            ) from exc
    for obj in visual.geometryObjects:
        if is_mesh_file(obj) and not Path(obj.meshPath).is_file():
            raise _missing(obj.meshPath, robot, dirs)
    return visual


def _missing(mesh: str, robot: Robot, dirs: tuple[str, ...]) -> RobotFileNotFound:
    return RobotFileNotFound(
        f"mesh {mesh!r} named by {str(robot.urdf_path)!r} cannot be found; searched "
        + ", ".join(dirs)
        + " (a package://NAME/... path is looked up as FOLDER/NAME/...); install the robot's "
        "meshes or fix the path in the URDF"
    )


def local_boxes(visual: pin.GeometryModel) -> np.ndarray:
    """The 8 corners of each visual's bounding box in its own frame, shape (N, 8, 3) [m].

    The boxes are Coal's local axis-aligned bounding boxes; Pinocchio loads meshes with their URDF
    scale already applied, so no ``meshScale`` is applied here.

    Raises:
        RobotError: the robot has no visual geometry.
    """
    boxes = []
    for obj in visual.geometryObjects:
        obj.geometry.computeLocalAABB()
        lo = np.array(obj.geometry.aabb_local.min_)
        hi = np.array(obj.geometry.aabb_local.max_)
        boxes.append(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
    if not boxes:
        raise RobotError(
            "the robot has no visual geometry to draw; give its links <visual> elements"
        )
    return np.array(boxes)


def placed_corners(boxes: np.ndarray, visual_data: pin.GeometryData) -> np.ndarray:
    """The corners of :func:`local_boxes` moved to the placements ``visual_data.oMg``, (8·N, 3).

    ``visual_data.oMg`` holds what the last ``pinocchio.updateGeometryPlacements`` computed.
    """
    out = np.empty_like(boxes)
    for i, box in enumerate(boxes):
        placement = visual_data.oMg[i]
        out[i] = box @ np.array(placement.rotation).T + np.array(placement.translation)
    return out.reshape(-1, 3)
