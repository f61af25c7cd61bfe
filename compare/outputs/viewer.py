"""Open a recording in the Rerun viewer, or render the real viewer headless to a PNG.

The headless screenshot needs a Vulkan driver; on a machine with no GPU and no display, Debian's
``mesa-vulkan-drivers`` (the lavapipe software rasteriser) is enough. The viewer listens on
127.0.0.1 only and is always stopped before ``screenshot`` returns.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO

import numpy as np
from rerun.experimental import Recording, ViewerClient

from ddxval.compare.outputs.rerun_log import TIMELINE
from ddxval.files import write_bytes_atomically

VULKAN_ICD_DIRS: tuple[str, ...] = (
    "/usr/share/vulkan/icd.d",
    "/usr/local/share/vulkan/icd.d",
    "/etc/vulkan/icd.d",
)
"""Where the Vulkan loader looks for driver manifests (ICDs) on Linux."""
STABLE_FRAMES = 3
"""The capture is taken once this many successive frames are identical, pixel for pixel (the
plots' ranges fit and the layout settles within a few frames; a software renderer takes about
a second per frame, so frames painted past that cost seconds and change nothing)."""


class ViewerUnavailableError(RuntimeError):
    """The Rerun viewer cannot render on this machine (no Vulkan driver, or it failed to start)."""


def rerun_executable() -> str:
    """The ``rerun`` command of the running Python environment, else the one on PATH."""
    beside_python = Path(sys.executable).with_name("rerun")
    if beside_python.is_file():
        return str(beside_python)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerUnavailableError("no `rerun` executable found (pip install rerun-sdk)")
    return found


def open_viewer(rrd: Path) -> None:
    """Show ``rrd`` in the Rerun viewer; returns when the viewer window is closed."""
    rrd = _existing(rrd)
    subprocess.run([rerun_executable(), str(rrd)], check=True)


def vulkan_drivers() -> list[Path]:
    """The Vulkan driver manifests this machine offers (``VK_DRIVER_FILES`` etc. win if set)."""
    for variable in ("VK_DRIVER_FILES", "VK_ICD_FILENAMES"):
        if os.environ.get(variable):
            paths = [Path(p) for p in os.environ[variable].split(os.pathsep) if p]
            return [p for p in paths if p.is_file()]
    return sorted(p for d in VULKAN_ICD_DIRS for p in Path(d).glob("*.json"))


def _headless_command(rrd: Path, port: int, window_size: tuple[int, int]) -> list[str]:
    """The viewer's command line: ``rrd`` rendered headless on Vulkan, served on ``port``."""
    width, height = window_size
    return [
        rerun_executable(),
        str(rrd),
        "--headless",
        "--renderer",
        "vulkan",
        "--bind",
        "127.0.0.1",
        "--port",
        str(port),
        "--window-size",
        f"{width}x{height}",
        "--hide-welcome-screen",
    ]


def screenshot(
    rrd: Path,
    png: Path,
    *,
    time_s: float | None = None,
    scenario: str | None = None,
    window_size: tuple[int, int] = (1200, 700),
    timeout_s: float = 60.0,
    settle_frames: int = 30,
) -> Path:
    """Render ``rrd`` in the real Rerun viewer, headless, and save the whole window to ``png``.

    Args:
        rrd: the recording (``ddxval.compare.outputs.rerun_log.write_recording``).
        png: where to write the image; written under a temporary name, then renamed.
        time_s: where to pause the ``sim_time`` cursor, s; default: the end of the recording.
        scenario: the scenario whose tab to show; default: the blueprint's first tab.
        window_size: the viewer's size in logical points, (width, height).
        timeout_s: limit for the viewer to start and load the recording, s.
        settle_frames: at most this many frames painted before the capture, so that loading
            and layout settle; it is taken earlier once ``STABLE_FRAMES`` successive frames
            are identical.

    Raises:
        ViewerUnavailableError: no Vulkan driver here, or the viewer could not start.
        TimeoutError: the viewer did not load and render within ``timeout_s``.
        ValueError: ``scenario`` names no tab of the recording.
    """
    rrd = _existing(rrd)
    png = Path(png)
    if not vulkan_drivers():
        raise ViewerUnavailableError(
            "no Vulkan driver found (looked in VK_DRIVER_FILES, VK_ICD_FILENAMES and "
            f"{', '.join(VULKAN_ICD_DIRS)}); install Debian's mesa-vulkan-drivers"
        )
    deadline = time.monotonic() + timeout_s
    port = _free_port()
    command = _headless_command(rrd, port, window_size)
    with tempfile.TemporaryFile() as log:
        # A new session makes the viewer (and the Python shim in front of it) one process group.
        viewer = subprocess.Popen(
            command,
            stdout=log,
            stderr=subprocess.STDOUT,
            env={**os.environ, "NO_COLOR": "1"},  # a plain-text log for error messages
            start_new_session=True,
        )
        try:
            client = _connect(viewer, port, deadline, log)
            image = _capture(client, viewer, deadline, log, time_s, scenario, settle_frames)
        except ConnectionError:
            if _exited(viewer):  # e.g. a Vulkan driver but no adapter it can use
                raise ViewerUnavailableError(_death_notice(viewer, log)) from None
            raise
        finally:
            _stop(viewer)
    return write_bytes_atomically(png, image)


def _existing(rrd: Path) -> Path:
    rrd = Path(rrd)
    if not rrd.is_file():
        raise FileNotFoundError(f"no recording at {rrd}")
    return rrd


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _log_tail(log: IO[bytes], n_chars: int = 2000) -> str:
    log.seek(0)
    return log.read().decode(errors="replace")[-n_chars:]


def _exited(viewer: subprocess.Popen[bytes], grace_s: float = 5.0) -> bool:
    """Whether the viewer has exited, or does so within ``grace_s``."""
    try:
        viewer.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        return False
    return True


def _death_notice(viewer: subprocess.Popen[bytes], log: IO[bytes]) -> str:
    return f"the Rerun viewer exited with code {viewer.returncode}:\n{_log_tail(log)}"


def _check_alive(viewer: subprocess.Popen[bytes], log: IO[bytes]) -> None:
    if viewer.poll() is not None:
        raise ViewerUnavailableError(_death_notice(viewer, log))


def _connect(
    viewer: subprocess.Popen[bytes], port: int, deadline: float, log: IO[bytes]
) -> ViewerClient:
    while True:
        _check_alive(viewer, log)
        try:
            return ViewerClient(f"rerun+http://127.0.0.1:{port}/proxy")
        except ConnectionError:
            if time.monotonic() > deadline:
                raise TimeoutError(f"the viewer never listened on port {port}") from None
            time.sleep(0.1)


def _wait_until_loaded(
    client: ViewerClient, viewer: subprocess.Popen[bytes], deadline: float, log: IO[bytes]
) -> Recording:
    """The active recording, once it has its sim_time timeline, nothing loads and views exist."""
    while True:
        _check_alive(viewer, log)
        state = client.get_state()
        for recording in state.recordings:
            loaded = any(t.name == TIMELINE and t.end is not None for t in recording.timelines)
            if recording.store_id == state.active_recording and loaded:
                if not state.loading and state.views:
                    return recording
        if time.monotonic() > deadline:
            raise TimeoutError(f"the viewer did not finish loading:\n{_log_tail(log)}")
        time.sleep(0.1)


def _timeline_end_ns(recording: Recording) -> int:
    for timeline in recording.timelines:
        if timeline.name == TIMELINE and timeline.end is not None:
            return timeline.end
    raise ValueError(f"the recording has no {TIMELINE} timeline")


def _capture(
    client: ViewerClient,
    viewer: subprocess.Popen[bytes],
    deadline: float,
    log: IO[bytes],
    time_s: float | None,
    scenario: str | None,
    settle_frames: int,
) -> bytes:
    """Wait for the recording, pick the tab, pause the cursor, let frames pass until the image
    stops changing; the PNG bytes."""
    recording = _wait_until_loaded(client, viewer, deadline, log)
    if scenario is not None:
        _show_tab(client, recording, scenario)
    cursor_ns = _timeline_end_ns(recording) if time_s is None else round(time_s * 1e9)
    client.set_time(
        TIMELINE,
        duration=np.timedelta64(cursor_ns, "ns"),
        play_state="paused",
        recording=recording.store_id,
    )
    return settled_frame(client.take_screenshot, settle_frames)


def settled_frame(take: Callable[[], bytes], max_frames: int, stable: int = STABLE_FRAMES) -> bytes:
    """The first frame ``take`` returns that is identical to the ``stable - 1`` before it, or,
    if none is within ``max_frames``, the frame after them (at least one frame is taken)."""
    frames: list[bytes] = []
    for _ in range(max_frames):
        frames.append(take())
        if len(frames) >= stable and len(set(frames[-stable:])) == 1:
            return frames[-1]
    return take()


def _show_tab(client: ViewerClient, recording: Recording, scenario: str) -> None:
    """Make the tab named ``scenario`` the active one in the viewer's blueprint."""
    blueprint = client.get_blueprint(store_id=recording.store_id).blueprint
    names: list[str] = []
    for entry in blueprint.values():
        container = entry.get("ContainerBlueprint", {})
        if container.get("container_kind") != "Tabs":
            continue
        contents = container.get("contents", [])
        # the viewer sends a lone tab as one string, not a list of one
        for tab in [contents] if isinstance(contents, str) else contents:
            name = blueprint.get(f"/{tab}", {}).get("ContainerBlueprint", {}).get("display_name")
            names.append(str(name))
            if name == scenario:
                container["active_tab"] = tab
                client.set_blueprint(blueprint, store_id=recording.store_id)
                return
    raise ValueError(f"no tab named {scenario!r} in the recording; tabs: {names}")


def _stop(viewer: subprocess.Popen[bytes], grace_s: float = 5.0) -> None:
    """Terminate the viewer's whole process group; kill what is left after ``grace_s``."""
    _signal_group(viewer.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while _group_alive(viewer) and time.monotonic() < deadline:
        time.sleep(0.05)
    _signal_group(viewer.pid, signal.SIGKILL)
    viewer.wait()


def _signal_group(pgid: int, sig: signal.Signals) -> None:
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass


def _group_alive(viewer: subprocess.Popen[bytes]) -> bool:
    """Whether any process of the viewer's group still runs (reaping the leader once it exits)."""
    viewer.poll()
    try:
        os.killpg(viewer.pid, 0)
    except ProcessLookupError:
        return False
    return True
