"""The preview controller as a symbolic system (cpmodel.preview_system) and its native FMU.

Independent computations compared here:

* the generated gains (a fixed number of SDA doublings for the DARE, :func:`cpmodel.
  preview_system.build_preview_gains`, which every preview path uses) against python-control
  (``control.dlqr``, slycot's DARE solver, with Kajita's recursion in NumPy: :func:`_dlqr_gains`
  here) over a grid of COM heights and sample times;
* the symbolic pattern (one sample, the cart-table solution between samples), hosted as the
  FMU hosts it and as :class:`cpmodel.preview.PreviewPatternGenerator` hosts it, against
  Kajita's recursion written out in NumPy in this file, with the same gains;
* the native ``PreviewController`` FMU (C generated from those Functions, gains computed in
  the FMU) against the golden trajectories of the pythonfmu preview FMU (recorded with gains
  from ``control.dlqr``) on every benchmark scenario, and against the in-process preview (the
  same generated gains) on other plans.

Tolerance of the gains (derived from the conditioning). A backward-stable DARE solver returns
the exact solution of a problem perturbed by a few ulps, so the relative forward error of
:math:`\\tilde P` is bounded by about :math:`\\kappa_2(\\tilde P)\\,\\varepsilon`
(:math:`\\varepsilon = 2^{-52}`); both solutions carry such an error, so they may differ by
that much: the tolerance is :math:`\\kappa_2(\\tilde P)\\,\\varepsilon` for ``P`` and the gains
(which are linear in ``P`` with O(1) factors). Measured on the grid: at most 1/45 of it
(1.5e-7 against 7.3e-6 at z_c = 0.8 m, dt = 1 ms, where cond(P) = 3.3e10).
The SDA solution's own relative Riccati residual is <= 3.1e-13 on the grid (control.dare's is
1.0e-9 at 1 ms: the SDA solution is the more accurate one); the issue's bound is 1e-12.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest

from cpmodel.gait import GaitParameters, GaitPlan, default_gait
from cpmodel.preview import (
    DEFAULT_WEIGHTS,
    PATTERN_DT,
    PreviewGains,
    PreviewPatternGenerator,
    ZmpComStabilizer,
    compute_preview_gains,
)
from cpmodel.preview_system import (
    PATTERN_STATE_SIZE,
    build_default_stabilizer,
    build_preview_gains,
    build_preview_horizon,
    build_preview_output,
    build_preview_pattern_advance,
    build_preview_pattern_init,
    build_preview_reference,
    build_preview_riccati,
    build_preview_sample,
    max_preview_samples,
    pattern_window_sizes,
)

EPS = np.finfo(float).eps
#: COM heights [m] and sample times [s] of the gain grid.
HEIGHTS = (0.4, 0.8, 1.2, 1.6)
SAMPLE_TIMES = (0.001, 0.002, 0.005, 0.01)
#: The issue's bound on the relative Riccati residual of the generated solution.
RESIDUAL_MAX = 1e-12
#: Native FMU vs. the golden pythonfmu trajectories [m, m/s] (the issue's bound). Measured:
#: 2.0e-10 (com_vy) on five scenarios, 6.3e-10 m (zmp_des_y, ``lag``): the FMU's SDA gains
#: and the golden's control.dlqr gains differ by 1.8e-10 relative at 5 ms (Gi; P: 8e-11;
#: cond(P) = 1.4e9;
#: control's solution is the less accurate one), which is all of the difference: with the
#: FMU's gains the in-process path agrees to 1.5e-14 m
#: (test_native_equals_in_process_with_the_generated_gains).
TRAJ_TOL = 1e-9

DATA = Path(__file__).parent / "data"


def _gains(com_height: float, dt: float, horizon: float = 1.6) -> list[np.ndarray]:
    n = round(horizon / dt)
    f = build_preview_gains(max_preview_samples(dt))
    return [np.array(v) for v in f(com_height, 9.81, dt, n, *DEFAULT_WEIGHTS)]


def _dlqr_gains(com_height: float, dt: float, horizon: float = 1.6) -> PreviewGains:
    """The gains as the golden recording computed them: python-control's ``control.dlqr``
    for the DARE, then Kajita's recursion (:mod:`cpmodel.preview`'s docstring) in NumPy."""
    from dataclasses import replace

    g = compute_preview_gains(com_height, 9.81, dt=dt, horizon=horizon)
    At, Bt, Qt = g.augmented_system()
    R = DEFAULT_WEIGHTS[2]
    K, P, _ = control.dlqr(At, Bt, Qt, np.array([[R]]))
    K, P = np.asarray(K, dtype=float), np.asarray(P, dtype=float)
    Ac = At - Bt @ K
    S = R + (Bt.T @ P @ Bt).item()
    X = -Ac.T @ P @ np.array([1.0, 0.0, 0.0, 0.0])
    Gd = np.empty(g.n_preview)
    Gd[0] = -K[0, 0]
    for j in range(1, g.n_preview):
        Gd[j] = Bt[:, 0] @ X / S
        X = Ac.T @ X
    return replace(g, Gi=float(K[0, 0]), Gx=K[0, 1:].copy(), Gd=Gd, riccati=P)


def _dare_residual(P: np.ndarray, com_height: float, dt: float) -> float:
    """Relative Riccati residual (Frobenius) of ``P`` on the augmented system, in NumPy."""
    g = compute_preview_gains(com_height, 9.81, dt=dt)
    At, Bt, Qt = g.augmented_system()
    R = DEFAULT_WEIGHTS[2]
    PB = P @ Bt
    rhs = At.T @ P @ At - (At.T @ PB) @ (PB.T @ At) / (R + (Bt.T @ PB).item()) + Qt
    return float(np.linalg.norm(P - rhs) / np.linalg.norm(P))


# ------------------------------------------------------------------------------ gains
@pytest.mark.parametrize("dt", SAMPLE_TIMES, ids=lambda d: f"dt{d * 1e3:g}ms")
@pytest.mark.parametrize("com_height", HEIGHTS, ids=lambda z: f"zc{z:g}")
def test_generated_gains_match_python_control(com_height: float, dt: float) -> None:
    ref = _dlqr_gains(com_height, dt)  # control.dlqr
    Gi, Gx, Gd, P, residual = _gains(com_height, dt)
    # the in-process gains are these generated ones (another build of the same Function)
    own = compute_preview_gains(com_height, 9.81, dt=dt)
    assert own.Gi == Gi.item() and np.array_equal(own.Gx, Gx.ravel())
    assert np.array_equal(own.Gd, Gd.ravel()[: own.n_preview])
    tol = np.linalg.cond(ref.riccati) * EPS  # see the module docstring
    assert np.linalg.norm(P - ref.riccati) <= tol * np.linalg.norm(ref.riccati)
    assert abs(Gi.item() - ref.Gi) <= tol * abs(ref.Gi)
    assert np.max(np.abs(Gx.ravel() - ref.Gx)) <= tol * np.max(np.abs(ref.Gx))
    n = ref.n_preview
    assert np.max(np.abs(Gd.ravel()[:n] - ref.Gd)) <= tol * np.max(np.abs(ref.Gd))
    assert np.all(Gd.ravel()[n:] == 0.0)  # past the horizon: no preview
    # the generated residual, and NumPy's evaluation of it (independent of CasADi)
    assert residual.item() <= RESIDUAL_MAX
    assert _dare_residual(P, com_height, dt) <= RESIDUAL_MAX
    # the closed loop of the generated gains is stable (as python-control's)
    At, Bt, _ = ref.augmented_system()
    K = np.concatenate([[Gi.item()], Gx.ravel()]).reshape(1, 4)
    assert np.max(np.abs(np.linalg.eigvals(At - Bt @ K))) < 1.0


def test_sda_beats_python_control_at_1ms() -> None:
    """At 1 ms (cond(P) ~ 3e10) control.dare's residual exceeds the issue's bound; the SDA's
    does not (why the FMU solves the DARE itself, and why the grid tolerance is relative to
    the conditioning rather than to control's solution)."""
    At, Bt, Qt = compute_preview_gains(0.8, 9.81, dt=0.001).augmented_system()
    _, P_control, _ = control.dlqr(At, Bt, Qt, np.array([[DEFAULT_WEIGHTS[2]]]))
    _, _, _, P, residual = _gains(0.8, 0.001)
    assert _dare_residual(np.asarray(P_control), 0.8, 0.001) > RESIDUAL_MAX
    assert residual.item() <= RESIDUAL_MAX
    assert _dare_residual(P, 0.8, 0.001) <= RESIDUAL_MAX


def test_riccati_iterations_converge() -> None:
    """More doublings do not change the solution: the fixed count is past convergence."""
    args = (1.6, 9.81, 0.001, *DEFAULT_WEIGHTS)
    p40 = np.array(build_preview_riccati(40)(*args)[0])
    p60 = np.array(build_preview_riccati(60)(*args)[0])
    p20 = np.array(build_preview_riccati(20)(*args)[0])
    assert np.array_equal(p40, p60)
    assert np.linalg.norm(p20 - p40) <= 1e-12 * np.linalg.norm(p40)


def test_horizon_samples_round_like_python() -> None:
    f = build_preview_horizon()
    for horizon in (0.005, 0.0075, 0.0125, 0.0175, 0.8, 1.6, 2.0025, 9.9975, 10.0):
        assert float(f(horizon, PATTERN_DT)) == round(horizon / PATTERN_DT), horizon
    assert max_preview_samples() == 2000  # 10 s (the parameter's upper end) at 5 ms


def test_default_stabilizer_is_from_poles() -> None:
    for zc in (0.4, 0.8, 1.7):
        stab = ZmpComStabilizer.from_poles(math.sqrt(9.81 / zc))
        kx, kv = (float(v) for v in build_default_stabilizer()(zc, 9.81))
        assert (kx, kv) == (stab.gain_position, stab.gain_velocity)


# ------------------------------------------------------------------------------ pattern
def test_pattern_windows_give_the_same_numbers() -> None:
    """The native PreviewController runs the shortest window of pattern_window_sizes that
    holds its horizon: every longer window, whose extra gains are 0, gives the same doubles
    (the extra products are exact zeros), here for a 1.6 s horizon (320 samples) with
    random finite references in the unused rows of the longer windows."""
    sizes = pattern_window_sizes()
    assert sizes == (250, 500, 1000, 2000)
    g = compute_preview_gains(0.8, 9.81)
    rng = np.random.default_rng(7)
    x, s, u, off = (rng.normal(size=shape) for shape in ((3, 2), (1, 2), (1, 2), (1, 2)))
    ref = rng.normal(size=(1, 2))
    head = rng.normal(size=(g.n_preview, 2))
    outs = []
    for n in (m for m in sizes if m >= g.n_preview):
        gd = np.concatenate([g.Gd, np.zeros(n - g.n_preview)])
        window = np.vstack([head, rng.normal(size=(n - g.n_preview, 2))])
        f = build_preview_pattern_advance(n, sized_name=True)
        assert f.name() == f"preview_pattern_advance_{n}"
        outs.append([np.array(v) for v in f(x, s, u, off, ref, window, gd, g.Gi,
                                             g.Gx.reshape(1, 3), 0.8, 9.81, g.dt)])  # fmt: skip
    assert len(outs) == 3
    for other in outs[1:]:
        for a, b in zip(outs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)


def _symbolic_pattern(plan: GaitPlan, times: np.ndarray) -> dict[str, np.ndarray]:
    """The pattern of the symbolic system, hosted in Python as the FMU hosts it in C."""
    g = compute_preview_gains(plan.params.com_height, plan.params.gravity)
    n_max = g.n_preview + 7  # padded: gains past N are 0
    gd = np.concatenate([g.Gd, np.zeros(7)])
    breaks = np.array([float(build_preview_reference()(t, g.dt)) for t in plan.phase_starts])
    zmp = plan.footstep_zmp

    def ref(i: float) -> np.ndarray:
        j = max(int(np.searchsorted(breaks, i, side="right")) - 1, 0)
        return zmp[j]

    def window(start: float) -> np.ndarray:
        return np.array([ref(start + r) for r in range(n_max)])

    zc, grav = plan.params.com_height, plan.params.gravity
    consts = (gd, g.Gi, g.Gx.reshape(1, 3), zc, grav, g.dt)
    init = build_preview_pattern_init(n_max)
    advance = build_preview_pattern_advance(n_max)
    out = build_preview_output()
    x, s, u, off = init(plan.com_start.reshape(1, 2), window(0.0), window(1.0), *consts)
    k = 0
    verts, counts = plan.padded_polygons
    kx, kv = build_default_stabilizer()(zc, grav)
    rows: dict[str, list[np.ndarray]] = {"com_ref": [], "com_vel_ref": [], "zmp_ref": []}
    for t in times:
        n, tau = (float(v) for v in build_preview_sample()(t, g.dt))
        while k < n:
            x, s, u = advance(x, s, u, off, ref(k + 1).reshape(1, 2), window(k + 2.0), *consts)
            k += 1
        ph = int(plan.phase_index(t))
        res = out(x, u, tau, np.zeros(2), np.zeros(2), zc, grav, kx, kv, verts[ph].T,
                  counts[ph])  # fmt: skip
        for i, name in enumerate(rows):
            rows[name].append(np.array(res[i]).ravel())
    return {name: np.array(v) for name, v in rows.items()}


def _numpy_pattern(plan: GaitPlan, times: np.ndarray) -> dict[str, np.ndarray]:
    """Kajita's recursion and the cart-table solution between samples written out in NumPy
    from the equations of cpmodel.preview's docstring (an independent reference)."""
    g = compute_preview_gains(plan.params.com_height, plan.params.gravity)
    h, zc_g, N = g.dt, plan.params.com_height / plan.params.gravity, g.n_preview
    A = np.array([[1.0, h, h * h / 2.0], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    B = np.array([h**3 / 6.0, h * h / 2.0, h])
    C = np.array([1.0, 0.0, -zc_g])
    starts = np.maximum(np.ceil(plan.phase_starts / h - 1e-9), 0.0)
    n = np.floor(times / h + 1e-9).astype(int)
    samples = np.arange(n.max() + N + 2)
    r = plan.footstep_zmp[np.searchsorted(starts, samples, side="right") - 1]
    x = np.zeros((3, 2))
    x[0] = plan.com_start
    offset = g.Gx[0] * plan.com_start + g.Gd @ r[:N]
    s = C @ x - r[0]
    u = offset - g.Gi * s - g.Gx @ x - g.Gd @ r[1 : N + 1]
    xs, us = [x], [u]
    for k in range(1, n.max() + 1):
        x = A @ x + np.outer(B, u)
        s = s + (C @ x - r[k])
        u = offset - g.Gi * s - g.Gx @ x - g.Gd @ r[k + 1 : k + 1 + N]
        xs.append(x)
        us.append(u)
    X, U = np.array(xs)[n], np.array(us)[n]
    tau = (times - n * h)[:, None]
    c, v, a = X[:, 0], X[:, 1], X[:, 2]
    pos = c + tau * (v + tau * (a / 2.0 + tau * U / 6.0))
    acc = a + tau * U
    return {"com_ref": pos, "com_vel_ref": v + tau * (a + tau * U / 2.0),
            "zmp_ref": pos - zc_g * acc}  # fmt: skip


def test_pattern_equals_numpy_reference() -> None:
    """The symbolic pattern, hosted as the FMU hosts it (:func:`_symbolic_pattern`) and as
    cpmodel.preview hosts it (PreviewPatternGenerator), against the NumPy reference."""
    plan = default_gait()
    times = np.arange(0.0, 2.4, 0.001)
    ref = _numpy_pattern(plan, times)
    sym = _symbolic_pattern(plan, times)
    g = compute_preview_gains(plan.params.com_height, plan.params.gravity)
    gen = PreviewPatternGenerator(g, plan.phase_starts, plan.footstep_zmp, com0=plan.com_start)
    num = gen.generate(times)
    step = np.array([np.concatenate(gen.pattern(t)) for t in times])  # step-wise
    # the same recursion in other summation orders (BLAS dot vs. generated sums): a few
    # ulps of the 0.1-0.3 m pattern, grown by the stable closed loop
    for got in (sym, {"com_ref": num.com, "com_vel_ref": num.com_vel, "zmp_ref": num.zmp},
                {"com_ref": step[:, :2], "com_vel_ref": step[:, 2:4], "zmp_ref": step[:, 4:]}):
        for name, tol in (("com_ref", 1e-13), ("com_vel_ref", 1e-13), ("zmp_ref", 1e-12)):
            np.testing.assert_allclose(got[name], ref[name], rtol=0, atol=tol, err_msg=name)
    assert np.max(np.abs(ref["com_ref"][-1] - ref["com_ref"][0])) > 0.1  # it walked


def test_clamp_is_the_closest_point(rng: np.random.Generator) -> None:
    """The generated clamp (the projection with xi = xi_d = p_d) against cpmodel.polygon's
    NumPy closest point, which the in-process and pythonfmu preview paths use: equal to
    round-off (measured 1.1e-16 m; the inside tests differ only within the projection's
    relative tolerance of the boundary)."""
    from cpmodel.polygon import closest_point_unchecked
    from cpmodel.preview_system import build_preview_clamp

    plan = default_gait()
    verts, counts = plan.padded_polygons
    clamp = build_preview_clamp()
    moved = 0
    for k, phase in enumerate(plan.phases):
        for z in rng.uniform([-0.3, -0.3], [0.8, 0.3], size=(200, 2)):
            p_c, case = (np.array(v).ravel() for v in clamp(z, verts[k].T, counts[k]))
            ref = closest_point_unchecked(z, phase.polygon)
            np.testing.assert_allclose(p_c, ref, rtol=0, atol=1e-15)
            assert case.item() == (1.0 if np.array_equal(ref, z) else 3.0)
            moved += case.item() == 3.0
    assert moved > 100  # most random points lie outside a foot


def test_pattern_state_layout() -> None:
    """The FMU saves the pattern as PreviewState.to_array (13 numbers)."""
    from cpmodel.preview import PreviewState

    assert PreviewState.SIZE == PATTERN_STATE_SIZE


# ------------------------------------------------------------------------------ native FMU
fmu_marks = [pytest.mark.fmu]


def _golden(key: str) -> dict[str, np.ndarray]:
    with np.load(DATA / "golden_lip_pythonfmu.npz") as z:
        return {k.rsplit("/", 1)[1]: z[k] for k in z.files if k.startswith(f"{key}/")}


_META: dict[str, Any] = json.loads((DATA / "golden_meta.json").read_text())
_PREVIEW_RUNS = sorted(k for k in _META["files"]["golden_lip_pythonfmu.npz"]["runs"]
                       if k.startswith("preview/"))  # fmt: skip


@pytest.mark.fmu
@pytest.mark.parametrize("key", _PREVIEW_RUNS)
def test_native_reproduces_golden_preview(native_fmu_dir: Path, key: str) -> None:
    """Issue 12's check: the native FMU against the golden pythonfmu preview runs recorded
    with control.dlqr's gains (the main golden set), to TRAJ_TOL on every column; and the
    difference is the gains', not zero (the FMU does not reproduce them by accident)."""
    from fmu.cosim import run_cosim
    from verification.scenarios import get_scenario

    plan = default_gait()
    sc = get_scenario(key.split("/")[1])
    res = run_cosim("preview", native_fmu_dir, plan=plan,
                    plant=sc.plant(plan.params.com_height, plan.params.gravity),
                    push=sc.push)  # fmt: skip
    gold = _golden(key)
    rows = gold["_rows"]
    assert len(res.time) == int(gold["_n_rows"])
    worst = 0.0
    for col, g in gold.items():
        if col.startswith("_"):
            continue
        v = np.asarray(res[col])[rows]
        if col in ("support", "step_index"):
            np.testing.assert_array_equal(v, g)
            continue
        err = float(np.max(np.abs(v - g)))
        assert err <= TRAJ_TOL, (col, err)
        worst = max(worst, err)
    assert 1e-12 < worst  # measured 2.0e-10 .. 6.3e-10 m: the two DARE solutions
    assert res["walking_done"][-1] == 1


@pytest.mark.fmu
@pytest.mark.parametrize("scenario", ["nominal", "lag", "push_lateral"])
def test_native_equals_in_process_with_the_generated_gains(
    native_fmu_dir: Path, scenario: str
) -> None:
    """The in-process preview (NumPy pattern host, the same generated gains) and the native
    FMU agree to round-off (measured <= 1.5e-14 m on every scenario); the golden difference
    is the gains': with control.dlqr's (1.8e-10 relative from the SDA's at 5 ms) the walk
    moves by far more."""
    from cpmodel.simulation import simulate_preview
    from fmu.cosim import run_cosim
    from verification.scenarios import get_scenario

    plan = default_gait()
    sc = get_scenario(scenario)
    plant = sc.plant(plan.params.com_height, plan.params.gravity)
    dlqr = _dlqr_gains(plan.params.com_height, PATTERN_DT)
    a = run_cosim("preview", native_fmu_dir, plan=plan, plant=plant, push=sc.push)
    b = simulate_preview(plan, plant=plant, push=sc.push)
    c = simulate_preview(plan, plant=plant, push=sc.push, gains=dlqr)
    cols = [k for k in ("com_x", "com_y", "com_vx", "com_vy", "zmp_cmd_x", "zmp_cmd_y",
                        "zmp_des_x", "zmp_des_y", "cp_x", "cp_y", "cp_des_x", "cp_des_y")]
    err_sda = max(float(np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))) for k in cols)
    err_dlqr = max(float(np.max(np.abs(np.asarray(a[k]) - np.asarray(c[k])))) for k in cols)
    assert err_sda <= 1e-12  # round-off of two summation orders over 6801 periods
    assert err_dlqr > 10.0 * err_sda  # the golden difference is the gains'


# ------------------------------------------------------------------------------ FMI behaviour
_CTRL, _PLANT = "PreviewController", "LipPlant"
_H = 0.001  # [s] communication step = control period
_C_IN = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y")
_C_OUT = ("zmp_cmd_x", "zmp_cmd_y", "zmp_des_x", "zmp_des_y", "cp_x", "cp_y", "cp_des_x",
          "cp_des_y", "cp_ref_x", "cp_ref_y", "foot_left_x", "foot_right_x", "foot_left_z")


class _Loop:
    """A native PreviewController on a native LipPlant through fmpy's FMU2Slave, stepped in
    the DESIGN.md order; one row of controller outputs per period."""

    def __init__(self, native: Path, name: str, ctrl_params: dict[str, float] | None = None,
                 plant_params: dict[str, float] | None = None) -> None:  # fmt: skip
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        from fmu._slave_common import value_references

        self.slaves = {}
        for model in (_CTRL, _PLANT):
            md = read_model_description(str(native / f"{model}.fmu"))
            s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(native / f"{model}.fmu")),
                          modelIdentifier=model, instanceName=f"{name}_{model}")  # fmt: skip
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            vr = value_references(model)
            for k, v in ((ctrl_params if model == _CTRL else plant_params) or {}).items():
                s.setReal([vr[k]], [float(v)])
            s.exitInitializationMode()
            self.slaves[model] = s
        cv, pv = value_references(_CTRL), value_references(_PLANT)
        self.c_in = [cv[n] for n in _C_IN]
        self.p_out = [pv[n] for n in _C_IN]
        self.c_out = [cv[n] for n in _C_OUT]
        self.c_cmd = [cv["zmp_cmd_x"], cv["zmp_cmd_y"]]
        self.p_cmd = [pv["zmp_cmd_x"], pv["zmp_cmd_y"]]

    def run(self, k0: int, n: int) -> np.ndarray:
        c, p = self.slaves[_CTRL], self.slaves[_PLANT]
        rows = []
        for k in range(k0, k0 + n):
            c.setReal(self.c_in, p.getReal(self.p_out))
            c.doStep(k * _H, _H)
            rows.append(c.getReal(self.c_out))
            p.setReal(self.p_cmd, c.getReal(self.c_cmd))
            p.doStep(k * _H, _H)
        return np.array(rows)

    def close(self) -> None:
        for s in self.slaves.values():
            s.terminate()
            s.freeInstance()


@pytest.mark.fmu
def test_fmu_state_rollback_and_serialization(native_fmu_dir: Path) -> None:
    """getFMUstate / setFMUstate and (de)serialization restore the pattern and the plan: the
    continuation is bitwise the same (also in an instance built with other parameters)."""
    loop = _Loop(native_fmu_dir, "a", plant_params={"zmp_lag": 0.05})
    loop.run(0, 1503)  # mid-step, between two 5 ms pattern samples
    slaves = list(loop.slaves.values())
    states = [s.getFMUstate() for s in slaves]
    blobs = [s.serializeFMUstate(st) for s, st in zip(slaves, states, strict=True)]
    first = loop.run(1503, 900)
    for s, st in zip(slaves, states, strict=True):
        s.setFMUstate(st)
    np.testing.assert_array_equal(loop.run(1503, 900), first)
    other = _Loop(native_fmu_dir, "b", {"preview_horizon": 0.8, "step_length": 0.05})
    other.run(0, 20)
    for s, blob in zip(other.slaves.values(), blobs, strict=True):
        st = s.deSerializeFMUstate(blob)
        s.setFMUstate(st)
        s.freeFMUstate(st)
    np.testing.assert_array_equal(other.run(1503, 900), first)
    assert np.ptp(first[:, 0]) > 0.05  # the ZMP command moved: a real walk
    for s, st in zip(slaves, states, strict=True):
        s.freeFMUstate(st)
    loop.close()
    other.close()


@pytest.mark.fmu
def test_horizon_is_tunable(native_fmu_dir: Path) -> None:
    """preview_horizon is read when initialization ends and changes the pattern (the gains are
    computed in the FMU); the default equals the golden run."""
    rows = [_Loop(native_fmu_dir, f"h{h}", {"preview_horizon": h}) for h in (1.6, 0.4)]
    out = [r.run(0, 1200) for r in rows]
    assert np.max(np.abs(out[0] - out[1])) > 1e-3
    for r in rows:
        r.close()


#: Bad parameters of the PreviewController: the values and the text the message must hold.
_BAD = [
    ({"preview_horizon": 0.001}, "`preview_horizon` must be in [0.005, 10] s, got 0.001"),
    ({"preview_horizon": 12.0}, "`preview_horizon` must be in [0.005, 10] s, got 12.0"),
    ({"preview_horizon": math.nan}, "`preview_horizon` must be a finite real number, got nan"),
    ({"com_height": -0.1}, "`com_height` must be in (0.1, 5] m, got -0.1"),
    ({"gravity": 0.0}, "`gravity` must be in [0.1, 100] m/s^2, got 0.0"),
    ({"step_time": 0.05}, "`step_time` must be > dT_min = 0.05 s, got 0.05"),
    ({"step_width": 100.0}, "`params` must be a plan whose ideal ZMP stays inside"),
]


@pytest.mark.fmu
@pytest.mark.parametrize(("params", "text"), _BAD, ids=[next(iter(p)) + f"={p[next(iter(p))]}"
                                                        for p, _ in _BAD])  # fmt: skip
def test_bad_parameter_is_fmi2error_naming_it(
    native_fmu_dir: Path, fmu_dir: Path, params: dict[str, float], text: str
) -> None:
    from cpmodel.errors import FMUCallError
    from fmu.master import FmuInstance

    logs = []
    for d in (native_fmu_dir, fmu_dir):
        inst = FmuInstance("x", d / f"{_CTRL}.fmu", params, logging=False)
        inst.instantiate()
        inst.enter_initialization()
        with pytest.raises(FMUCallError) as info:
            inst.exit_initialization()
        assert info.value.status == 3  # fmi2Error, not fatal
        logs.append(list(inst.log))
        if d == native_fmu_dir:
            with pytest.raises(FMUCallError, match="initialization failed"):
                inst.do_step(0.0, _H)  # refused, no crash
        inst.close()
    native, python = logs
    assert len(native) == 1 and native[0].startswith(f"[ERROR] {_CTRL}: invalid parameter: ")
    assert text in native[0]
    # message for message what the pythonfmu FMU says (the infeasible-plan detail aside,
    # which prints a numpy array there)
    assert python[0].split(" (phase")[0] == native[0].split(" (phase")[0]


#: Plans other than the benchmark's (footholds, horizon, a footstep plan with yaw).
_FOOTSTEPS = json.dumps({"steps": [
    {"side": "right", "x": 0.1, "y": -0.1, "yaw": 0.0},
    {"side": "left", "x": 0.2, "y": 0.12, "yaw": 0.1},
    {"side": "right", "x": 0.3, "y": -0.08, "yaw": 0.1},
    {"side": "left", "x": 0.3, "y": 0.12, "yaw": 0.0}]})
_VARIANTS = {
    "backwards_wide": ({"n_steps": 3, "step_length": -0.08, "step_width": 0.3,
                        "foot_length": 0.2, "foot_width": 0.1, "com_height": 1.0}, {}),
    "short_horizon": ({"n_steps": 4, "step_time": 0.6, "step_length": 0.15},
                      {"preview_horizon": 0.6}),
    "footsteps": ({}, {"footsteps": _FOOTSTEPS}),
    # the pattern sample's window lengths (pattern_window_sizes: 250, 500, 1000, 2000): a
    # horizon of exactly one (500 samples) and one that needs the longest (1200 samples)
    "window_boundary": ({"n_steps": 3}, {"preview_horizon": 2.5}),
    "long_horizon": ({"n_steps": 3}, {"preview_horizon": 6.0}),
}  # fmt: skip


@pytest.mark.fmu
@pytest.mark.parametrize("variant", list(_VARIANTS))
def test_plan_variants_equal_in_process(native_fmu_dir: Path, variant: str) -> None:
    """The FMU's parameters (gait, ``preview_horizon``, the ``footsteps`` text) give the
    in-process preview of the same plan (the same generated gains for that COM height and
    horizon), to round-off."""
    from cpmodel.plant import LipPlantParameters
    from cpmodel.simulation import simulate_preview
    from fmu.cosim import build_system

    gait, extra = _VARIANTS[variant]
    params = GaitParameters(**gait)
    text = extra.get("footsteps")
    plan = GaitPlan.from_footsteps(text, params) if text else GaitPlan.from_parameters(params)
    plant = LipPlantParameters(com_height=plan.params.com_height, zmp_lag=0.02)
    sim = build_system("preview", native_fmu_dir, plan=plan, plant=plant)
    sim.instances["controller"].start_values.update(extra)
    try:
        a = sim.run(plan.duration + 0.2).columns
    finally:
        sim.close()
    horizon = extra.get("preview_horizon", 1.6)
    zc = plan.params.com_height
    gains = compute_preview_gains(zc, plan.params.gravity, horizon=horizon)
    b = simulate_preview(plan, plant=plant, gains=gains, extra_time=0.2)
    assert len(a["time"]) == len(b.time)
    cols = ("com_x", "com_y", "com_vx", "com_vy", "zmp_cmd_x", "zmp_cmd_y", "zmp_des_x",
            "zmp_des_y", "cp_x", "cp_y", "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y",
            "foot_left_x", "foot_left_y", "foot_left_z", "foot_right_x", "foot_right_y")
    err = max(float(np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k])))) for k in cols)
    assert err <= 1e-12  # as test_native_equals_in_process_with_the_generated_gains
    np.testing.assert_array_equal(a["step_index"], b["step_index"])
    assert a["walking_done"][-1] == 1


@pytest.mark.fmu
def test_c_host_without_python(native_fmu_dir: Path, tmp_path: Path) -> None:
    """The native PreviewController and LipPlant in tests/c_host/cpw_host.c, a C importer run
    with an empty environment (no Python in the process): the trajectory of the fmpy run
    (bitwise: the same binaries, the same calls), hence the golden's within TRAJ_TOL."""
    import shutil
    import subprocess
    import zipfile

    from fmpy import read_model_description

    from fmu._slave_common import value_references
    from fmu.cosim import run_cosim
    from fmu.native_build import NATIVE_SOURCE_DIR

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("needs a C compiler")
    host = tmp_path / "cpw_host"
    src = Path(__file__).parent / "c_host" / "cpw_host.c"
    subprocess.run([cc, "-O1", "-std=c99", "-I", str(NATIVE_SOURCE_DIR / "fmi2"), "-o",
                    str(host), str(src), "-ldl"], check=True)  # fmt: skip
    libs, guids = {}, {}
    for model in (_CTRL, _PLANT):
        with zipfile.ZipFile(native_fmu_dir / f"{model}.fmu") as zf:
            zf.extractall(tmp_path / model)
        libs[model] = tmp_path / model / "binaries" / "linux64" / f"{model}.so"
        guids[model] = read_model_description(str(native_fmu_dir / f"{model}.fmu")).guid
    plan = default_gait()
    cmd = [str(host), "run", str(libs[_CTRL]), guids[_CTRL], str(libs[_PLANT]), guids[_PLANT],
           repr(plan.duration), repr(_H)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env={}, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    ref = run_cosim("preview", native_fmu_dir, plan=plan,
                    plant=_nominal_plant(plan))  # fmt: skip
    assert rows.shape[0] == len(ref.time)
    # the host prints time, the Real outputs of value references 6..22, the plant's COM state
    # and ZMP, support and step index
    vrs = value_references(_CTRL)
    names = sorted((vr, n) for n, vr in vrs.items() if 6 <= vr <= 22)
    assert [vr for vr, _ in names] == list(range(6, 23))
    cols = [n for _, n in names] + ["com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y"]
    for j, name in enumerate(cols, start=1):
        np.testing.assert_array_equal(rows[:, j], ref[name], err_msg=name)
    np.testing.assert_array_equal(rows[:, -2], ref["support"])
    np.testing.assert_array_equal(rows[:, -1], ref["step_index"])


def _nominal_plant(plan: GaitPlan) -> Any:
    """The plant of the ``nominal`` benchmark scenario (what the C host's defaults are)."""
    from verification.scenarios import get_scenario

    return get_scenario("nominal").plant(plan.params.com_height, plan.params.gravity)
