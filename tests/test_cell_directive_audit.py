"""The trimming cell's model directives and inner-loop margin (an audit, section E): a NaN or
huge weld pose, a non-finite frame pose, a random distribution or a joint-limit margin that
leaves a joint no range is refused at load by ``check`` (and so by ``run``) with exit 2 and
one line naming the directive, the field and the value; none reaches Drake, numpy or the
reachability check. Check-only: every case is refused before anything is analysed."""

import pathlib

import pytest
from cli_helpers import refused

from avic_drake import cli
from avic_drake.cell.models import (
    MAX_DIRECTIVE_TRANSLATION,
    CheckCellModels,
    CheckJointLimitMargin,
    ModelError,
)
from avic_drake.cell.names import CELL_DIRECTIVES_URL

# The packaged models; the copies written below keep their package:// URLs, which resolve
# through the package avic_drake registers wherever the directives file lives.
MODELS = pathlib.Path(cli.__file__).parent / "models"

SUPPORT_1_TRANSLATION = "translation: [0.0, -1.15, 0.0]"
SUPPORT_1_ROTATION = "rotation: !Rpy { deg: [0.0, 0.0, 90.0] }"
SUPPORT_1_WELD = "directives[3] (add_weld world -> support_robot_1::base_link)"


def _directives(tmp_path: pathlib.Path, old: str, new: str) -> pathlib.Path:
    text = (MODELS / "cell.dmd.yaml").read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "cell_edited.dmd.yaml"
    path.write_text(text.replace(old, new))
    return path


def _check(directives: pathlib.Path) -> list:
    return ["check", "trimming_cell", "--set", f"environment.directives={directives}"]


def test_a_nan_weld_rotation_is_refused_naming_the_weld(capsys, tmp_path) -> None:
    # It passed check and stopped the run in Drake: "NaN is detected during Symbolic
    # computation.", naming neither the directive nor the field.
    path = _directives(tmp_path, SUPPORT_1_ROTATION, "rotation: !Rpy { deg: [.nan, 0.0, 90.0] }")
    line = refused(
        capsys, _check(path), str(path), SUPPORT_1_WELD, "X_PC.rotation", "[nan, 0.0, 90.0]"
    )
    assert "Symbolic" not in line


def test_a_huge_weld_translation_is_refused_naming_the_weld(capsys, tmp_path) -> None:
    # It overflowed numpy in IK and was blamed on reachability.
    path = _directives(tmp_path, SUPPORT_1_TRANSLATION, "translation: [1.0e+300, -1.15, 0.0]")
    line = refused(
        capsys,
        _check(path),
        SUPPORT_1_WELD,
        "X_PC.translation",
        f"+-{MAX_DIRECTIVE_TRANSLATION:g} m",
        "[1e+300, -1.15, 0.0]",
    )
    assert "reach" not in line
    inf = _directives(tmp_path, SUPPORT_1_TRANSLATION, "translation: [0.0, -.inf, 0.0]")
    refused(capsys, _check(inf), SUPPORT_1_WELD, "X_PC.translation must be finite", "-inf")


@pytest.mark.parametrize("margin", ["10", "1e300", "1.9635"])
def test_a_joint_limit_margin_leaving_no_joint_range_is_refused(capsys, margin) -> None:
    # It was reported as "milling_robot cannot reach the trim path at s = 0.00 ...".
    field = "environment.inner_loop.joint_limit_margin"
    line = refused(
        capsys,
        ["check", "trimming_cell", "--set", f"{field}={margin}"],
        f"{field} = {float(margin):g} rad",
        "joint_2",
        "half its range, 1.963",
    )
    assert "reach" not in line


def test_the_margin_bound_is_half_the_narrowest_joint_range() -> None:
    CheckJointLimitMargin(CELL_DIRECTIVES_URL, 0.02, "margin")  # the default
    CheckJointLimitMargin(CELL_DIRECTIVES_URL, 1.96, "margin")  # joint_2: [-pi/2, 3 pi/4]
    with pytest.raises(ModelError, match="support_robot_1's joint_2"):
        CheckJointLimitMargin(CELL_DIRECTIVES_URL, 1.97, "margin")
    CheckCellModels(str(MODELS / "cell_flexible.dmd.yaml"))
    CheckJointLimitMargin(str(MODELS / "cell_flexible.dmd.yaml"), 0.02, "margin")


@pytest.mark.parametrize(
    ("old", "new", "needles"),
    [
        (  # an added frame's pose, a field the audit did not try
            "directives:\n",
            "directives:\n- add_frame:\n    name: marker\n    X_PF:\n      base_frame: world\n"
            "      translation: [0.0, .nan, 0.0]\n",
            ("directives[0] (add_frame marker)", "X_PF.translation must be finite", "nan"),
        ),
        (
            SUPPORT_1_ROTATION,
            "rotation: !AngleAxis { angle_deg: .inf, axis: [0, 0, 1] }",
            (SUPPORT_1_WELD, "X_PC.rotation (!AngleAxis angle_deg) must be finite", "inf"),
        ),
        (  # Drake normalised the zero axis silently into a rotation that is not one
            SUPPORT_1_ROTATION,
            "rotation: !AngleAxis { angle_deg: 90, axis: [0, 0, 0] }",
            (SUPPORT_1_WELD, "X_PC.rotation (!AngleAxis axis)", "nonzero", "[0.0, 0.0, 0.0]"),
        ),
        (
            "    name: support_robot_1\n",
            "    name: support_robot_1\n    default_joint_positions: {joint_1: [.nan]}\n",
            ("directives[2] (add_model support_robot_1)", "default_joint_positions.joint_1"),
        ),
        (
            "    name: workpiece\n",
            "    name: workpiece\n"
            "    default_free_body_pose: {panel: {translation: [.inf, 0, 0]}}\n",
            ("(add_model workpiece)", "default_free_body_pose.panel.translation", "inf"),
        ),
        (  # Drake's directive loader aborted the process on it (a failed DRAKE_DEMAND)
            SUPPORT_1_TRANSLATION,
            "translation: !UniformVector { min: [0, -1.2, 0], max: [0, -1.1, 0] }",
            ("directives[3].add_weld.X_PC.translation", "!UniformVector", "random"),
        ),
    ],
    ids=[
        "add_frame-nan",
        "angle-inf",
        "axis-zero",
        "joint-nan",
        "free-body-inf",
        "random",
    ],
)
def test_other_directive_poses_are_checked_too(capsys, tmp_path, old, new, needles) -> None:
    path = _directives(tmp_path, old, new)
    refused(capsys, _check(path), str(path), *needles)


def test_a_bad_pose_in_a_nested_directives_file_names_that_file(capsys, tmp_path) -> None:
    nested = _directives(tmp_path, SUPPORT_1_ROTATION, "rotation: !Rpy { deg: [0, .nan, 0] }")
    outer = tmp_path / "outer.dmd.yaml"
    outer.write_text(f"directives:\n- add_directives:\n    file: file://{nested}\n")
    refused(capsys, _check(outer), str(nested), SUPPORT_1_WELD, "X_PC.rotation")


def test_a_far_but_finite_weld_still_loads(tmp_path) -> None:
    # Within the bound: left to the reachability check (tests/test_cell.py).
    CheckCellModels(str(_directives(tmp_path, SUPPORT_1_TRANSLATION, "translation: [0, -3.5, 0]")))
