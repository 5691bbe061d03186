r"""Online step adjustment (issue 10): the next foothold and the step duration from the CP.

Beyond the paper (its future work: "online adjustment of footprint positions ... push
recovery"), in the variables of Khadiv et al. ("Walking control based on step timing
adaptation", IEEE T-RO 2020): the landing position :math:`u` of the swing foot, the scaled
step duration :math:`\sigma = e^{\omega (T - T_n)}` and the end-of-step CP offset
:math:`b = \xi_T - u`.

With the ZMP held at :math:`p_0` (the caller's choice: the ZMP the ankle can hold, see
:func:`cpmodel.cp_system.build_cp_step_adjust`), the CP at touch-down is
(eq. 13) :math:`\xi_T = p_0 + e^{\omega (T - \tau)} (\xi - p_0) = p_0 + \sigma\, d`,
:math:`d = e^{\omega (T_n - \tau)} (\xi - p_0)`: linear in :math:`\sigma`. When
:math:`\xi_T` is the planned end-of-step CP nothing moves. The adjuster solves

.. math::

    \min_{u, \sigma}\; w_u \|u - u_n\|^2 + w_b \|\xi_T(\sigma) - u - b_n\|^2
    + w_\sigma (\sigma - 1)^2

with :math:`u` in the reachable box of the stance foot's frame (forward
:math:`|l| \le l_{max}`, lateral :math:`w_{min} \le w \le w_{max}` to the swing foot's own
side: no leg crossing, no foot collision) and :math:`\sigma \in [\sigma_{lo},
\sigma_{hi}]` (the step time within its limits, and no shorter than the time already spent
plus the swing's lock time); :math:`u_n, b_n` are the planned landing and end-of-step offset.
The norms are invariant under the rotation into the stance frame, where the box is axis
aligned, so for a fixed :math:`\sigma` the minimiser over :math:`u` is the clip of the
unconstrained one, :math:`v = \mathrm{clip}((w_u v_n + w_b E(\sigma)) / (w_u + w_b))`
(:math:`E = \xi_T - b_n` in the stance frame). The reduced cost :math:`J(\sigma)` is then
convex, piecewise quadratic and continuously differentiable (the derivative is the
envelope-theorem one, continuous in :math:`\sigma`), so its minimiser on the interval is an
end of the interval or the stationary point of one of its pieces. A piece is an active set:
each of the two coordinates free, at its lower or at its upper bound (9 pieces); the
adjuster evaluates the exact :math:`J` at the 9 clipped stationary points and the two ends
and keeps the best: an explicit, exact active-set solution (no iterations; generated C has
no loops), with the same result as a QP solver to round-off (tests compare with CasADi's
``qrqp``). Without timing adaptation :math:`\sigma = 1`.

Deadband: if the predicted CP error at the nominal timing, :math:`\|E(1) - v_n\|`, is
below ``adjust_deadband`` nothing moves; above, the error is shrunk by the deadband before
the solve, so the footholds change continuously with the disturbance.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

__all__ = ["build_step_adjuster"]


def _clip(x: ca.SX, lo: ca.SX, hi: ca.SX) -> ca.SX:
    return ca.fmin(ca.fmax(x, lo), hi)


@cache
def build_step_adjuster() -> ca.Function:
    r"""The adjuster's QP, solved exactly (module docstring).

    ``(stance, swing_left, landing, cp_eos, zmp, cp, time_in_phase, duration, omega,
    timing, limits, weights, deadband, lock_time) -> (landing_adjusted, duration_adjusted,
    active)``: ``stance`` (x, y, yaw) the stance foot, ``swing_left`` 1 if the left foot
    swings, ``landing`` (x, y) the planned landing, ``cp_eos`` the planned end-of-step CP,
    ``zmp`` the ZMP held until touch-down, ``cp`` the measured CP, ``duration`` the planned
    step duration :math:`T_n`, ``timing`` 1 to adapt the step time, ``limits`` =
    (``max_step_length``, ``min_step_width``, ``max_step_width``, ``min_step_time``,
    ``max_step_time``), ``weights`` = (:math:`w_u, w_b, w_\sigma`); ``active`` is 1 if the
    deadband was exceeded.
    """
    stance, left = ca.SX.sym("stance", 3), ca.SX.sym("swing_left")
    u_n, eos, p0, xi = (ca.SX.sym(n, 2) for n in ("landing", "cp_eos", "zmp", "cp"))
    tau, t_n, w = ca.SX.sym("time_in_phase"), ca.SX.sym("duration"), ca.SX.sym("omega")
    timing, lim, wts = ca.SX.sym("timing"), ca.SX.sym("limits", 5), ca.SX.sym("weights", 3)
    deadband, lock = ca.SX.sym("deadband"), ca.SX.sym("lock_time")
    max_len, min_w, max_w, min_t, max_t = (lim[i] for i in range(5))
    wu, wb, ws = wts[0], wts[1], wts[2]
    c, s = ca.cos(stance[2]), ca.sin(stance[2])
    sign = ca.if_else(left > 0.5, 1.0, -1.0)  # lateral axis towards the swing foot's side

    def to_frame(v: ca.SX) -> ca.SX:  # world offset -> (forward, lateral to the swing side)
        return ca.vertcat(c * v[0] + s * v[1], sign * (-s * v[0] + c * v[1]))

    b_n = eos - u_n  # planned end-of-step offset
    v_n = to_frame(u_n - stance[:2])
    e0 = to_frame(p0 - b_n - stance[:2])  # E(sigma) = e0 + sigma e1
    e1 = to_frame(ca.exp(w * (t_n - tau)) * (xi - p0))
    err = e0 + e1 - v_n  # predicted error at the nominal timing
    size = ca.norm_2(err)
    active = size > deadband
    shrink = ca.if_else(active, (size - deadband) / ca.fmax(size, 1e-300), 0.0)
    e0 = v_n + shrink * err - e1  # the error shrunk by the deadband (at sigma = 1)
    lo = ca.vertcat(-max_len, min_w)
    hi = ca.vertcat(max_len, max_w)
    k_free = wu * wb / (wu + wb)

    def v_of(sig: ca.SX) -> ca.SX:
        return _clip((wu * v_n + wb * (e0 + sig * e1)) / (wu + wb), lo, hi)

    def cost(sig: ca.SX) -> ca.SX:
        v = v_of(sig)
        r_u, r_b = v - v_n, e0 + sig * e1 - v
        return wu * ca.dot(r_u, r_u) + wb * ca.dot(r_b, r_b) + ws * (sig - 1.0) ** 2

    # the step time: within its limits and no shorter than what has passed plus the lock
    t_lo = ca.fmax(min_t, tau + lock)
    t_hi = ca.fmax(max_t, t_lo)
    s_lo = ca.exp(w * (t_lo - t_n))
    s_hi = ca.exp(w * (t_hi - t_n))
    candidates = [s_lo, s_hi]
    for a0 in range(3):  # coordinate 0: free, lower, upper
        for a1 in range(3):
            num, den = ws * 1.0, ws
            for i, state in ((0, a0), (1, a1)):
                a = k_free if state == 0 else wb
                target = v_n[i] if state == 0 else (lo[i] if state == 1 else hi[i])
                num = num - a * e1[i] * (e0[i] - target)
                den = den + a * e1[i] * e1[i]
            candidates.append(_clip(num / ca.fmax(den, 1e-300), s_lo, s_hi))
    best, best_cost = candidates[0], cost(candidates[0])
    for cand in candidates[1:]:
        cc = cost(cand)
        better = cc < best_cost
        best = ca.if_else(better, cand, best)
        best_cost = ca.if_else(better, cc, best_cost)
    sigma = ca.if_else(timing > 0.5, best, 1.0)
    v = v_of(sigma)
    # back to the world frame
    fwd, lat = v[0], sign * v[1]
    landing = stance[:2] + ca.vertcat(c * fwd - s * lat, s * fwd + c * lat)
    duration = t_n + ca.log(sigma) / w
    landing = ca.if_else(active, landing, u_n)
    duration = ca.if_else(active, duration, t_n)
    return ca.Function(
        "step_adjuster",
        [stance, left, u_n, eos, p0, xi, tau, t_n, w, timing, lim, wts, deadband, lock],
        [landing, duration, ca.if_else(active, 1.0, 0.0)],
        ["stance", "swing_left", "landing", "cp_eos", "zmp", "cp", "time_in_phase",
         "duration", "omega", "timing", "limits", "weights", "deadband", "lock_time"],
        ["landing_adjusted", "duration_adjusted", "active"],
        {"cse": True},
    )  # fmt: skip
