"""Robot trimming cell models: package registration, directives loading and home poses.

The SDFormat models live in ``<repo>/models`` (package ``avic_drake_models``):
``support_robot.sdf`` (instantiated as ``support_robot_1`` / ``support_robot_2``),
``milling_robot.sdf``, ``workpiece.sdf`` (fixture + panel) and ``cell.dmd.yaml``.
"""

from __future__ import annotations

import pathlib

import numpy as np
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    ModelInstanceInfo,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import MultibodyPlant

PACKAGE_NAME = "avic_drake_models"
MODELS_DIR: pathlib.Path = pathlib.Path(__file__).resolve().parents[2] / "models"
CELL_DIRECTIVES_URL = f"package://{PACKAGE_NAME}/cell.dmd.yaml"

SUPPORT_ROBOTS: tuple[str, ...] = ("support_robot_1", "support_robot_2")
MILLING_ROBOT = "milling_robot"
WORKPIECE = "workpiece"
ROBOTS: tuple[str, ...] = (*SUPPORT_ROBOTS, MILLING_ROBOT)
ROBOT_JOINTS: tuple[str, ...] = tuple(f"joint_{i}" for i in range(1, 7))

PANEL_HINGE = "panel_hinge"
PANEL_HINGE_STIFFNESS = 45.0  # N m/rad (RevoluteSpring on panel_hinge)
PANEL_HINGE_DAMPING = 0.5  # N m s/rad
SUPPORT_POINTS: tuple[str, ...] = ("support_point_1", "support_point_2")
TRIM_START, TRIM_END = "trim_start", "trim_end"
PAD_TIP, FT_SENSOR_FRAME, FT_SENSOR_WELD = "pad_tip", "ft_sensor_frame", "ft_sensor_weld"
TOOL_TIP = "tool_tip"

# Home joint positions [rad] (joint_1..joint_6), keyed by model instance name.  At home the
# pad / tool points at the panel with its axis along the approach direction, well clear of it:
#   support_robot_1: pad_tip ~(0.00, -0.35, 0.90) m, +z along +y (347 mm before the face);
#   support_robot_2: pad_tip ~(0.11, -0.30, 0.90) m, +z along +y (300 mm before the face);
#   milling_robot:   tool_tip ~(0.00, +0.24, 0.93) m, +z along -y (240 mm off the milling face).
HOME_POSITIONS: dict[str, np.ndarray] = {
    "support_robot_1": np.deg2rad([0.0, -30.0, 60.0, 0.0, -30.0, 0.0]),
    "support_robot_2": np.deg2rad([20.0, -8.0, 44.0, 63.0, -59.0, 0.0]),
    "milling_robot": np.deg2rad([0.0, -35.0, 60.0, 0.0, -25.0, 0.0]),
}


class ModelError(RuntimeError):
    """A model file (SDFormat, directives or package) could not be found or parsed."""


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


def LoadCellModels(
    plant: MultibodyPlant, directives_file: str = CELL_DIRECTIVES_URL
) -> list[ModelInstanceInfo]:
    """Adds the cell (or any directives file, URL or path) to the unfinalized ``plant``.

    Raises ModelError with a one-line message naming the file on any failure (missing file,
    malformed YAML/XML, unknown package URI, ...).
    """
    parser = Parser(plant)
    ConfigureParser(parser)
    path = _ResolveFile(parser, str(directives_file))
    if not path.is_file():
        raise ModelError(f"{directives_file}: model directives file not found")
    try:
        directives = LoadModelDirectives(str(path))
        return ProcessModelDirectives(directives, plant, parser)
    except (RuntimeError, ValueError, OSError) as err:
        message = _FirstLine(err)
        if path.name not in message:
            message = f"{path}: {message}"
        error = ModelError(message)
        error.drake_message = str(err)
        raise error from None
