"""Offscreen rendering of the reference biped (no display): frames, GIF, key frames.

MuJoCo picks its OpenGL backend once, when ``mujoco`` is first imported (``MUJOCO_GL``), and
PyOpenGL fixes its platform (``PYOPENGL_PLATFORM``) on first import too. A process that has
already imported ``mujoco`` for simulation can therefore not switch to a headless backend.
Rendering here always runs in a fresh Python subprocess (``python -m cpmodel.biped.render``) with
``MUJOCO_GL`` and ``PYOPENGL_PLATFORM`` set before the import, trying EGL first (GPU or Mesa's
software EGL) and OSMesa second; the configurations travel as a ``.npy`` file and the frames
come back as one.

System packages (Debian/Ubuntu): ``libegl1 libgl1 libosmesa6`` (EGL with Mesa's software
driver needs ``libegl-mesa0``/``libgl1-mesa-dri``, pulled in by ``libegl1``/``libgl1``).

Cameras of the MJCF: ``side`` (tracks the COM from the right) and ``front_oblique``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Literal

import imageio.v3 as iio
import mujoco
import numpy as np

from cpmodel._validation import check_positive, check_positive_int
from cpmodel.biped.model import load_biped_model
from cpmodel.errors import InvalidParameterError, SimulationError

__all__ = [
    "BACKENDS",
    "Camera",
    "RenderOutput",
    "available_backend",
    "render_frames",
    "render_run",
    "write_gif",
    "write_key_frames",
]

#: Headless OpenGL backends, in the order they are tried.
BACKENDS: tuple[str, ...] = ("egl", "osmesa")
Camera = Literal["side", "front_oblique"]


def _env(backend: str) -> dict[str, str]:
    env = dict(os.environ)
    env["MUJOCO_GL"] = backend
    env["PYOPENGL_PLATFORM"] = backend
    return env


def _worker(args: list[str], backend: str, timeout: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cpmodel.biped.render", *args],
        env=_env(backend),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


@cache
def available_backend() -> str | None:
    """The first backend of :data:`BACKENDS` that renders a test frame, or None (cached)."""
    for backend in BACKENDS:
        try:
            proc = _worker(["--probe"], backend, timeout=120.0)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if proc.returncode == 0 and "ok" in proc.stdout:
            return backend
    return None


def render_frames(
    qpos: np.ndarray,
    *,
    width: int = 480,
    height: int = 360,
    camera: Camera = "side",
    backend: str | None = None,
    timeout: float = 600.0,
) -> np.ndarray:
    """Render robot configurations offscreen.

    Parameters
    ----------
    qpos : array_like, shape (N, 19)
        MuJoCo configurations of the biped (e.g. ``result.meta["qpos"]`` of
        :func:`~cpmodel.biped.simulation.simulate_biped`, subsampled).
    width, height : int
        Image size [px] (at most 1280 x 960, the model's offscreen buffer).
    camera : {"side", "front_oblique"}
        Named camera of the MJCF.
    backend : {"egl", "osmesa"}, optional
        Default: :func:`available_backend`.
    timeout : float
        Subprocess time limit [s].

    Returns
    -------
    ndarray, shape (N, height, width, 3), uint8

    Raises
    ------
    SimulationError
        If no headless OpenGL backend works or the renderer fails.
    """
    q = np.asarray(qpos, dtype=float)
    if q.ndim != 2 or q.shape[1] != 19 or len(q) == 0 or not np.all(np.isfinite(q)):
        raise InvalidParameterError("qpos", q.shape, "a finite array of shape (N >= 1, 19)")
    w = check_positive_int(width, "width")
    h = check_positive_int(height, "height")
    if w > 1280 or h > 960:
        raise InvalidParameterError("width/height", (w, h), "at most 1280 x 960 px")
    if camera not in ("side", "front_oblique"):
        raise InvalidParameterError("camera", camera, "'side' or 'front_oblique'")
    check_positive(timeout, "timeout", "s")
    chosen = backend if backend is not None else available_backend()
    if chosen is None:
        raise SimulationError(
            "no headless OpenGL backend (EGL or OSMesa) could be loaded; install the system "
            "packages libegl1 libgl1 libosmesa6"
        )
    if chosen not in BACKENDS:
        raise InvalidParameterError("backend", chosen, f"one of {BACKENDS}")
    with tempfile.TemporaryDirectory(prefix="cpwalk_render_") as tmp:
        src, dst = Path(tmp) / "qpos.npy", Path(tmp) / "frames.npy"
        np.save(src, q)
        args = [str(src), str(dst), "--width", str(w), "--height", str(h), "--camera", camera]
        try:
            proc = _worker(args, chosen, timeout)
        except subprocess.TimeoutExpired as exc:
            raise SimulationError(f"rendering timed out after {timeout:g} s") from exc
        if proc.returncode != 0 or not dst.exists():
            raise SimulationError(
                f"offscreen rendering with MUJOCO_GL={chosen} failed: {proc.stderr[-2000:]}"
            )
        return np.load(dst)


def write_gif(frames: np.ndarray, path: str | Path, fps: float = 25.0) -> Path:
    """Write frames (N, H, W, 3) uint8 as a looping GIF at ``fps`` [1/s]; returns the path."""
    f = check_positive(fps, "fps", "1/s")
    arr = np.asarray(frames)
    if arr.ndim != 4 or arr.shape[-1] != 3 or arr.dtype != np.uint8 or len(arr) == 0:
        raise InvalidParameterError("frames", arr.shape, "a uint8 array of shape (N, H, W, 3)")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(out, arr, extension=".gif", duration=1000.0 / f, loop=0)
    return out


def write_key_frames(
    frames: np.ndarray, times: np.ndarray, directory: str | Path, prefix: str = "biped"
) -> list[Path]:
    """Write each frame as ``<prefix>_t<time in ms>.png`` in ``directory``; returns the paths."""
    arr = np.asarray(frames)
    tt = np.asarray(times, dtype=float)
    if arr.ndim != 4 or len(arr) != len(tt):
        raise InvalidParameterError("times", tt.shape, f"one time per frame ({len(arr)})")
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    for img, t in zip(arr, tt, strict=True):
        p = d / f"{prefix}_t{round(t * 1000):05d}ms.png"
        iio.imwrite(p, img)
        paths.append(p)
    return paths


@dataclass(frozen=True)
class RenderOutput:
    """Files written by :func:`render_run`."""

    gif: Path
    key_frames: list[Path]
    backend: str
    n_frames: int


def render_run(
    result: object,
    directory: str | Path,
    *,
    fps: float = 25.0,
    n_key_frames: int = 6,
    width: int = 480,
    height: int = 360,
    camera: Camera = "side",
    prefix: str | None = None,
) -> RenderOutput:
    """GIF and key frames of a :func:`~cpmodel.biped.simulation.simulate_biped` run.

    The recorded ``qpos`` (one per 1 ms) is subsampled to ``fps``; key frames are
    ``n_key_frames`` instants spread evenly over the run (first and last included).
    """
    meta = getattr(result, "meta", {})
    qpos = meta.get("qpos") if isinstance(meta, dict) else None
    if qpos is None:
        raise InvalidParameterError("result", type(result).__name__,
                                    "a simulate_biped result with record_qpos=True")  # fmt: skip
    t = np.asarray(result.time)  # type: ignore[attr-defined]
    n_key = check_positive_int(n_key_frames, "n_key_frames")
    step = max(1, round((1.0 / check_positive(fps, "fps", "1/s")) / float(result.Ts)))  # type: ignore[attr-defined]
    idx = np.arange(0, len(t), step)
    key = np.unique(np.linspace(0, len(t) - 1, n_key).round().astype(int))
    backend = available_backend()
    frames = render_frames(np.vstack([qpos[idx], qpos[key]]), width=width, height=height,
                           camera=camera, backend=backend)  # fmt: skip
    name = prefix or f"biped_{getattr(result, 'controller', 'run')}".lower()
    out = Path(directory)
    gif = write_gif(frames[: len(idx)], out / f"{name}.gif", fps=1.0 / (step * float(result.Ts)))  # type: ignore[attr-defined]
    keys = write_key_frames(frames[len(idx) :], t[key], out, prefix=name)
    return RenderOutput(gif=gif, key_frames=keys, backend=str(backend), n_frames=len(idx))


# ------------------------------------------------------------------------------ worker
def _render_in_this_process(qpos: np.ndarray, width: int, height: int, camera: str) -> np.ndarray:
    model = load_biped_model()
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        frames = np.empty((len(qpos), height, width, 3), dtype=np.uint8)
        for i, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            frames[i] = renderer.render()
    finally:
        renderer.close()
    return frames


def main(argv: list[str] | None = None) -> int:
    """Subprocess entry point (``python -m cpmodel.biped.render``); MUJOCO_GL must be set."""
    ap = argparse.ArgumentParser(prog="python -m cpmodel.biped.render")
    ap.add_argument("src", nargs="?")
    ap.add_argument("dst", nargs="?")
    ap.add_argument("--width", type=int, default=480)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--camera", default="side")
    ap.add_argument("--probe", action="store_true")
    a = ap.parse_args(argv)
    if a.probe:
        q = np.zeros((1, 19))
        q[0, 2], q[0, 3] = 0.9, 1.0
        img = _render_in_this_process(q, 64, 48, "side")
        print("ok" if img.std() > 0 else "blank")
        return 0
    if not a.src or not a.dst:
        ap.error("src and dst are required")
    frames = _render_in_this_process(np.load(a.src), a.width, a.height, a.camera)
    np.save(a.dst, frames)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
