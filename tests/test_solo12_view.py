"""Every robot can be viewed: Solo12's package:// meshes are found for the live viewer,
replays and HTML export, and it renders in a real browser."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from browser import load_rgb, require_chromium, screenshot
from commandline import run_cli

from gripwalk.model.legs import solo12_urdf_path
from gripwalk.model.robot import load_robot, mesh_package_dirs
from gripwalk.viz import meshcat_viewer as mv
from gripwalk.viz import viewer_style as vs


def test_the_package_folders_of_solo12_hold_its_meshes():
    urdf = solo12_urdf_path()
    meshes = [
        line.split('filename="package://')[1].split('"')[0]
        for line in urdf.read_text().splitlines()
        if 'filename="package://' in line
    ]
    assert meshes, "Solo12's URDF names no package:// mesh"
    dirs = [Path(d) for d in mesh_package_dirs(urdf)]
    for mesh in set(meshes):
        assert any((d / mesh).is_file() for d in dirs), mesh


def test_the_viewer_loads_solo12_with_its_meshes():
    viewer = mv.Viewer(load_robot(robot="solo12"), server=False)
    meshes = [obj.meshPath for obj in viewer.visual_model.geometryObjects]
    assert len(meshes) >= 13 and all(Path(m).is_file() for m in meshes)


@pytest.fixture(scope="module")
def solo12_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("solo12")
    flags = ["--robot", "solo12", "--cycles", "1", "--dt", "1e-3", "--settle-time", "0"]
    out = run_cli("simulate", *flags, "-o", "solo.npz", cwd=folder)
    assert out.returncode == 0, out.stderr
    return folder / "solo.npz"


def test_a_solo12_result_exports_as_html(solo12_run):
    out = run_cli("view", solo12_run.name, "--html", "solo.html", cwd=solo12_run.parent)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "standalone HTML written to solo.html"
    assert (solo12_run.parent / "solo.html").stat().st_size > 1_000_000  # the meshes are in


def robot_grey(rgb: np.ndarray) -> int:
    """Pixels of Solo12's light grey links (not the page's background, not the terrain),
    above the legend box at the bottom of the page."""
    bg = np.round(np.asarray(vs.BACKGROUND) * 255).astype(int)
    rgb = rgb[: int(rgb.shape[0] * 0.85)].copy()
    rgb[:30, -260:] = bg  # meshcat's "Open Controls" bar
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    not_background = np.abs(rgb - bg).max(axis=-1) > 12
    neutral = (np.abs(r - g) < 12) & (np.abs(g - b) < 12) & (r > 120)
    return int((not_background & neutral).sum())


@pytest.mark.browser
def test_solo12_renders_in_the_browser(solo12_run, tmp_path):
    chromium = require_chromium()
    page = tmp_path / "solo.html"
    out = run_cli("view", str(solo12_run), "--html", str(page), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    shot = screenshot(chromium, f"{page.as_uri()}#t=1.0", tmp_path / "solo.png", budget_ms=1500)
    grey = robot_grey(load_rgb(shot))
    print(f"screenshot {shot}: {grey} robot pixels")
    assert grey > 5000, f"no Solo12 in {shot}: {grey} light grey pixels"
