"""Loading the cell's models: the package, the directives, and per-robot control plants.

The SDFormat models live in ``models/`` at the top of the repository and ship in the wheel
as ``avic_drake/models`` (package data; a symlink in the source tree), found through the
installed package with importlib.resources. They form the Drake package
``avic_drake_models``: ``support_robot.sdf`` (instantiated as ``support_robot_1`` /
``support_robot_2``), ``milling_robot.sdf``, ``workpiece.sdf`` (fixture + panel) and
``cell.dmd.yaml``. A robot's control plant (gravity compensation, differential IK, IK) is
built from the model file the directives load for it, so a changed directives file changes
the control plants too.
"""

from __future__ import annotations

import functools
import importlib.resources
import pathlib

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import (
    FlattenModelDirectives,
    LoadModelDirectives,
    ModelDirectives,
    ModelInstanceInfo,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex

from avic_drake.cell.names import CELL_DIRECTIVES_URL, PACKAGE_NAME, ROBOTS, WORKPIECE
from avic_drake.errors import ConfigError
from avic_drake.yaml_strict import Tagged, check_input_file, parse, read_text

#: The models folder of the installed package (``models/`` of the source tree).
MODELS_DIR: pathlib.Path = pathlib.Path(str(importlib.resources.files("avic_drake") / "models"))


class ModelError(ConfigError):
    """A model file (SDFormat, directives or package) could not be found or parsed."""


#: Largest magnitude of any coordinate of a directive's translation (a weld's X_PC, a
#: frame's X_PF, a default free-body pose) [m]. The cell is about 2.5 m across (robot bases
#: at |y| <= 1.25 m, reach about 1 m): a robot welded 10 m away reaches nothing, while a
#: weld at 1e300 m overflowed numpy in IK and was reported as unreachable (an audit).
MAX_DIRECTIVE_TRANSLATION = 10.0

#: Drake's random-distribution tags (drake/common/schema/stochastic.h, rotation.h). Drake's
#: directive loader aborts the process (a failed DRAKE_DEMAND, no exception) on one in a
#: weld's X_PC, so they are refused before it reads the file; the cell's poses are fixed.
_DISTRIBUTION_TAGS = frozenset(
    {"Gaussian", "GaussianVector", "Uniform", "UniformDiscrete", "UniformVector"}
)


def _FirstLine(err: BaseException) -> str:
    lines = str(err).strip().splitlines()
    return lines[0] if lines else type(err).__name__


def ConfigureParser(parser: Parser, models_dir: pathlib.Path | str = MODELS_DIR) -> None:
    """Registers ``models_dir/package.xml`` as package ``avic_drake_models`` in ``parser``."""
    models_dir = pathlib.Path(models_dir)
    package_xml = models_dir / "package.xml"
    if not package_xml.is_file():
        raise ModelError(f"{package_xml}: package.xml not found (models dir '{models_dir}')")
    package_map = parser.package_map()
    if package_map.Contains(PACKAGE_NAME):
        if pathlib.Path(package_map.GetPath(PACKAGE_NAME)).resolve() == models_dir.resolve():
            return
        package_map.Remove(PACKAGE_NAME)
    try:
        package_map.AddPackageXml(str(package_xml))
    except RuntimeError as err:
        raise ModelError(f"{package_xml}: {_FirstLine(err)}") from None


def _ResolveFile(parser: Parser, url_or_path: str) -> pathlib.Path:
    if url_or_path.startswith(("package://", "file://")):
        try:
            return pathlib.Path(parser.package_map().ResolveUrl(url_or_path))
        except RuntimeError as err:
            raise ModelError(f"{url_or_path}: {_FirstLine(err)}") from None
    return pathlib.Path(url_or_path)


def _ModelErrorOf(err: BaseException, path: pathlib.Path) -> ModelError:
    """A one-line ModelError naming ``path`` for Drake's ``err`` (its full text kept)."""
    message = _FirstLine(err)
    if path.name not in message:
        message = f"{path}: {message}"
    error = ModelError(message)
    error.drake_message = str(err)
    return error


def _CheckFile(path: pathlib.Path, url_or_path: str, what: str) -> None:
    """ModelError unless ``path`` (``url_or_path`` resolved) is a regular file within
    MAX_INPUT_BYTES: Drake would read a device such as /dev/zero without end and block on a
    named pipe."""
    if not path.exists():
        raise ModelError(f"{url_or_path}: {what} not found")
    check_input_file(path, error=ModelError, what=f"a {what}")


def _CheckedDirectives(
    parser: Parser, url_or_path: str, seen: frozenset[pathlib.Path] = frozenset()
) -> ModelDirectives:
    """The directives of ``url_or_path``; it, every nested directives file and every model
    file they add checked (:func:`_CheckFile`) before Drake opens it."""
    path = _ResolveFile(parser, url_or_path)
    _CheckFile(path, url_or_path, "model directives file")
    document = parse(read_text(path, error=ModelError), str(path), error=ModelError)
    _CheckNoDistributions(document, path)
    try:
        directives = LoadModelDirectives(str(path))
    except (RuntimeError, ValueError, OSError) as err:
        raise _ModelErrorOf(err, path) from None
    seen = seen | {path.resolve()}
    for index, directive in enumerate(directives.directives):
        _CheckDirectiveValues(directive, f"{path}: {_DirectiveName(directive, index)}")
        try:
            if directive.add_model:
                url = directive.add_model.file
                _CheckFile(_ResolveFile(parser, url), url, "model file")
            if directive.add_directives:
                url = directive.add_directives.file
                nested = _ResolveFile(parser, url)
                if nested.exists() and nested.resolve() in seen:
                    raise ModelError(f"add_directives {url} includes itself (a loop)")
                _CheckedDirectives(parser, url, seen)
        except ModelError as err:
            if path.name in str(err):
                raise
            raise ModelError(f"{path}: {err}") from None
    return directives


def _CheckNoDistributions(document: object, path: pathlib.Path) -> None:
    """ModelError naming the key path of the first random-distribution tag in a parsed
    directives file (see _DISTRIBUTION_TAGS)."""
    stack = [(document, "")]
    while stack:
        node, where = stack.pop()
        if isinstance(node, Tagged):
            if node.tag in _DISTRIBUTION_TAGS:
                raise ModelError(
                    f"{path}: {where or 'the document'}: !{node.tag} is a random distribution; the "
                    "cell's model directives must give fixed poses and positions"
                )
            stack.append((node.value, where))
        elif isinstance(node, dict):
            stack.extend((v, f"{where}.{k}" if where else str(k)) for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(node))


def _DirectiveName(directive, index: int) -> str:
    """``directives[i]`` and what the directive adds, for messages."""
    if directive.add_weld:
        weld = directive.add_weld
        return f"directives[{index}] (add_weld {weld.parent} -> {weld.child})"
    if directive.add_frame:
        return f"directives[{index}] (add_frame {directive.add_frame.name})"
    if directive.add_model:
        return f"directives[{index}] (add_model {directive.add_model.name})"
    return f"directives[{index}]"


def _Numbers(value: object) -> np.ndarray:
    """The float array of a schema value (a number, an array, or a Deterministic one)."""
    return np.atleast_1d(np.asarray(getattr(value, "value", value), dtype=float))


def _Text(values: np.ndarray) -> str:
    return str([float(v) for v in values]) if values.size > 1 else str(float(values[0]))


def _CheckTransform(transform, where: str) -> None:
    """ModelError unless the schema Transform is fixed, its translation finite and within
    MAX_DIRECTIVE_TRANSLATION, and its rotation finite: Drake reported a NaN as 'NaN is
    detected during Symbolic computation.' only when the run built its plant, and a huge
    translation as an unreachable support point (an audit)."""
    if not transform.IsDeterministic():
        raise ModelError(f"{where}: is a random distribution; give a fixed pose")
    translation = _Numbers(transform.translation)
    if not np.all(np.isfinite(translation)):
        raise ModelError(f"{where}.translation must be finite [m], got {_Text(translation)}")
    if np.max(np.abs(translation)) > MAX_DIRECTIVE_TRANSLATION:
        raise ModelError(
            f"{where}.translation must be within +-{MAX_DIRECTIVE_TRANSLATION:g} m in each "
            f"coordinate (the cell is about 2.5 m across), got {_Text(translation)}"
        )
    rotation = transform.rotation.value
    kind = type(rotation).__name__
    if kind == "Rpy":
        deg = _Numbers(rotation.deg)
        if not np.all(np.isfinite(deg)):
            raise ModelError(f"{where}.rotation (!Rpy deg) must be finite [deg], got {_Text(deg)}")
    elif kind == "AngleAxis":
        angle, axis = _Numbers(rotation.angle_deg), _Numbers(rotation.axis)
        if not np.all(np.isfinite(angle)):
            raise ModelError(
                f"{where}.rotation (!AngleAxis angle_deg) must be finite [deg], got {_Text(angle)}"
            )
        if not (np.all(np.isfinite(axis)) and np.linalg.norm(axis) > 0):
            raise ModelError(
                f"{where}.rotation (!AngleAxis axis) must be a finite, nonzero vector, got "
                f"{_Text(axis)}"
            )


def _CheckDirectiveValues(directive, where: str) -> None:
    """ModelError naming the directive (``where``), the field and the value of the first
    pose or joint position that is not finite or out of bounds (see _CheckTransform)."""
    if directive.add_weld and directive.add_weld.X_PC is not None:
        _CheckTransform(directive.add_weld.X_PC, f"{where}: X_PC")
    if directive.add_frame:
        _CheckTransform(directive.add_frame.X_PF, f"{where}: X_PF")
    if directive.add_model:
        model = directive.add_model
        for joint, positions in model.default_joint_positions.items():
            values = _Numbers(positions)
            if not np.all(np.isfinite(values)):
                raise ModelError(
                    f"{where}: default_joint_positions.{joint} must be finite, got {_Text(values)}"
                )
        for body, pose in model.default_free_body_pose.items():
            _CheckTransform(pose, f"{where}: default_free_body_pose.{body}")


def CheckJointLimitMargin(directives_file: str, margin: float, field: str) -> None:
    """ModelError unless ``margin`` [rad or m] (InnerLoopParams.joint_limit_margin) is less
    than half of every robot joint's position range: differential IK and IK keep the margin
    from both limits, so a larger one leaves a joint no range at all, which was reported as
    the trim path being unreachable (an audit)."""
    narrowest = None
    for robot in ROBOTS:
        plant = MakeRobotControlPlant(str(directives_file), robot, RigidTransform())
        lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
        for index in range(plant.num_joints()):
            joint = plant.get_joint(JointIndex(index))
            if joint.num_positions() != 1:
                continue
            low, high = lower[joint.position_start()], upper[joint.position_start()]
            if np.isfinite(low) and np.isfinite(high):
                half = (high - low) / 2
                if narrowest is None or half < narrowest[0]:
                    narrowest = (half, robot, joint.name(), low, high)
    if narrowest is not None and not margin < narrowest[0]:
        half, robot, joint, low, high = narrowest
        raise ModelError(
            f"{field} = {margin:g} rad leaves no position range to {robot}'s {joint} (limits "
            f"[{low:.4g}, {high:.4g}]): it must be less than half its range, {half:.4g}"
        )


def LoadCellModels(
    plant: MultibodyPlant, directives_file: str = CELL_DIRECTIVES_URL
) -> list[ModelInstanceInfo]:
    """Adds the cell (or any directives file, URL or path) to the unfinalized ``plant``.

    Raises ModelError with a one-line message naming the file on any failure (missing file,
    not a regular file, malformed YAML/XML, unknown package URI, ...).
    """
    parser = Parser(plant)
    ConfigureParser(parser)
    directives = _CheckedDirectives(parser, str(directives_file))
    path = _ResolveFile(parser, str(directives_file))
    try:
        return ProcessModelDirectives(directives, plant, parser)
    except (RuntimeError, ValueError, OSError) as err:
        raise _ModelErrorOf(err, path) from None


def _DirectiveModels(directives_file: str) -> dict[str, str]:
    """Model instance name -> model file (URL or path) of every add_model directive."""
    parser = Parser(MultibodyPlant(0.0))
    ConfigureParser(parser)
    directives = _CheckedDirectives(parser, str(directives_file))
    path = _ResolveFile(parser, str(directives_file))
    try:
        directives = FlattenModelDirectives(directives, parser.package_map())
    except (RuntimeError, ValueError, OSError) as err:
        raise ModelError(f"{path}: {_FirstLine(err)}") from None
    return {d.add_model.name: d.add_model.file for d in directives.directives if d.add_model}


def CheckCellModels(directives_file: str, field: str = "directives") -> None:
    """ModelError unless the directives (nested ``add_directives`` included) add every model
    instance the cell builds on (``names.WORKPIECE`` and ``names.ROBOTS``), naming the first
    missing one, ``field`` and the file: the builder would otherwise stop in Drake."""
    models = _DirectiveModels(directives_file)
    for name in (WORKPIECE, *ROBOTS):
        if name not in models:
            has = ", ".join(repr(n) for n in models) or "none"
            raise ModelError(
                f"{field} = {directives_file}: adds no model instance named {name!r}, which "
                f"the cell needs (it adds {has}; needed: {', '.join((WORKPIECE, *ROBOTS))})"
            )


@functools.lru_cache(maxsize=32)
def RobotModelFile(directives_file: str, robot: str) -> str:
    """The model file the directives load as ``robot``; ModelError if they load none."""
    models = _DirectiveModels(directives_file)
    if robot not in models:
        raise ModelError(
            f"{directives_file}: no add_model named {robot!r} (has {', '.join(models)})"
        )
    return models[robot]


def MakeRobotControlPlant(directives_file: str, robot: str, X_WB: RigidTransform) -> MultibodyPlant:
    """A continuous plant holding ``robot`` alone, from the model file the directives load
    for it, with its base welded at X_WB.

    Parsed once per process: the finalized plant is cached per (directives, robot, X_WB, the
    model file's modification time) and shared, read-only, by every diagram (gravity
    compensation, differential IK and IK only read it and keep their own contexts). Without
    the cache a cell build parsed the robot SDFs 24 times (about 0.8 s; benchmarks/CELL.md).
    """
    url = RobotModelFile(str(directives_file), robot)
    parser = Parser(MultibodyPlant(0.0))
    ConfigureParser(parser)
    try:
        stamp = _ResolveFile(parser, url).stat().st_mtime_ns
    except (ModelError, OSError):
        stamp = None  # parsing below reports the error
    pose = tuple(X_WB.GetAsMatrix4().ravel().tolist())
    return _CachedControlPlant(str(directives_file), robot, pose, url, stamp)


@functools.lru_cache(maxsize=64)
def _CachedControlPlant(
    directives_file: str, robot: str, pose: tuple, url: str, stamp: int | None
) -> MultibodyPlant:
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    ConfigureParser(parser)
    try:
        if url.startswith(("package://", "file://")):
            (model,) = parser.AddModels(url=url)
        else:
            (model,) = parser.AddModels(file_name=url)
    except RuntimeError as err:
        raise ModelError(f"{url}: {_FirstLine(err)}") from None
    X_WB = RigidTransform(np.asarray(pose).reshape(4, 4))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", model), X_WB)
    plant.Finalize()
    return plant
