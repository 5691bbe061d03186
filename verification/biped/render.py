"""GIF and key frames of a biped benchmark walk (:mod:`cpmodel.biped.render`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cpmodel._validation import check_positive, check_positive_int
from cpmodel.biped.render import (
    Camera,
    RenderOutput,
    available_backend,
    render_frames,
    write_gif,
    write_key_frames,
)
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import Support
from cpmodel.simulation import SimulationResult

__all__ = ["render_biped"]


def _key_times(run: SimulationResult, n: int) -> np.ndarray:
    """Start, the middles of the single-support phases, the end (``n`` of them, spread)."""
    t = run.time
    mids = [ph.t_start + 0.5 * ph.duration for ph in run.plan.phases
            if ph.support != Support.DOUBLE and ph.t_start + 0.5 * ph.duration < t[-1]]  # fmt: skip
    cand = [float(t[0]), *mids, float(t[-1])]
    if len(cand) <= n:
        return np.array(cand)
    idx = np.unique(np.linspace(0, len(cand) - 1, n).round().astype(int))
    return np.array([cand[i] for i in idx])


def render_biped(
    run: SimulationResult,
    directory: str | Path,
    *,
    fps: float = 15.0,
    width: int = 320,
    height: int = 240,
    camera: Camera = "front_oblique",
    n_key_frames: int = 6,
    prefix: str | None = None,
) -> RenderOutput:
    """GIF and key-frame PNGs of a biped run, rendered offscreen (:mod:`cpmodel.biped.render`).

    Frames are the run's ``qpos`` subsampled to ``fps`` [1/s]; the key frames are the start,
    the middle of single-support phases and the end (``n_key_frames`` in all). Files:
    ``<prefix>.gif`` and ``<prefix>_t<ms>ms.png`` in ``directory`` (``prefix`` default
    ``biped_<controller>``).
    """
    qpos = run.meta.get("qpos")
    if qpos is None:
        raise InvalidParameterError("run", run.controller,
                                    "a simulate_biped run with record_qpos=True")  # fmt: skip
    q = np.asarray(qpos)
    f = check_positive(fps, "fps", "1/s")
    n_key = check_positive_int(n_key_frames, "n_key_frames")
    step = max(1, round(1.0 / (f * run.Ts)))
    idx = np.arange(0, len(run.time), step)
    keys = _key_times(run, n_key)
    kidx = np.searchsorted(run.time, keys - 1e-9).clip(0, len(run.time) - 1)
    backend = available_backend()
    frames = render_frames(np.vstack([q[idx], q[kidx]]), width=width, height=height,
                           camera=camera, backend=backend)  # fmt: skip
    name = prefix or f"biped_{run.controller.lower()}"
    out = Path(directory)
    gif = write_gif(frames[: len(idx)], out / f"{name}.gif", fps=1.0 / (step * run.Ts))
    pngs = write_key_frames(frames[len(idx) :], run.time[kidx], out, prefix=name)
    return RenderOutput(gif=gif, key_frames=pngs, backend=str(backend), n_frames=len(idx))
