"""A Meshcat replay (``replay_<controller>.html``) renders in headless Chromium: a scene.

Chromium is the Debian package ``chromium`` (``/usr/bin/chromium``); the tests skip,
saying so, when it is absent. The flags keep it off the network and out of the user's
profile. WebGL runs on the software rasteriser (``--disable-gpu``).
"""

import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from matplotlib.image import imread

from avic_drake.visualization import CHROMIUM, ScreenshotHtml

DOCS_SCREENSHOT = pathlib.Path(__file__).resolve().parents[1] / "docs" / "replay_screenshot.png"
#: Simulated time of the cell run [s]: the pad touches the panel at about 3.15 s.
CELL_DURATION = 3.5
#: Colours of the models' parts (``models/*.sdf``), as RGB in 0..1.
SUPPORT_ROBOT_ORANGE = (0.96, 0.68, 0.08)
MILLING_ROBOT_BLUE = (0.12, 0.32, 0.72)
PAD_ORANGE = (1.0, 0.35, 0.0)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium (apt: chromium)"),
]


def screenshot(html: pathlib.Path, png: pathlib.Path, profile: pathlib.Path) -> np.ndarray:
    """Opens ``html`` in headless Chromium (``ScreenshotHtml``), writes ``png``; its RGB."""
    completed = ScreenshotHtml(html, png, profile)
    assert png.exists(), f"chromium wrote no screenshot:\n{completed.stderr[-2000:]}"
    return imread(png)[..., :3]


def colour_fraction(image: np.ndarray, rgb: tuple[float, float, float], *, tol: float) -> float:
    """Fraction of saturated pixels whose hue is within ``tol`` (of a turn) of ``rgb``'s.

    Comparing hue only makes lit and shaded faces of a part count alike.
    """
    target = rgb_to_hsv(np.asarray(rgb))[0]
    hsv = rgb_to_hsv(np.clip(image, 0.0, 1.0))
    distance = np.abs((hsv[..., 0] - target + 0.5) % 1.0 - 0.5)
    return float(((distance < tol) & (hsv[..., 1] > 0.5) & (hsv[..., 2] > 0.2)).mean())


def distinct_colours(image: np.ndarray) -> int:
    return len(np.unique((image * 255).astype(np.uint8).reshape(-1, 3), axis=0))


def test_a_small_meshcat_scene_renders(tmp_path):
    """The renderer itself: StaticHtml of a recorded two-shape scene shows both shapes."""
    from pydrake.geometry import Box, Meshcat, Rgba, Sphere
    from pydrake.math import RigidTransform

    meshcat = Meshcat()
    meshcat.SetObject("box", Box(0.4, 0.3, 0.2), Rgba(*SUPPORT_ROBOT_ORANGE, 1.0))
    meshcat.SetObject("sphere", Sphere(0.15), Rgba(*MILLING_ROBOT_BLUE, 1.0))
    meshcat.StartRecording(frames_per_second=10)
    for k in range(5):
        meshcat.SetTransform("sphere", RigidTransform([0.4, 0.0, 0.1 + 0.05 * k]), 0.1 * k)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    html = tmp_path / "replay.html"
    html.write_text(meshcat.StaticHtml())
    image = screenshot(html, tmp_path / "shot.png", tmp_path / "profile")
    assert distinct_colours(image) > 500
    assert colour_fraction(image, SUPPORT_ROBOT_ORANGE, tol=0.03) > 1e-3
    assert colour_fraction(image, MILLING_ROBOT_BLUE, tol=0.03) > 1e-3


def _cell_replay(output: pathlib.Path) -> pathlib.Path:
    """replay_AVIC.html of a short ``avic-drake run trimming_cell``, run as a user runs it:
    in a process of its own, which has ended before the page is opened."""
    command = [sys.executable, "-m", "avic_drake.cli", "run", "trimming_cell"]
    command += ["--duration", str(CELL_DURATION), "--output", str(output)]
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    return output / "replay_AVIC.html"


def test_trimming_cell_replay_renders(tmp_path):
    """A trimming-cell replay_AVIC.html shows the cell: robots in their colours, not blank."""
    html = _cell_replay(tmp_path / "run")
    assert html.stat().st_size > 100_000  # the meshcat bundle is inlined
    png = tmp_path / "replay.png"
    image = screenshot(html, png, tmp_path / "profile")
    assert distinct_colours(image) > 1000, "the page looks blank"
    # The support robots fill a good part of the default view; the milling robot is
    # mostly hidden behind the panel and the pad is a few pixels at this distance.
    assert colour_fraction(image, SUPPORT_ROBOT_ORANGE, tol=0.03) > 1e-2, "no support robot"
    assert colour_fraction(image, MILLING_ROBOT_BLUE, tol=0.03) > 1e-5, "no milling robot"
    # The README's screenshot is refreshed on request only: a test run leaves the tree clean.
    if os.environ.get("AVIC_DRAKE_UPDATE_DOCS"):
        shutil.copyfile(png, DOCS_SCREENSHOT)


def test_the_checks_reject_a_page_without_a_scene(tmp_path):
    html = tmp_path / "error.html"
    html.write_text("<html><body><h1>404 Not Found</h1></body></html>")
    image = screenshot(html, tmp_path / "shot.png", tmp_path / "profile")
    assert distinct_colours(image) < 500
    assert colour_fraction(image, SUPPORT_ROBOT_ORANGE, tol=0.03) == 0.0
