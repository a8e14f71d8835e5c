"""Headless Chromium for the viewer's browser tests: find it, screenshot a page, read the pixels.

Chromium is Debian's ``/usr/bin/chromium`` (``apt-get install chromium``), run
with the flags that render WebGL in software here (SwiftShader). With
``CI=true`` in the environment a missing Chromium fails the tests; elsewhere
they are skipped. ``GRIPWALK_CHROMIUM`` names another executable.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "/usr/bin/chromium")
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)


def in_ci() -> bool:
    """Whether the environment says this is CI (``CI=true``)."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def find_chromium() -> str | None:
    """Path of a Chromium executable (``$GRIPWALK_CHROMIUM`` if set), or None."""
    chosen = os.environ.get("GRIPWALK_CHROMIUM")
    if chosen:
        return shutil.which(chosen)
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def require_chromium() -> str:
    """The Chromium executable; fails under CI, skips elsewhere, when there is none."""
    path = find_chromium()
    if path is None:
        message = "headless Chromium is missing (apt-get install chromium)"
        if in_ci():
            pytest.fail(f"CI=true: {message}; the browser tests must run in CI")
        pytest.skip(message)
    return path


def screenshot(
    chromium: str,
    url: str,
    out: Path,
    size: tuple[int, int] = (800, 600),
    budget_ms: int = 3000,
    timeout: float = 120.0,
) -> Path:
    """Render ``url`` in headless Chromium (fresh profile) and write a PNG screenshot."""
    out = Path(out)
    out.unlink(missing_ok=True)
    # (Chromium's helper processes may still write to the profile as it exits: the
    # folder goes when they are done, not as a failure of the test)
    with tempfile.TemporaryDirectory(
        prefix="gripwalk-chromium-", ignore_cleanup_errors=True
    ) as profile:
        args = [
            chromium,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={out}",
            url,
        ]
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0 or not out.is_file():
        raise AssertionError(
            f"chromium failed on {url} (exit code {proc.returncode}): {proc.stderr[-2000:]}"
        )
    return out


def load_rgb(path: Path) -> np.ndarray:
    """The image as an (H, W, 3) integer array."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB")).astype(int)


@dataclass
class Pixels:
    """Pixel counts of the colour classes of a viewer screenshot."""

    size: int
    not_background: int
    terrain: int
    terrain_shades: int
    robot_blue: int
    robot_orange: int
    green: int
    yellow: int
    red: int
    magenta: int
    cyan: int
    yellow_centroid: tuple[float, float] | None

    @property
    def not_background_fraction(self) -> float:
        return self.not_background / self.size

    @property
    def terrain_fraction(self) -> float:
        return self.terrain / self.size


def classify(rgb: np.ndarray, background: tuple[float, float, float]) -> Pixels:
    """Count the pixels of each colour the viewer draws.

    The meshcat control bar (top right, dark) is left out. Classes: the terrain's
    greys and browns (R > G > B, a little saturated); the URDF's blue and orange
    links; the gripper markers' green, yellow and red; the force arrows' magenta; the
    support polygon's cyan.
    """
    rgb = rgb.copy()
    h, w, _ = rgb.shape
    bg = np.round(np.asarray(background) * 255).astype(int)
    rgb[:30, w - 260 :] = bg  # meshcat's "Open Controls" bar
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    not_background = np.abs(rgb - bg).max(axis=-1) > 12
    terrain = (r > g) & (g > b) & (r - b >= 15) & (r - b <= 90) & (r > 50) & not_background
    shades = np.unique((r[terrain] + g[terrain] + b[terrain]) // 24).size
    yellow = (r > 200) & (g > 170) & (b < 80)
    ys, xs = np.nonzero(yellow)
    return Pixels(
        size=h * w,
        not_background=int(not_background.sum()),
        terrain=int(terrain.sum()),
        terrain_shades=int(shades),
        robot_blue=int(((b > r + 60) & (b > g + 30)).sum()),
        robot_orange=int(((r > 180) & (g > 80) & (g < 180) & (b < 90)).sum()),
        green=int(((g > r + 50) & (g > b + 50)).sum()),
        yellow=int(yellow.sum()),
        red=int(((r > 150) & (g < 60) & (b < 60)).sum()),
        magenta=int(((r > 130) & (b > 90) & (g < 80) & (r > b)).sum()),
        cyan=int(((r < 80) & (g > 170) & (b > 180)).sum()),
        yellow_centroid=(float(xs.mean()), float(ys.mean())) if xs.size else None,
    )
