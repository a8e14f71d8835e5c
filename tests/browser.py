"""Headless Chromium for the viewer's browser tests: find it, screenshot a page, read the pixels.

Chromium is Debian's ``/usr/bin/chromium`` (``apt-get install chromium``), run
with the flags that render WebGL in software here (SwiftShader). With
``CI=true`` in the environment a missing Chromium fails the tests; elsewhere
they are skipped. ``GRIPWALK_CHROMIUM`` names another executable.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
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
    timeout: float = 45.0,
    attempts: int = 3,
) -> Path:
    """Render ``url`` in headless Chromium (fresh profile) and write a PNG screenshot.

    The page gets ``budget_ms`` of Chromium's virtual time: a page that loads from
    files is drawn the same however loaded the machine is. A Chromium that has not
    exited after ``timeout`` seconds is killed and started again, up to ``attempts``
    times (a page fed over a websocket wants :func:`live_screenshot` instead).
    """
    out = Path(out)
    for attempt in range(1, attempts + 1):
        try:
            return _screenshot_once(chromium, url, out, size, budget_ms, timeout)
        except subprocess.TimeoutExpired:
            print(f"chromium on {url}: no screenshot in {timeout:g} s (attempt {attempt})")
    raise AssertionError(f"chromium wrote no screenshot of {url} in {attempts} attempts")


def _command(chromium: str, profile: str, size: tuple[int, int], *rest: str) -> list[str]:
    """Chromium's command line: the flags, a fresh profile, the window's size, ``rest``."""
    return [
        chromium,
        *FLAGS,
        f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}",
        *rest,
    ]


def _screenshot_once(
    chromium: str, url: str, out: Path, size: tuple[int, int], budget_ms: int, timeout: float
) -> Path:
    out.unlink(missing_ok=True)
    # (Chromium's helper processes may still write to the profile as it exits: the
    # folder goes when they are done, not as a failure of the test)
    with tempfile.TemporaryDirectory(
        prefix="gripwalk-chromium-", ignore_cleanup_errors=True
    ) as profile:
        args = _command(
            chromium,
            profile,
            size,
            f"--virtual-time-budget={budget_ms}",
            f"--screenshot={out}",
            url,
        )
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0 or not out.is_file():
        raise AssertionError(
            f"chromium failed on {url} (exit code {proc.returncode}): {proc.stderr[-2000:]}"
        )
    return out


def live_screenshot(
    chromium: str,
    url: str,
    out: Path,
    until: Callable[[Path], bool],
    size: tuple[int, int] = (800, 600),
    timeout: float = 60.0,
    every_s: float = 1.0,
) -> Path:
    """Screenshot ``url`` every ``every_s`` seconds on the clock until ``until(png)``.

    For a page fed over a live websocket while it renders every frame (the live
    viewer): Chromium's virtual time budget (:func:`screenshot`) can then never run
    out on a loaded machine, and Chromium hangs without a screenshot. Here one
    Chromium is driven over its DevTools websocket (tornado's client, which meshcat
    brings): open the page, then capture it until ``until`` says the page is drawn or
    ``timeout`` seconds have gone (the last capture is then the one returned).
    Chromium is killed at the end.
    """
    out = Path(out)
    out.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(
        prefix="gripwalk-chromium-", ignore_cleanup_errors=True
    ) as profile:
        args = _command(chromium, profile, size, "--remote-debugging-port=0", "about:blank")
        proc = subprocess.Popen(
            args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=_drain, args=(proc.stderr, lines), daemon=True).start()
        deadline = time.monotonic() + timeout
        try:
            endpoint = _devtools_endpoint(lines, deadline)
            asyncio.run(_capture(endpoint, url, out, size, until, deadline, every_s))
        finally:
            proc.kill()
            proc.wait()
    if not out.is_file():
        raise AssertionError(f"chromium gave no screenshot of {url} in {timeout:g} s")
    return out


def _drain(stream, lines: queue.Queue) -> None:
    for raw in iter(stream.readline, b""):
        lines.put(raw.decode(errors="replace"))
    lines.put("")  # Chromium closed its stderr: it has exited


def _devtools_endpoint(lines: queue.Queue, deadline: float) -> str:
    """The browser's DevTools websocket address, from the line Chromium prints."""
    seen: list[str] = []
    while (left := deadline - time.monotonic()) > 0:
        try:
            line = lines.get(timeout=left)
        except queue.Empty:
            break
        if not line:
            break
        seen.append(line)
        if line.startswith("DevTools listening on "):
            return line.removeprefix("DevTools listening on ").strip()
    raise AssertionError(f"chromium printed no DevTools address: {''.join(seen)[-2000:]}")


async def _capture(
    endpoint: str,
    url: str,
    out: Path,
    size: tuple[int, int],
    until: Callable[[Path], bool],
    deadline: float,
    every_s: float,
) -> None:
    from tornado.websocket import websocket_connect

    conn = await websocket_connect(endpoint, max_message_size=64 << 20)
    ids = itertools.count(1)

    async def call(method: str, session: str | None = None, **params):
        key = next(ids)
        message = {"id": key, "method": method, "params": params}
        if session:
            message["sessionId"] = session
        await conn.write_message(json.dumps(message))
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"chromium: no answer to {method} in time")
            reply = await asyncio.wait_for(conn.read_message(), left)
            if reply is None:
                raise AssertionError(f"chromium closed the DevTools connection during {method}")
            data = json.loads(reply)
            if data.get("id") == key:
                if "error" in data:
                    raise AssertionError(f"chromium: {method} failed: {data['error']}")
                return data["result"]

    try:
        target = await call("Target.createTarget", url="about:blank")
        attached = await call("Target.attachToTarget", targetId=target["targetId"], flatten=True)
        session = attached["sessionId"]
        await call(
            "Emulation.setDeviceMetricsOverride",
            session,
            width=size[0],
            height=size[1],
            deviceScaleFactor=1,
            mobile=False,
        )
        await call("Page.navigate", session, url=url)
        while True:
            await asyncio.sleep(min(every_s, max(deadline - time.monotonic() - 5.0, 0.0)))
            shot = await call("Page.captureScreenshot", session, format="png")
            out.write_bytes(base64.b64decode(shot["data"]))
            if until(out) or time.monotonic() > deadline - 5.0:
                return
    finally:
        conn.close()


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
