"""Tests of the Kajita 2003 preview-control baseline and its ZMP/COM stabiliser."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
import scipy.linalg

from cpmodel.cp_control import cp_control_law, cp_gain
from cpmodel.errors import InvalidParameterError
from cpmodel.lip import omega as lip_omega
from cpmodel.preview import (
    PatternResult,
    PreviewGains,
    PreviewPatternGenerator,
    PreviewState,
    ZmpComStabilizer,
    build_preview_control,
    build_preview_stabilizer,
    cart_table_matrices,
    compute_preview_gains,
)

DT = 0.005  # cart-table sample time [s]
TS = 0.001  # control period of the lead's loop [s]
Z_NOTES = 0.814  # COM height of the NOTES.md reference gains [m]
Z_GAIT = 0.80  # default gait COM height [m]


@pytest.fixture(scope="module")
def gains_notes() -> PreviewGains:
    return compute_preview_gains(Z_NOTES)


@pytest.fixture(scope="module")
def gains() -> PreviewGains:
    return compute_preview_gains(Z_GAIT)


def gait_reference() -> tuple[np.ndarray, np.ndarray]:
    """Own default-gait-like reference: 1 s initial double support at the centre, then five
    0.8 s steps with the ZMP alternating y = +-0.1 and x advancing 0.1 m per step, then rest at
    the centre of the final feet (x = 0.45) from t = 5 s on."""
    times = np.array([0.0, 1.0, 1.8, 2.6, 3.4, 4.2, 5.0])
    values = np.array(
        [[0.0, 0.0], [0.0, 0.1], [0.1, -0.1], [0.2, 0.1], [0.3, -0.1], [0.4, 0.1], [0.45, 0.0]]
    )
    return times, values


def reference_loop(
    g: PreviewGains, ref: np.ndarray, n_samples: int, com0: float = 0.0
) -> np.ndarray:
    """Textbook Kajita loop (1-D, plain scalars), independent of the module's vectorisation.

    ``ref[k]`` is the reference at sample k (length >= n_samples + N). Returns the cart-table
    states x_k, shape (n_samples, 3). Includes the start-at-rest constant u_off.
    """
    N = g.n_preview
    A, B, C = np.array(g.A), np.array(g.B), np.array(g.C)
    x = np.array([com0, 0.0, 0.0])
    u_off = g.Gx[0] * com0 + sum(g.Gd[j - 1] * ref[j - 1] for j in range(1, N + 1))
    s = 0.0
    out = np.empty((n_samples, 3))
    for k in range(n_samples):
        out[k] = x
        s += C @ x - ref[k]
        preview = sum(g.Gd[j - 1] * ref[k + j] for j in range(1, N + 1))
        u = u_off - g.Gi * s - g.Gx @ x - preview
        x = A @ x + B * u
    return out


# ---------------------------------------------------------------------------------------------
# Gains
# ---------------------------------------------------------------------------------------------


def test_gains_match_notes(gains_notes: PreviewGains) -> None:
    # NOTES.md quotes Gi = 618.7 and Gx = [72719, 21550, 177], i.e. rounded to 3-5 significant
    # digits; 1e-3 relative covers that rounding (177 vs 177.01 is 7e-5) and nothing more.
    assert gains_notes.Gi == pytest.approx(618.7, rel=1e-3)
    np.testing.assert_allclose(gains_notes.Gx, [72719.0, 21550.0, 177.0], rtol=1e-3)
    assert gains_notes.n_preview == 320
    # the closed loop of the augmented system is stable
    assert np.max(np.abs(gains_notes.closed_loop_poles)) < 1.0


def test_riccati_agrees_with_scipy(gains_notes: PreviewGains) -> None:
    At, Bt, Qt = gains_notes.augmented_system()
    R = np.array([[gains_notes.R]])
    P = scipy.linalg.solve_discrete_are(At, Bt, Qt, R)
    # two DARE solvers (python-control/slycot vs scipy's QZ); 1e-8 relative is far above the
    # round-off of either (measured ~1e-10) and far below any modelling difference
    np.testing.assert_allclose(gains_notes.riccati, P, rtol=1e-8, atol=1e-8 * np.abs(P).max())
    # gains recomputed from scipy's P by the textbook formula agree to the same order
    S = gains_notes.R + (Bt.T @ P @ Bt)[0, 0]
    K = (Bt.T @ P @ At) / S
    assert gains_notes.Gi == pytest.approx(K[0, 0], rel=1e-8)
    np.testing.assert_allclose(gains_notes.Gx, K[0, 1:], rtol=1e-8)


def test_preview_gain_sign_convention(gains: PreviewGains) -> None:
    # Kajita's convention used here: Gd(1) = -Gi and every preview gain is negative
    assert gains.Gd[0] == -gains.Gi
    assert np.all(gains.Gd < 0.0)
    with pytest.raises(ValueError, match="read-only"):
        gains.Gd[0] = 0.0


def test_preview_gains_decay_within_horizon(gains_notes: PreviewGains, gains: PreviewGains) -> None:
    for g in (gains_notes, gains):
        lead = np.arange(1, g.n_preview + 1) * g.dt  # preview time of Gd[j-1] [s]
        peak = np.max(np.abs(g.Gd))
        late = np.max(np.abs(g.Gd[lead > 1.5]))
        # NOTES.md: below 1 % of the early value by about 1.5 s (measured 0.59 % at
        # z_c = 0.814 m, 0.57 % at 0.8 m)
        assert late < 0.01 * peak
        # and monotonic decay after the peak (no resurgence near the end of the horizon)
        ipeak = int(np.argmax(np.abs(g.Gd)))
        assert np.all(np.diff(np.abs(g.Gd[ipeak:])) < 0.0)


def test_cart_table_is_exact_discretisation() -> None:
    # A, B are the exact ZOH discretisation of the continuous triple integrator
    A, B, _ = cart_table_matrices(Z_GAIT, dt=DT)
    M = np.zeros((4, 4))
    M[0, 1] = M[1, 2] = M[2, 3] = 1.0
    E = scipy.linalg.expm(M * DT)
    np.testing.assert_allclose(A, E[:3, :3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(B, E[:3, 3], rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------------------------
# Step response, optimality, invariance
# ---------------------------------------------------------------------------------------------


def _overshoot(zmp: np.ndarray, step: float) -> float:
    return float((zmp.max() - step) / step)


def test_zmp_step_response_overshoot(gains_notes: PreviewGains) -> None:
    step, t_step = 0.1, 2.0
    gen = PreviewPatternGenerator(gains_notes, [0.0, t_step], [[0.0, 0.0], [step, 0.0]])
    t = np.arange(0, 1601) * DT  # 8 s on the 5 ms grid
    res = gen.generate(t)
    ov = _overshoot(res.zmp[:, 0], step)
    # correct sign convention: ~3 % (measured 3.16 %); the bound is the 5 %
    assert 0.02 < ov < 0.05
    # the COM ends at the step, at rest (6 s after the step; residual measured ~5e-11 m)
    assert res.com[-1, 0] == pytest.approx(step, abs=1e-8)
    assert abs(res.com_vel[-1, 0]) < 1e-8
    # y untouched
    assert np.max(np.abs(res.com[:, 1])) == 0.0

    # the trap of NOTES.md: mixing conventions (Gd(1) = +Gi, the rest as Kajita) -> ~38 %
    mixed = np.array(gains_notes.Gd)
    mixed[0] = gains_notes.Gi
    N = gains_notes.n_preview
    ref = np.where(np.arange(1601 + N) * DT >= t_step, step, 0.0)
    A, B, C = gains_notes.A, gains_notes.B, gains_notes.C
    x, s, zmp = np.zeros(3), 0.0, []
    for k in range(1601):
        zmp.append(C @ x)
        s += C @ x - ref[k]
        x = A @ x + B * (-gains_notes.Gi * s - gains_notes.Gx @ x - mixed @ ref[k + 1 : k + 1 + N])
    assert _overshoot(np.array(zmp), step) > 0.3


def test_pattern_is_the_lq_optimum_from_rest(gains: PreviewGains) -> None:
    """Independent computation: the whole LQ problem (Qe e^2 + R du^2, Qx = 0) solved as one
    least-squares problem over 5 s with the full future known. A ZMP step at 1 s lies inside
    the first preview window, so this also checks the start-at-rest constant u_off."""
    H, t_step, step = 1000, 1.0, 0.1
    At, Bt, _ = gains.augmented_system()
    r = np.where(np.arange(H + 1) * DT >= t_step, step, 0.0)
    # e_{k+1} as a linear function of du_0..du_k, plus the free response to the reference
    imp = np.empty(H)
    z = Bt[:, 0].copy()
    for i in range(H):
        imp[i] = z[0]
        z = At @ z
    M = np.zeros((H, H))
    for k in range(H):
        M[k:, k] = imp[: H - k]
    e_free = np.empty(H)
    z = np.zeros(4)
    for k in range(H):
        z = At @ z
        z[0] -= r[k + 1] - r[k]
        e_free[k] = z[0]
    lhs = np.vstack([np.sqrt(gains.Qe) * M, np.sqrt(gains.R) * np.eye(H)])
    rhs = np.concatenate([-np.sqrt(gains.Qe) * e_free, np.zeros(H)])
    du = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
    e_batch = M @ du + e_free

    gen = PreviewPatternGenerator(gains, [0.0, t_step], [[0.0, 0.0], [step, 0.0]])
    t = np.arange(1, H + 1) * DT
    e_preview = gen.generate(t).zmp[:, 0] - r[1:]
    # compare the first 4 s (the batch problem ends at 5 s with a free tail); the preview
    # window always contains the single step, so the only differences are round-off and the
    # least-squares conditioning (cond ~3e6): measured 2e-10 m
    np.testing.assert_allclose(e_preview[:800], e_batch[:800], rtol=0, atol=1e-8)


def test_rest_and_translation_invariance(gains: PreviewGains) -> None:
    times, values = gait_reference()
    t = np.arange(0, 8001) * TS
    base = PreviewPatternGenerator(gains, times, values).generate(t)
    shift = np.array([0.37, -1.25])
    moved = PreviewPatternGenerator(gains, times, values + shift).generate(t)
    # a translated plan gives the translated pattern (the u_off constant makes the law
    # invariant); 1e-9 m covers round-off of gains ~7e4 times coordinates ~1
    np.testing.assert_allclose(moved.com, base.com + shift, rtol=0, atol=1e-9)
    np.testing.assert_allclose(moved.com_vel, base.com_vel, rtol=0, atol=1e-9)
    # standing at rest on a constant reference away from the origin stays exactly at rest
    still = PreviewPatternGenerator(gains, [0.0], [shift]).generate(t)
    np.testing.assert_allclose(still.com, np.broadcast_to(shift, still.com.shape), atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Gait-like reference: anticipation, tracking, interpolation, state
# ---------------------------------------------------------------------------------------------


def test_anticipation(gains: PreviewGains) -> None:
    times, values = gait_reference()
    t = np.arange(0, 8001) * TS
    res = PreviewPatternGenerator(gains, times, values).generate(t)
    before = 0.1  # look 0.1 s before each ZMP step [s]
    for i in range(1, len(times)):
        direction = np.sign(values[i] - values[i - 1])
        k = round((times[i] - before) / TS)
        for axis in (0, 1):
            if direction[axis] != 0.0:
                # the COM already moves towards the upcoming ZMP (5 cm/s at least)
                assert direction[axis] * res.com_vel[k, axis] > 0.05, (i, axis)
    # the first lateral shift at 1 s: the COM has left the centre line well before it
    k_first = round(0.9 / TS)
    assert res.com[k_first, 1] > 0.02  # measured 3.1 cm
    assert res.com[k_first, 0] > 0.0  # x anticipates the forward step at 1.8 s already
    # ...which needs the ZMP to move away first (the non-minimum-phase dip)
    assert res.zmp[: int(1.0 / TS), 1].min() < -1e-3


def test_nominal_zmp_tracking_bounds(gains: PreviewGains) -> None:
    times, values = gait_reference()
    t = np.arange(0, 8001) * TS
    res = PreviewPatternGenerator(gains, times, values).generate(t)
    err = res.zmp_error()
    jumps = np.abs(np.diff(values, axis=0)).max(axis=0)  # largest step per axis [m]
    # (i) at a reference jump the error is intrinsic: the cart-table ZMP is continuous (the
    # acceleration is), so at least half the jump is missed on one side; measured 0.57 jump
    assert np.all(res.max_zmp_error() <= 0.6 * jumps)
    assert np.all(res.max_zmp_error() >= 0.5 * jumps)
    # (ii) away from the jumps (> 50 ms) only the preview ripple remains, bounded by the
    # single-step overshoot (3.2 %) times the largest jump: 3.5 mm in x, 7 mm in y
    # (measured 0.8 mm and 6.1 mm)
    far = np.min(np.abs(t[:, None] - times[None, 1:]), axis=1) > 0.05
    assert np.all(np.max(np.abs(err[far]), axis=0) <= 0.035 * jumps)
    # (iii) RMS over the 8 s walk: measured 3.4 mm (x) and 7.1 mm (y)
    rms = res.rms_zmp_error()
    assert rms[0] < 0.004 and rms[1] < 0.008
    # the walk ends at rest at the final ZMP (3 s after the last change)
    np.testing.assert_allclose(res.com[-1], values[-1], atol=1e-5)


def test_samples_match_textbook_loop(gains: PreviewGains) -> None:
    times, values = gait_reference()
    n = 1601
    gen = PreviewPatternGenerator(gains, times, values)
    res = gen.generate(np.arange(n) * DT)
    for axis in (0, 1):
        ref = gen.zmp_reference(np.arange(n + gains.n_preview + 1) * DT)[:, axis]
        x = reference_loop(gains, ref, n)
        # same arithmetic up to summation order of the preview sums: 1e-12 m
        np.testing.assert_allclose(res.com[:, axis], x[:, 0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.com_vel[:, axis], x[:, 1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.com_acc[:, axis], x[:, 2], rtol=0, atol=1e-10)


def test_interpolation_is_exact_and_continuous(gains: PreviewGains) -> None:
    times, values = gait_reference()
    gen = PreviewPatternGenerator(gains, times, values)
    t = np.arange(0, 4001) * TS
    res = gen.generate(t)
    # (a) between samples: the cubic equals the exact solution of the triple integrator with
    # the held jerk, computed with expm from the previous 5 ms sample (independent)
    samples = gen.generate(np.arange(0, 801) * DT)
    M = np.zeros((4, 4))
    M[0, 1] = M[1, 2] = M[2, 3] = 1.0
    for i in range(0, 4000, 7):
        k, tau = divmod(i, 5)
        tau_s = tau * TS
        nxt = np.stack([samples.com[k + 1], samples.com_vel[k + 1], samples.com_acc[k + 1]])
        cur = np.stack([samples.com[k], samples.com_vel[k], samples.com_acc[k]])
        jerk = (nxt[2] - cur[2]) / DT  # held jerk, from the samples
        z = scipy.linalg.expm(M * tau_s) @ np.vstack([cur, jerk])
        np.testing.assert_allclose(res.com[i], z[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.com_vel[i], z[1], rtol=0, atol=1e-11)
        zmp = z[0] - gains.com_height / gains.gravity * z[2]
        np.testing.assert_allclose(res.zmp[i], zmp, rtol=0, atol=1e-11)
    # (b) at the sample instants the 1 ms pattern is the 5 ms sample itself
    np.testing.assert_array_equal(res.com[::5], samples.com)
    # (c) continuity across sample instants: left limits equal the values (C^2 of position)
    tk = np.arange(1, 800) * DT
    eps = 1e-7  # [s]
    left, right = gen.generate(tk - eps), gen.generate(tk + eps)
    jerk_max = np.max(np.abs(np.diff(samples.com_acc, axis=0))) / DT
    assert np.max(np.abs(right.com - left.com)) <= 2 * eps * np.max(np.abs(res.com_vel)) + 1e-12
    assert np.max(np.abs(right.com_acc - left.com_acc)) <= 2 * eps * jerk_max + 1e-12
    # (d) the velocity is the derivative of the position (central differences, h = 1e-5 s:
    # truncation error h^2/6 * |jerk| ~ 1e-10 m/s)
    h = 1e-5
    tm = t[3:-3] + 0.37 * TS
    d = (gen.generate(tm + h).com - gen.generate(tm - h).com) / (2 * h)
    np.testing.assert_allclose(gen.generate(tm).com_vel, d, rtol=0, atol=1e-8)


def test_generate_equals_stepwise_pattern(gains: PreviewGains) -> None:
    times, values = gait_reference()
    gen = PreviewPatternGenerator(gains, times, values)
    t = np.arange(0, 8001) * TS
    res = gen.generate(t)
    rows = [gen.pattern(float(ti)) for ti in t]
    com = np.array([r[0] for r in rows])
    vel = np.array([r[1] for r in rows])
    zmp = np.array([r[2] for r in rows])
    # same recursion, preview sums summed in a different order: 1e-12
    np.testing.assert_allclose(com, res.com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel, res.com_vel, rtol=0, atol=1e-12)
    np.testing.assert_allclose(zmp, res.zmp, rtol=0, atol=1e-12)
    assert isinstance(res, PatternResult)
    np.testing.assert_array_equal(res.zmp_ref, gen.zmp_reference(t))


def test_state_round_trip(gains: PreviewGains) -> None:
    times, values = gait_reference()
    gen = PreviewPatternGenerator(gains, times, values)
    for ti in np.arange(0, 2001) * TS:
        gen.pattern(float(ti))
    saved = gen.get_state()
    # the flat form saved before every period: to_array's numbers, then the tail
    np.testing.assert_array_equal(gen.state_array(), saved.to_array())
    tail = np.array([7.0, -1.0])
    np.testing.assert_array_equal(gen.state_array(tail), np.r_[saved.to_array(), tail])
    later = np.arange(2001, 3001) * TS
    first = np.array([np.concatenate(gen.pattern(float(ti))) for ti in later])
    with pytest.raises(InvalidParameterError, match="only runs forward"):
        gen.pattern(1.0)
    gen.set_state(saved)
    again = np.array([np.concatenate(gen.pattern(float(ti))) for ti in later])
    np.testing.assert_array_equal(first, again)  # bit-identical replay
    # flat-vector form (for FMU state serialisation)
    restored = PreviewState.from_array(saved.to_array())
    gen.set_state(restored)
    np.testing.assert_array_equal(
        np.array([np.concatenate(gen.pattern(float(ti))) for ti in later]), first
    )
    assert restored.sample == saved.sample == 400
    # reset goes back to the start
    gen.reset()
    assert gen.sample == 0
    np.testing.assert_array_equal(gen.pattern(0.0)[0], gen.com0)


# ---------------------------------------------------------------------------------------------
# Stabiliser
# ---------------------------------------------------------------------------------------------


def test_pole_placement() -> None:
    w = lip_omega(Z_GAIT)
    for poles in [(-2 * w, -2 * w), (-5.0, -9.0), (-6 + 2j, -6 - 2j)]:
        st = ZmpComStabilizer.from_poles(w, poles)
        got = np.sort_complex(st.poles())
        np.testing.assert_allclose(got, np.sort_complex(np.array(poles)), rtol=1e-6, atol=1e-6)
    st = ZmpComStabilizer.from_poles(w)
    assert st.gain_position == pytest.approx(5.0)
    assert st.gain_velocity == pytest.approx(4.0 / w)


def test_cp_law_is_a_special_case() -> None:
    # eq. (12) with a constant reference = this law with poles {-w, -(K-1) w}
    w, dT = lip_omega(Z_GAIT), 0.05
    K = cp_gain(w, dT)
    st = ZmpComStabilizer.from_poles(w, (-w, -(K - 1) * w))
    assert st.gain_position == pytest.approx(K, rel=1e-12)
    assert st.gain_velocity == pytest.approx(K / w, rel=1e-12)
    rng = np.random.default_rng(7)
    scale = np.array([0.05, 0.2, 0.05])[:, None, None]  # [m], [m/s], [m]
    c, v, c_ref = rng.normal(size=(3, 10, 2)) * scale
    p_ours = st.command(c, v, c_ref, np.zeros((10, 2)), c_ref)
    p_cp = cp_control_law(c + v / w, c_ref, w, dT)
    np.testing.assert_allclose(p_ours, p_cp, rtol=0, atol=1e-12)


def test_lqr_gains_match_symmetric_root_locus() -> None:
    # LQR poles are the stable roots of (s^2 - w^2)^2 + q w^4 = 0 (symmetric root locus of
    # G(s) = -w^2/(s^2 - w^2)); an independent closed form for the trade-off design
    w = lip_omega(Z_GAIT)
    prev = 1.0
    for q in (0.1, 1.0, 10.0, 100.0):
        st = ZmpComStabilizer.from_lqr(w, q)
        s2 = w**2 * (1 + 1j * np.sqrt(q))
        root = np.sqrt(s2)
        root = -root if root.real > 0 else root
        ref = ZmpComStabilizer.from_poles(w, (root, np.conj(root)))
        assert st.gain_position == pytest.approx(ref.gain_position, rel=1e-8)
        assert st.gain_velocity == pytest.approx(ref.gain_velocity, rel=1e-8)
        # more weight on the COM error -> more ZMP spent per metre of COM error
        assert st.gain_position > prev
        prev = st.gain_position


def test_stable_with_zmp_lag() -> None:
    st = ZmpComStabilizer.from_poles(lip_omega(Z_GAIT))
    for T in np.linspace(0.0, 0.1, 21):
        assert np.max(st.poles(T).real) < 0.0, T
    # eigenvalues vs the Routh bound T < Kv / Kx (0.229 s here): two independent criteria
    T_max = st.max_stable_zmp_lag
    assert T_max == pytest.approx(0.8 / lip_omega(Z_GAIT))
    assert np.max(st.poles(0.99 * T_max).real) < 0.0
    assert np.max(st.poles(1.01 * T_max).real) > 0.0


def _lip_step(w: float, T: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of the LIP (+ first-order ZMP lag T) over h."""
    if T == 0.0:
        Ac = np.array([[0.0, 1.0], [w * w, 0.0]])
        Bc = np.array([[0.0], [-w * w]])
    else:
        Ac = np.array([[0.0, 1.0, 0.0], [w * w, 0.0, -w * w], [0.0, 0.0, -1.0 / T]])
        Bc = np.array([[0.0], [0.0], [1.0 / T]])
    n = Ac.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = Ac, Bc
    E = scipy.linalg.expm(M * h)
    return E[:n, :n], E[:n, n]


@pytest.mark.parametrize("zmp_lag", [0.0, 0.05], ids=["ideal", "lag50ms"])
def test_closed_loop_with_lip(gains: PreviewGains, zmp_lag: float) -> None:
    """Pattern + stabiliser on the LIP (1 ms loop, ZOH): initial COM error and a push."""
    w = lip_omega(Z_GAIT)
    st = ZmpComStabilizer.from_poles(w)
    times, values = gait_reference()
    t = np.arange(0, 8001) * TS
    pat = PreviewPatternGenerator(gains, times, values).generate(t)
    Ad, Bd = _lip_step(w, zmp_lag, TS)
    n = Ad.shape[0]
    z = np.zeros((n, 2))
    z[0] = [0.02, -0.01]  # initial COM error [m]
    if n == 3:
        z[2] = z[0] - [0.02, -0.01]  # real ZMP starts at the pattern ZMP
    err = np.empty((t.size, 2))
    for i in range(t.size):
        if i == 3000:  # push at t = 3 s: +0.1 m/s in x and -0.1 m/s in y
            z[1] += [0.1, -0.1]
        err[i] = z[0] - pat.com[i]
        p_cmd = st.command(z[0], z[1], pat.com[i], pat.com_vel[i], pat.zmp[i])
        z = Ad @ z + np.outer(Bd, p_cmd)
    worst = np.max(np.abs(err), axis=1)
    # the initial 2 cm error is gone before the first step (poles at -2w = -7 1/s)
    assert worst[900:1000].max() < 5e-4  # measured 0.27 mm (ideal), 0.29 mm (lag)
    if zmp_lag == 0.0:
        # the pattern is LIP-consistent: walking adds only the 1 ms ZOH error (0.15 mm)
        assert worst[1000:3000].max() < 5e-4
        # the 0.1 m/s push shows (5.2 mm peak) and is gone 1.5 s later (0.04 mm)
        assert 1e-3 < worst[3000:4500].max() < 1e-2
        assert worst[4500:5000].max() < 5e-4
    else:
        # the stabiliser does not model the lag: the fast ZMP transitions of the pattern
        # cost a bounded tracking error (8.4 mm walking, 8.9 mm with the push)
        assert worst[1000:3000].max() < 1.5e-2
        assert worst[3000:5000].max() < 1.5e-2
    # 3 s at rest after the walk: converged (measured < 1e-7 m)
    assert worst[-1] < 1e-5


def test_casadi_law_matches_numpy() -> None:
    """The stabiliser Function, command() (one and many points, broadcast) and the buffered
    control step against the law and eq. (7) typed here."""
    w = lip_omega(Z_GAIT)
    st = ZmpComStabilizer.from_poles(w)
    kx, kv = st.gain_position, st.gain_velocity
    f = build_preview_stabilizer()
    assert f.name() == "preview_stabilizer"
    ctrl = build_preview_control()
    assert ctrl.name() == "preview_control"
    assert ctrl.name_out() == ["zmp_des", "cp", "cp_des"]
    buffered = st.evaluator(w)
    rng = np.random.default_rng(11)
    for _ in range(5):
        c, v, cr, vr, pr = rng.normal(size=(5, 2))
        want = pr + kx * (c - cr) + kv * (v - vr)
        out = f(com=c, com_vel=v, com_ref=cr, com_vel_ref=vr, zmp_ref=pr, gain_position=kx,
                gain_velocity=kv)["zmp_cmd"]  # fmt: skip
        # the same IEEE operations in the same order: equal to round-off of values ~10
        np.testing.assert_allclose(np.array(out).ravel(), want, rtol=0, atol=1e-14)
        np.testing.assert_allclose(st.command(c, v, cr, vr, pr), want, rtol=0, atol=1e-14)
        for i, x in enumerate((c, v, cr, vr, pr)):
            buffered.inputs[i][:] = x
        buffered.evaluate()
        zd, cp, cp_des = buffered.outputs
        np.testing.assert_allclose(zd, want, rtol=0, atol=1e-14)
        np.testing.assert_allclose(cp, c + v / w, rtol=0, atol=1e-15)
        np.testing.assert_allclose(cp_des, cr + vr / w, rtol=0, atol=1e-15)
    many = rng.normal(size=(4, 7, 2))
    ref = np.array([0.1, -0.2])
    got = st.command(many[0], many[1], many[2], many[3], ref)  # (7, 2) with a (2,) broadcast
    want = ref + kx * (many[0] - many[2]) + kv * (many[1] - many[3])
    assert got.shape == (7, 2)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)


def test_closed_loop_matrix_is_the_error_dynamics() -> None:
    """The Jacobian composed of the model's Functions equals the matrix of the docstring."""
    st = ZmpComStabilizer.from_poles(lip_omega(Z_GAIT))
    w2, kx, kv = st.omega**2, st.gain_position, st.gain_velocity
    np.testing.assert_allclose(st.closed_loop_matrix(0.0),
                               [[0.0, 1.0], [w2 * (1.0 - kx), -w2 * kv]], rtol=1e-15, atol=0)
    for T in (0.01, 0.05, 0.2):
        np.testing.assert_allclose(
            st.closed_loop_matrix(T),
            [[0.0, 1.0, 0.0], [w2, 0.0, -w2], [kx / T, kv / T, -1.0 / T]], rtol=1e-15, atol=0,
        )  # fmt: skip

# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"com_height": -0.8}, "`com_height` must be > 0 m"),
        ({"com_height": float("nan")}, "`com_height` must be a finite"),
        ({"com_height": 0.8, "gravity": 0.0}, "`gravity` must be > 0"),
        ({"com_height": 0.8, "dt": 0.0}, "`dt` must be > 0 s"),
        ({"com_height": 0.8, "horizon": 0.001}, "`horizon` must be >= dt"),
        ({"com_height": 0.8, "R": 0.0}, "`R` must be > 0"),
        ({"com_height": 0.8, "Qe": 0.0}, "`Qe` must be > 0"),
        ({"com_height": 0.8, "Qx": -1.0}, "`Qx` must be in"),
    ],
    ids=["neg-height", "nan-height", "zero-g", "zero-dt", "short-horizon", "zero-R", "zero-Qe",
         "neg-Qx"],
)
def test_bad_gain_parameters(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        compute_preview_gains(**kwargs)


@pytest.mark.parametrize(
    ("times", "values", "com0", "match"),
    [
        ([0.0, 0.0], [[0, 0], [1, 1]], None, "strictly increasing"),
        ([0.0, 1.0], [[0, 0]], None, r"shape \(2, 2\)"),
        ([0.0, float("inf")], [[0, 0], [1, 1]], None, "finite"),
        ([0.0], [[0.0, float("nan")]], None, "finite"),
        ([], [], None, "non-empty"),
        ([0.0], [[0.0, 0.0]], [0.0, 0.0, 0.0], r"`com0` must be an array of shape \(2,\)"),
    ],
    ids=["not-increasing", "values-shape", "inf-time", "nan-value", "empty", "com0-shape"],
)
def test_bad_reference(
    gains: PreviewGains, times: list, values: list, com0: list | None, match: str
) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        PreviewPatternGenerator(gains, times, values, com0)


def test_bad_generator_calls(gains: PreviewGains) -> None:
    with pytest.raises(InvalidParameterError, match="`gains` must be a PreviewGains"):
        PreviewPatternGenerator("gains", [0.0], [[0.0, 0.0]])  # type: ignore[arg-type]
    gen = PreviewPatternGenerator(gains, [0.0], [[0.0, 0.0]])
    with pytest.raises(InvalidParameterError, match="`t` must be >= 0 s"):
        gen.pattern(-0.001)
    with pytest.raises(InvalidParameterError, match="`t` must be a finite"):
        gen.pattern(float("nan"))
    with pytest.raises(InvalidParameterError, match="`times` must be finite and >= 0 s"):
        gen.generate([0.0, -1.0])
    with pytest.raises(InvalidParameterError, match="`times` must be a non-empty 1-D"):
        gen.generate([[0.0, 1.0]])
    with pytest.raises(InvalidParameterError, match="both or neither"):
        gen.reset(zmp_ref_times=[0.0])
    with pytest.raises(InvalidParameterError, match="`state` must be a PreviewState"):
        gen.set_state({"sample": 0})  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match=r"shape \(13,\)"):
        PreviewState.from_array(np.zeros(12))


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: ZmpComStabilizer(3.5, 1.0, 1.0), "`gain_position` must be > 1"),
        (lambda: ZmpComStabilizer(3.5, 5.0, 0.0), "`gain_velocity` must be > 0 s"),
        (lambda: ZmpComStabilizer(0.0, 5.0, 1.0), "`omega` must be > 0 1/s"),
        (lambda: ZmpComStabilizer.from_poles(3.5, (1.0, -2.0)), "open left half plane"),
        (lambda: ZmpComStabilizer.from_poles(3.5, (-1 + 1j, -2 - 1j)), "conjugate pair"),
        (lambda: ZmpComStabilizer.from_poles(3.5, (-1.0,)), "two finite complex"),
        (lambda: ZmpComStabilizer.from_lqr(3.5, 0.0), "`com_weight` must be > 0"),
        (lambda: ZmpComStabilizer.from_poles(3.5).poles(-0.01), "`zmp_lag` must be in"),
        (
            lambda: ZmpComStabilizer.from_poles(3.5).command([0, 0, 0], [0, 0], [0, 0], [0, 0],
                                                             [0, 0]),
            r"`com` must be an array of shape \(2,\) or \(N, 2\)",
        ),
        (
            lambda: ZmpComStabilizer.from_poles(3.5).command(
                np.zeros((3, 2)), np.zeros((4, 2)), [0, 0], [0, 0], [0, 0]
            ),
            "broadcast-compatible",
        ),
        (
            lambda: ZmpComStabilizer.from_poles(3.5).command(
                [0, 0], [0, float("nan")], [0, 0], [0, 0], [0, 0]
            ),
            "`com_vel` must be finite",
        ),
    ],
    ids=["Kx<=1", "Kv<=0", "omega0", "unstable-pole", "not-conjugate", "one-pole", "q0",
         "neg-lag", "com-shape", "broadcast", "nan-vel"],
)
def test_bad_stabilizer_input(make: Callable[[], object], match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        make()


def test_pattern_runs_past_the_plan(gains: PreviewGains) -> None:
    # far beyond the last reference change (and beyond the precomputed grid) the stepwise
    # pattern still equals generate() and rests at the final ZMP
    gen = PreviewPatternGenerator(gains, [0.0, 0.5], [[0.0, 0.0], [0.05, -0.02]])
    t = np.arange(0, 12001, 10) * TS  # 12 s, 10 ms apart (crosses several samples per call)
    res = gen.generate(t)
    com = np.array([gen.pattern(float(ti))[0] for ti in t])
    np.testing.assert_allclose(com, res.com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(com[-1], [0.05, -0.02], rtol=0, atol=1e-9)


def test_one_sample_horizon() -> None:
    # the shortest horizon (one pattern sample; the generated recursion has no loop then):
    # Gd = [-Gi], with Gi and Gx those of python-control's dlqr to the DARE's conditioning
    import control

    one = compute_preview_gains(Z_GAIT, horizon=0.005)
    assert one.n_preview == 1
    np.testing.assert_array_equal(one.Gd, [-one.Gi])
    At, Bt, Qt = one.augmented_system()
    K, P, _ = control.dlqr(At, Bt, Qt, np.array([[one.R]]))
    tol = np.linalg.cond(P) * np.finfo(float).eps  # as tests/test_native_preview.py
    assert one.Gi == pytest.approx(K[0, 0], rel=tol)
    np.testing.assert_allclose(one.Gx, np.asarray(K)[0, 1:], rtol=tol)
