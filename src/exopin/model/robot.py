"""Load and validate an exoskeleton model: a URDF file or an example-robot-data model by name.

The :class:`Robot` record holds the Pinocchio model of the *active* joints (the others locked with
``pinocchio.buildReducedModel``), its geometry for drawing, and the joint limits read from the URDF.
Pinocchio does the dynamics; yourdfpy is only used to inspect the file before Pinocchio parses it,
so that a malformed file or a non-physical link gets exopin's own error instead of a parser's.
"""

from __future__ import annotations

import functools
import hashlib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from exopin.errors import JointNotFound, RobotError, RobotFileNotFound
from exopin.io import shipped

#: Joint model short names that exopin accepts as active joints (1-DOF revolute joints).
_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def repo_root() -> Path:
    """The top level of the exopin checkout this package runs from (``src/exopin/..``).

    Only meaningful in a checkout (tests, scripts, reports); shipped data is found with
    :func:`exopin.io.shipped.shipped_root`, which also works from an installed wheel.
    """
    return Path(__file__).resolve().parents[3]


def urdf_dir() -> Path:
    """The folder of the shipped exoskeleton URDFs (the checkout's ``urdf/``, or the wheel's)."""
    return shipped.urdf_dir()


def default_urdf() -> Path:
    """The shipped 3-DOF exoskeleton leg (paper Table 1)."""
    return urdf_dir() / "exo_leg_3dof.urdf"


class JointNames(tuple):
    """The active joint names in model (configuration-vector) order, and the order they were listed.

    A tuple of the names in model order (it compares equal to a plain tuple), which also remembers
    :attr:`listed`: the order in which the user named the joints (``[robot] joints``). Pinocchio
    orders joints depth-first along the kinematic tree, whatever order they were listed in; the
    per-joint *lists* of a configuration follow the listed order, and
    :func:`exopin.io.config.per_joint` permutes them into model order.

    Attributes:
        listed: the same names in the order the user gave them (model order if none was given).
    """

    listed: tuple[str, ...]

    def __new__(cls, names: Sequence[str], listed: Sequence[str] | None = None) -> JointNames:
        """The names in model order; ``listed``: the same names in the user's order."""
        self = super().__new__(cls, tuple(names))
        listed = tuple(self) if listed is None else tuple(listed)
        if sorted(listed) != sorted(self):
            raise RobotError(f"listed joints {list(listed)} are not the joints {list(self)}")
        self.listed = listed
        return self

    def __reduce__(self):  # picklable, so that it crosses to a worker process with its order
        return type(self), (tuple(self), self.listed)

    @property
    def reordered(self) -> bool:
        """Whether the listed order differs from the model order."""
        return self.listed != tuple(self)


@dataclass(frozen=True)
class PassiveJoint:
    """An unactuated joint with a torsion spring and damper: τ = −k(θ − θ_rest) − b θ̇.

    Attributes:
        stiffness: k [N·m/rad], ≥ 0.
        rest: θ_rest [rad].
        damping: b [N·m·s/rad], ≥ 0.
    """

    stiffness: float = 0.0
    rest: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        for name in ("stiffness", "damping"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise RobotError(f"passive joint {name} = {value} must be finite and >= 0")
        if not np.isfinite(self.rest):
            raise RobotError(f"passive joint rest angle {self.rest} must be finite")


@dataclass(frozen=True, eq=False)
class Robot:
    """An exoskeleton model ready for simulation.

    Attributes:
        model: the Pinocchio model; every joint of it is an active, 1-DOF revolute joint.
        source: where it came from (a URDF path or ``example-robot-data:<name>``).
        urdf_path: the URDF file read.
        joint_names: the active joint names, in model (and configuration-vector) order; a
            :class:`JointNames`, whose ``listed`` is the order the user named them in.
        locked: the joints removed by reduction and the angle [rad] they are locked at.
        visual_model: Pinocchio geometry for drawing (None if not loaded).
        collision_model: Pinocchio collision geometry (None if not loaded).
        package_dirs: folders used to resolve ``package://`` mesh paths.
        passive: the passive joints (spring and damper), by name; the plant integrates them, the
            controllers do not see them (their model, :attr:`model`, has them locked at rest).
        plant_model: the model the plant integrates (active and passive joints); the same as
            :attr:`model` when there is no passive joint.
    """

    model: pin.Model
    source: str
    urdf_path: Path
    joint_names: JointNames
    locked: Mapping[str, float] = field(default_factory=dict)
    visual_model: pin.GeometryModel | None = None
    collision_model: pin.GeometryModel | None = None
    package_dirs: tuple[str, ...] = ()
    passive: Mapping[str, PassiveJoint] = field(default_factory=dict)
    plant_model: pin.Model | None = None

    @property
    def plant(self) -> pin.Model:
        """The model of the plant: active and passive joints."""
        return self.model if self.plant_model is None else self.plant_model

    @property
    def actuated_index(self) -> np.ndarray:
        """Positions of the active joints in the plant's configuration vector."""
        plant = self.plant
        return np.array([plant.joints[plant.getJointId(j)].idx_q for j in self.joint_names])

    @property
    def passive_index(self) -> np.ndarray:
        """Positions of the passive joints in the plant's configuration vector."""
        plant = self.plant
        return np.array([plant.joints[plant.getJointId(j)].idx_q for j in self.passive], dtype=int)

    @property
    def n(self) -> int:
        """Number of active joints."""
        return self.model.nv

    @property
    def lower_limits(self) -> np.ndarray:
        """Joint position lower limits [rad]."""
        return np.array(self.model.lowerPositionLimit)

    @property
    def upper_limits(self) -> np.ndarray:
        """Joint position upper limits [rad]."""
        return np.array(self.model.upperPositionLimit)

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint velocity limits [rad/s]."""
        return np.array(self.model.velocityLimit)

    @property
    def effort_limits(self) -> np.ndarray:
        """Actuator torque limits [N·m] (the URDF ``effort``)."""
        return np.array(self.model.effortLimit)

    @property
    def urdf_sha256(self) -> str:
        """SHA-256 of the URDF file's bytes (recorded with every result)."""
        return hashlib.sha256(self.urdf_path.read_bytes()).hexdigest()

    def neutral(self) -> np.ndarray:
        """The zero configuration of the active joints [rad]."""
        return pin.neutral(self.model)

    def link_masses(self) -> dict[str, float]:
        """Mass [kg] carried by each active joint's body (fixed children merged in)."""
        return {
            self.model.names[i]: float(self.model.inertias[i].mass)
            for i in range(1, self.model.njoints)
        }

    def summary(self) -> str:
        """A one-screen description: source, joints, limits and masses."""
        listed = getattr(self.joint_names, "listed", tuple(self.joint_names))
        order = "in model order"
        if listed != tuple(self.joint_names):
            order += (
                "; per-joint lists in a configuration follow the order of [robot] joints: "
                + ", ".join(listed)
            )
        lines = [
            f"robot {self.model.name!r} from {self.source}",
            f"  {self.n} active joints ({order}):",
        ]
        masses = self.link_masses()
        for i, name in enumerate(self.joint_names):
            lines.append(
                f"    {name:<24s} [{np.degrees(self.lower_limits[i]):7.1f}, "
                f"{np.degrees(self.upper_limits[i]):6.1f}] deg  "
                f"|tau| <= {self.effort_limits[i]:6.1f} N m  body {masses[name]:6.2f} kg"
            )
        for name, spring in self.passive.items():
            lines.append(
                f"    {name:<24s} passive: spring {spring.stiffness:g} N m/rad about "
                f"{np.degrees(spring.rest):.1f} deg, damper {spring.damping:g} N m s/rad"
            )
        if self.locked:
            items = [f"{k}={np.degrees(v):.1f} deg" for k, v in self.locked.items()]
            more = f" and {len(items) - 6} more" if len(items) > 6 else ""
            lines.append(f"  locked: {', '.join(items[:6])}{more}")
        return "\n".join(lines)


def load_robot(
    source: str | Path | None = None,
    joints: Sequence[str] | None = None,
    lock_at: Mapping[str, float] | None = None,
    geometry: bool = False,
    passive: Mapping[str, PassiveJoint] | None = None,
    effort_limits: Mapping[str, float] | None = None,
) -> Robot:
    """Load an exoskeleton from a URDF path or an example-robot-data model name.

    Args:
        source: a URDF path, or the name of a model shipped by example-robot-data (``"human"``);
            None loads the default 3-DOF leg.
        joints: the joints to keep active; every other joint (a floating base included) is locked
            with ``pinocchio.buildReducedModel``. None keeps every joint of the model.
        lock_at: angles [rad] at which to lock the removed joints, by name (default 0, the
            neutral configuration).
        geometry: also load the visual and collision geometry (needed to draw the robot).
        passive: joints to keep unactuated, with a spring and damper each (by name); they must not
            be in ``joints``. The controllers' model has them locked at their rest angle.
        effort_limits: actuator limits [N·m] by joint name, replacing the URDF's ``effort``.

    Returns:
        The validated :class:`Robot`.

    Raises:
        RobotFileNotFound: the file does not exist.
        RobotError: malformed XML, a non-physical link, no revolute joint, an unknown model name,
            an active joint that is not a 1-DOF revolute joint.
        JointNotFound: a name in ``joints`` or ``lock_at`` that the model does not have.
    """
    source = default_urdf() if source is None else source
    path = Path(source)
    if path.suffix.lower() == ".urdf" or path.exists() or "/" in str(source):
        model, visual, collision, urdf_path, package_dirs = _from_urdf(path, geometry)
        label = str(path)
    else:
        model, visual, collision, urdf_path, package_dirs = _from_example_robot_data(
            str(source), geometry
        )
        label = f"example-robot-data:{source}"
    _check_inertias(model, label, strict=False)  # the active bodies are checked strictly below
    model = _unique_frame_names(_checked_limits(model, label))

    names = [model.names[i] for i in range(1, model.njoints)]
    lock_at = dict(lock_at or {})
    passive = dict(passive or {})
    for name in (*lock_at, *passive, *(effort_limits or {})):
        if name not in names:
            raise JointNotFound(name, names)
    if joints is None:
        joints = [nm for nm in names if nm not in passive]
        _refuse_whole_body(model, label, source, [*passive, *lock_at])
    joints = list(joints)
    for name in joints:
        if name not in names:
            raise JointNotFound(name, names)
        if name in passive:
            raise RobotError(f"joint {name!r} is listed both as active and as passive")
    if len(set(joints)) != len(joints):
        raise RobotError(f"joint list {joints} names a joint twice; name each once")
    q_lock = pin.neutral(model)
    for name, angle in (*lock_at.items(), *((k, p.rest) for k, p in passive.items())):
        jid = model.getJointId(name)
        if model.joints[jid].nq != 1:
            raise RobotError(f"joint {name!r} is not a 1-DOF joint; it can only be locked at 0")
        q_lock[model.joints[jid].idx_q] = angle
    full, full_visual, full_collision = model, visual, collision
    locked = {
        nm: float(q_lock[full.joints[full.getJointId(nm)].idx_q])
        for nm in names
        if nm not in joints and nm not in passive and full.joints[full.getJointId(nm)].nq == 1
    }
    model, visual, collision = _reduce(full, full_visual, full_collision, joints, q_lock)
    plant_model = None
    if passive:
        plant_model, _, _ = _reduce(full, None, None, [*joints, *passive], q_lock)
        _check_active_joints(plant_model, label)
    for target in (model, plant_model):
        if target is None:
            continue
        for name, limit in (effort_limits or {}).items():
            if target.existJointName(name):
                target.effortLimit[target.joints[target.getJointId(name)].idx_v] = float(limit)
    for target in (model, plant_model):
        if target is not None:
            _check_inertias(target, label)
    _check_active_joints(model, label)
    joint_names = JointNames((model.names[i] for i in range(1, model.njoints)), joints)
    bad = [j for j, e in zip(joint_names, model.effortLimit, strict=True) if not e > 0.0]
    if bad:
        raise RobotError(
            f"{label}: joint(s) {', '.join(bad)} have no positive effort limit; give the URDF's "
            "<limit effort=...> or robot.effort_limit in the configuration"
        )
    return Robot(
        model=model,
        source=label,
        urdf_path=urdf_path,
        joint_names=joint_names,
        locked=locked,
        visual_model=visual,
        collision_model=collision,
        package_dirs=package_dirs,
        passive={k: passive[k] for k in names if k in passive},
        plant_model=plant_model,
    )


#: Words that mark a joint of a leg in the names of example-robot-data's models (``left_hip_Z``,
#: ``leg_left_3_joint``, ``LF_HFE``, ``FL_calf_joint``...).
_LEG_WORDS = re.compile(r"hip|knee|leg|thigh|calf|shank|haa|hfe|kfe", re.IGNORECASE)
_KNEE_WORDS = re.compile(r"knee|kfe|calf", re.IGNORECASE)


@dataclass(frozen=True)
class LegGuess:
    """One leg's hip-flexion and knee joints of a model, as :func:`suggest_leg` guesses them.

    Attributes:
        hip: the hip joint that flexes in the same plane as the knee.
        knee: the knee joint.
    """

    hip: str
    knee: str

    def toml(self, source: str) -> str:
        """A configuration line that actuates this leg (an inline table: it stands on its own).

        The reference mapping and the signs need no line: they come from the joints' geometry
        (:mod:`exopin.model.roles`).

        Args:
            source: the ``[robot] urdf`` value (a model name or a URDF path).
        """
        return f'robot = {{ urdf = "{source}", joints = ["{self.hip}", "{self.knee}"] }}'


def suggest_leg(model: pin.Model) -> LegGuess | None:
    """Guess one leg's hip-flexion and knee joints of a legged model (an example to offer).

    The leg is the subtree of the first revolute joint whose name has a leg word (hip, knee, leg,
    thigh, calf, HFE...); its knee is the first joint named like one (knee, KFE, calf), else the
    first that sits more than 10 cm from its parent joint; its hip is the nearest ancestor of the
    knee whose axis is parallel to the knee's at the neutral pose (the sagittal pair). Roles and
    signs of the chosen joints are then the business of :func:`exopin.model.roles.identify_joints`.

    Args:
        model: a Pinocchio model (a floating base is allowed; it stays at the neutral pose).

    Returns:
        The guess, or None if the model has no joint named like a leg's.
    """
    revolute = [i for i in range(1, model.njoints) if model.joints[i].shortname() in _REVOLUTE]
    legs = [i for i in revolute if _LEG_WORDS.search(model.names[i])]
    if not legs:
        return None
    leg = set(model.subtrees[legs[0]]) & set(revolute)
    chain = [i for i in revolute if i in leg]
    data = model.createData()
    q0 = pin.neutral(model)
    jacobian = pin.computeJointJacobians(model, data, q0)
    pin.framesForwardKinematics(model, data, q0)

    def hop(i: int) -> float:
        return float(
            np.linalg.norm(data.oMi[i].translation - data.oMi[model.parents[i]].translation)
        )

    knee = next((i for i in chain if _KNEE_WORDS.search(model.names[i])), None)
    if knee is None:
        knee = next((i for i in chain[1:] if hop(i) > 0.1), None)
    ancestors, j = [], model.parents[knee] if knee is not None else 0
    while j in leg:
        ancestors.append(j)
        j = model.parents[j]
    if not ancestors:
        return None

    def axis(i: int) -> np.ndarray:
        return jacobian[3:, model.joints[i].idx_v]

    parallel = [i for i in ancestors if abs(float(axis(i) @ axis(knee))) > 0.99]
    hip = parallel[0] if parallel else ancestors[0]
    return LegGuess(hip=model.names[hip], knee=model.names[knee])


def _refuse_whole_body(model: pin.Model, label: str, source: object, exempt: Sequence[str]) -> None:
    """Refuse a model with joints exopin cannot actuate when no joint selection was given."""
    bad = [
        f"{model.names[i]} ({model.joints[i].shortname().removeprefix('JointModel')})"
        for i in range(1, model.njoints)
        if model.joints[i].shortname() not in _REVOLUTE and model.names[i] not in exempt
    ]
    if not bad:
        return
    revolute = [
        model.names[i] for i in range(1, model.njoints) if model.joints[i].shortname() in _REVOLUTE
    ]
    if not revolute:
        return  # _check_active_joints says there is nothing to actuate
    name = str(source).removeprefix("example-robot-data:")
    guess = suggest_leg(model)
    if guess is not None:
        example = (
            f"for one leg, e.g. the line {guess.toml(name)} (the reference mapping and the signs "
            "then come from the joints' geometry: see exopin inspect)"
        )
    else:
        example = (
            f'e.g. robot = {{ urdf = "{name}", joints = ["{revolute[0]}"] }} and a '
            "[trajectory.mapping] entry for each joint naming its column of the gait table"
        )
    raise RobotError(
        f"{label} has {', '.join(bad)} and {len(revolute)} revolute joints; choose the joints to "
        "actuate (every other joint, a floating base included, is locked at the neutral pose) "
        f"with [robot] joints in a TOML file given with --config, {example}; revolute joints: "
        + ", ".join(revolute)
    )


#: The (lower, upper) limit vectors Pinocchio checks when it reduces a model, and how a lower
#: bound left above the upper one is repaired: "magnitude" (Pinocchio's URDF parser writes the
#: URDF's velocity into both bounds), "mirror" (lower = −upper).
_LIMIT_PAIRS = (
    ("lowerVelocityLimit", "upperVelocityLimit", "velocity", "magnitude"),
    ("lowerEffortLimit", "upperEffortLimit", "effort", "mirror"),
    ("lowerDryFrictionLimit", "upperDryFrictionLimit", "dry friction", "mirror"),
)


def _checked_limits(model: pin.Model, label: str) -> pin.Model:
    """Check the joint limits of a loaded model, repairing the bounds a loader left unset.

    A position range with its lower bound above its upper one is an error of the model. A velocity,
    effort or dry-friction lower bound above its upper one is what a loader that sets only
    ``velocityLimit``/``effortLimit`` leaves behind (example-robot-data's ``talos_legs`` builds its
    model joint by joint): the lower bound is still Pinocchio's default, and
    ``pinocchio.buildReducedModel`` refuses it. Those bounds are set from the upper ones, as
    Pinocchio's URDF parser sets them.

    Returns:
        ``model`` itself when nothing needs repair, else a repaired copy.

    Raises:
        RobotError: a joint whose position lower limit is above its upper limit.
    """
    lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    bad = [
        model.names[i]
        for i in range(1, model.njoints)
        if np.any(lower[model.idx_qs[i] : model.idx_qs[i] + model.nqs[i]]
                  > upper[model.idx_qs[i] : model.idx_qs[i] + model.nqs[i]])
    ]  # fmt: skip
    if bad:
        raise RobotError(
            f"{label}: joint(s) {', '.join(bad)} have a lower position limit above the upper one; "
            "fix their <limit lower=... upper=...> in the URDF"
        )
    repaired = model
    for low_name, up_name, _, rule in _LIMIT_PAIRS:
        if not hasattr(model, low_name):  # Pinocchio < 4 keeps a single symmetric bound
            continue
        low, up = np.array(getattr(repaired, low_name)), np.array(getattr(repaired, up_name))
        wrong = low > up
        if not np.any(wrong):
            continue
        if repaired is model:
            repaired = pin.Model(model)
        low[wrong] = up[wrong] if rule == "magnitude" else -up[wrong]
        setattr(repaired, low_name, low)
    return repaired


def _unique_frame_names(model: pin.Model) -> pin.Model:
    """Rename the body frames whose name is also another frame's (a link named like its joint).

    ``pinocchio.buildReducedModel`` looks frames up by name and refuses a name that several frames
    share (example-robot-data's ``anymal_c`` names its links like their joints). Such a body frame
    gets the suffix ``_link``; the joint frames, and every frame whose name is unique, keep theirs.

    Returns:
        ``model`` itself when every frame name is unique, else a renamed copy.
    """
    names = [f.name for f in model.frames]
    taken = set(names)
    clash = [
        i
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.BODY and names.count(f.name) > 1
    ]
    if not clash:
        return model
    model = pin.Model(model)
    for i in clash:
        new = f"{names[i]}_link"
        while new in taken:
            new += "_"
        taken.add(new)
        model.frames[i].name = new
    return model


def _reduce(model, visual, collision, keep, q_lock):
    """Lock every joint of ``model`` not in ``keep`` at ``q_lock`` (geometry too, if given)."""
    to_lock = [model.getJointId(nm) for nm in model.names[1:] if nm not in keep]
    if not to_lock:
        return model, visual, collision
    try:
        if visual is not None:
            reduced, (visual, collision) = pin.buildReducedModel(
                model, [visual, collision], to_lock, q_lock
            )
            return reduced, visual, collision
        return pin.buildReducedModel(model, to_lock, q_lock), None, None
    except (RuntimeError, ValueError) as exc:
        raise RobotError(
            f"Pinocchio cannot lock the joints left out of {sorted(keep)} in model "
            f"{model.name!r} ({' '.join(str(exc).split())}); check the model's joint limits and "
            "frame names, or give a URDF without the fault"
        ) from exc


def _from_urdf(path: Path, geometry: bool):
    if not path.is_file():
        raise RobotFileNotFound(f"URDF file {str(path)!r} does not exist; check the path")
    _inspect_urdf(path)
    package_dirs = (str(path.parent), str(path.parent.parent))
    try:
        model = pin.buildModelFromUrdf(str(path))
        visual = collision = None
        if geometry:
            dirs = list(package_dirs)
            visual = pin.buildGeomFromUrdf(
                model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs
            )
            collision = pin.buildGeomFromUrdf(
                model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs
            )
    except (RuntimeError, ValueError) as exc:
        raise RobotError(f"Pinocchio cannot build a model from {str(path)!r}: {exc}") from exc
    return model, visual, collision, path.resolve(), package_dirs


def _from_example_robot_data(name: str, geometry: bool):
    """Load a model of example-robot-data by name (without geometry: the kinematics only, fast)."""
    try:
        import example_robot_data as erd
    except ImportError as exc:  # pragma: no cover - it is a declared dependency
        raise RobotError(
            f"{name!r} is not a file, and example-robot-data is not installed to look it up; "
            "pip install example-robot-data-loaders"
        ) from exc
    if name not in erd.ROBOTS:
        raise RobotError(
            f"{name!r} is neither a URDF file nor a model of example-robot-data; "
            f"models available: {', '.join(sorted(erd.ROBOTS))}"
        )
    cls = erd.ROBOTS[name]
    if getattr(cls, "sdf_filename", "") and not getattr(cls, "urdf_filename", ""):
        if not hasattr(pin, "buildModelFromSdf"):
            raise RobotError(
                f"example-robot-data model {name!r} is described in SDF ({cls.sdf_filename}), and "
                f"this Pinocchio ({pin.__version__}) was built without SDF support; give a URDF "
                "of the robot instead (--urdf FILE.urdf), or install a Pinocchio built with "
                "sdformat"
            )
    if geometry:
        loader = _run_loader(name, cls)
        model, visual, collision = (
            loader.robot.model,
            loader.robot.visual_model,
            loader.robot.collision_model,
        )
        df_path, model_path = loader.df_path, loader.model_path
    else:
        model, df_path, model_path = _example_robot_data_model(name)
        model, visual, collision = pin.Model(model), None, None  # the cached one stays intact
    urdf_path = Path(df_path).resolve()
    package_dirs = (str(Path(model_path).resolve()),)
    return model, visual, collision, urdf_path, package_dirs


def _run_loader(name: str, cls: type):
    """Instantiate an example-robot-data loader; its failures become a :class:`RobotError`."""
    try:
        return cls()
    except (ImportError, OSError, ValueError, RuntimeError, AttributeError, KeyError) as exc:
        raise RobotError(
            f"example-robot-data cannot load model {name!r} ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())}); check the example-robot-data installation, or give "
            "the robot's URDF instead (--urdf FILE.urdf)"
        ) from exc


@functools.lru_cache(maxsize=16)
def _example_robot_data_model(name: str) -> tuple[pin.Model, str, str]:
    """The kinematic and inertial model of an example-robot-data robot, its file and folder.

    A loader that only reads a URDF (most of them) is replaced by what it does to the model:
    build it from the URDF, with a free-flyer root if the robot has one, and read the rotor
    parameters of its SRDF if it uses them; this skips the meshes, which take seconds to load and
    which a simulation without drawing does not need. A loader that changes the model itself
    (``human`` rotates its root, ``talos_legs`` builds a model of its own) is run as it is.
    Do not modify the returned model (it is shared): copy it.
    """
    import example_robot_data as erd
    from example_robot_data.robots_loader import RobotLoader, getModelPath

    cls = erd.ROBOTS[name]
    plain = cls.__init__ is RobotLoader.__init__ and bool(cls.urdf_filename)
    if not plain:
        loader = _run_loader(name, cls)
        return loader.robot.model, loader.df_path, loader.model_path
    relative = str(Path(cls.path) / cls.urdf_subpath / cls.urdf_filename)
    try:
        model_path = cls.model_path or getModelPath(relative)
        df_path = str(Path(model_path) / relative)
        root = pin.JointModelFreeFlyer() if cls.free_flyer else None
        model = (
            pin.buildModelFromUrdf(df_path)
            if root is None
            else pin.buildModelFromUrdf(df_path, root)
        )
        if cls.srdf_filename and cls.has_rotor_parameters:
            srdf = str(Path(model_path) / cls.path / cls.srdf_subpath / cls.srdf_filename)
            pin.loadRotorParameters(model, srdf, False)
            model.armature = np.multiply(
                np.asarray(model.rotorInertia).flat,
                np.square(np.asarray(model.rotorGearRatio).flat),
            )
    except (OSError, ValueError, RuntimeError) as exc:
        raise RobotError(
            f"example-robot-data cannot load model {name!r} ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())}); check the example-robot-data installation, or give "
            "the robot's URDF instead (--urdf FILE.urdf)"
        ) from exc
    return model, df_path, model_path


def _inspect_urdf(path: Path) -> None:
    """Check a URDF's XML and each link's declared inertial before Pinocchio parses it."""
    import yourdfpy
    from lxml import etree

    try:
        etree.parse(str(path))  # strict: yourdfpy would silently recover from broken XML
    except etree.XMLSyntaxError as exc:
        raise RobotError(f"{str(path)!r} is not well-formed XML: {exc}") from exc
    try:
        urdf = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False
        )
    except Exception as exc:  # yourdfpy raises bare exceptions on bad structure
        raise RobotError(f"{str(path)!r} is not a valid URDF: {exc}") from exc
    if urdf.robot is None or not urdf.robot.joints:
        raise RobotError(f"{str(path)!r} defines no joint; an exoskeleton needs revolute joints")
    for link in urdf.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        if inertial.mass is None or not np.isfinite(inertial.mass) or inertial.mass <= 0.0:
            raise RobotError(
                f"link {link.name!r} in {str(path)!r} has mass {inertial.mass}; a link with an "
                "<inertial> needs a positive mass (remove the <inertial> of a massless frame)"
            )
        _check_rotational_inertia(np.asarray(inertial.inertia, dtype=float), f"link {link.name!r}")


def _check_rotational_inertia(inertia: np.ndarray, what: str, strict: bool = True) -> None:
    """Raise unless a 3×3 inertia is symmetric, positive definite and obeys the triangle rule.

    Args:
        inertia: the rotational inertia about the centre of mass [kg·m²].
        what: the body, for messages.
        strict: require positive principal moments; False also accepts zero ones (a point mass,
            as some example-robot-data models give bodies that exopin only ever locks).
    """
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise RobotError(f"{what} has a non-finite or malformed inertia tensor")
    if not np.allclose(inertia, inertia.T, atol=1e-12):
        raise RobotError(f"{what} has a non-symmetric inertia tensor")
    principal = np.linalg.eigvalsh(inertia)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(principal))))
    if principal[0] <= 0.0 if strict else principal[0] < -tol:
        raise RobotError(
            f"{what} has a non-physical inertia: principal moments {principal.tolist()} must all "
            "be positive [kg m^2]; give its link a physical <inertial>, or lock the joint"
        )
    a, b, c = principal
    if a + b < c - tol:
        raise RobotError(
            f"{what} has a non-physical inertia: principal moments {principal.tolist()} violate "
            "the triangle inequality I1 + I2 >= I3"
        )


def _check_inertias(model: pin.Model, label: str, strict: bool = True) -> None:
    """Check each joint's body inertia (``strict``: see :func:`_check_rotational_inertia`)."""
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        if inertia.mass < 0.0 or not np.isfinite(inertia.mass):
            raise RobotError(f"body of joint {model.names[i]!r} in {label} has mass {inertia.mass}")
        if inertia.mass > 0.0:
            _check_rotational_inertia(
                np.array(inertia.inertia), f"body of joint {model.names[i]!r} in {label}", strict
            )


def _check_active_joints(model: pin.Model, label: str) -> None:
    if model.njoints <= 1:
        raise RobotError(f"{label} has no joint left to actuate; keep at least one revolute joint")
    bad = [
        f"{model.names[i]} ({model.joints[i].shortname()})"
        for i in range(1, model.njoints)
        if model.joints[i].shortname() not in _REVOLUTE
    ]
    if bad:
        raise RobotError(
            f"{label}: exopin actuates 1-DOF revolute joints only, but the model has "
            f"{', '.join(bad)}; lock those joints by leaving them out of `joints`"
        )
    M = pin.crba(model, model.createData(), pin.neutral(model))
    if np.linalg.eigvalsh(0.5 * (M + M.T))[0] <= 0.0:
        raise RobotError(
            f"{label}: the joint-space inertia matrix is singular at the neutral pose; some "
            "active joint moves no mass (give its child link an <inertial>)"
        )
