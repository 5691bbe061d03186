r"""The preview controller (Kajita 2003 + stabiliser) as a symbolic discrete-time system.

The named CasADi Functions below are the preview controller of :mod:`cpmodel.preview` written
once, symbolically (the equations are in that module's docstring): the cart-table model, the
augmented system, one pattern sample, the cart-table solution between samples, the
stabiliser and its pole placement, and the clamp. :mod:`cpmodel.preview` evaluates them
through buffers (:class:`~cpmodel.preview.PreviewPatternGenerator`, the in-process and the
pythonfmu paths), the native ``PreviewController`` FMU runs the C that CasADi generates from
them (:mod:`fmu.native_build`). The gains too: :func:`~cpmodel.preview.compute_preview_gains`
(in process, pythonfmu) evaluates :func:`build_preview_gains` below, the FMU its generated C;
python-control's ``control.dlqr`` is the independent check (``tests/test_native_preview.py``).

Gains at initialization (``preview_gains``)
-------------------------------------------
The DARE of the integral-augmented cart-table system :math:`(\tilde A, \tilde B, \tilde Q,
R)` (module docstring of :mod:`cpmodel.preview`) is solved by a fixed number
(:data:`SDA_ITERATIONS`) of iterations of the structure-preserving doubling algorithm (SDA;
Chu, Fan, Lin 2005), so that the gains are a closed-form function of ``com_height``,
``gravity``, the pattern sample time ``dt`` and the horizon:

.. math::

    A_0 = \tilde A,\ G_0 = \tilde B R^{-1}\tilde B^T,\ H_0 = \tilde Q,\qquad
    W_k = I + G_k H_k,                                                                  \\
    A_{k+1} = A_k W_k^{-1} A_k,\quad
    G_{k+1} = G_k + A_k W_k^{-1} G_k A_k^T,\quad
    H_{k+1} = H_k + A_k^T H_k W_k^{-1} A_k,

:math:`H_k \to \tilde P` quadratically, with the error of step :math:`k` of order
:math:`\rho^{2^{k+1}}`, :math:`\rho` the spectral radius of the closed loop (0.9965 at
:math:`z_c` = 0.8 m and 1 ms: 2^13 doublings already give 1e-25; the iterations beyond
convergence leave :math:`H_k` unchanged because :math:`A_k` underflows to 0).
The Function also returns the relative Riccati residual
:math:`\|\tilde P - \mathcal R(\tilde P)\|_F / \|\tilde P\|_F`, which the FMU checks. Then
:math:`K = (R + \tilde B^T\tilde P\tilde B)^{-1}\tilde B^T\tilde P\tilde A = [G_i, G_x]` and
Kajita's preview recursion :math:`G_d(1) = -G_i`, :math:`\tilde X(1) = -\tilde A_c^T\tilde P
\tilde I`, :math:`G_d(j) = \tilde B^T\tilde X(j-1)/S`, :math:`\tilde X(j) = \tilde A_c^T
\tilde X(j-1)`, run as a generated loop (``mapaccum``) over :math:`j < N_{max}` with the gains
of :math:`j > N` set to 0, so the horizon :math:`N` is a run-time input.

One sample of the pattern generator (``preview_pattern_init``, ``preview_pattern_advance``)
-----------------------------------------------------------------------------------------
Per axis, the cart-table state :math:`x_k = [c, \dot c, \ddot c]`, the error sum
:math:`s_k`, the held jerk :math:`u_k` and the constant :math:`u_{off}` of the start at rest:

.. math::

    x_{k+1} = A x_k + B u_k,\quad s_{k+1} = s_k + C x_{k+1} - p^{ref}_{k+1},\quad
    u_{k+1} = u_{off} - G_i s_{k+1} - G_x x_{k+1} - \sum_{j=1}^{N} G_d(j)\,p^{ref}_{k+1+j}.

The previewed references :math:`p^{ref}_{k+1..k+N_{max}}` are an input (the host looks them
up in the plan's reference table, :func:`build_preview_reference`); gains past :math:`N` are
0, so the window's tail does not count. The pattern sample also exists for the shorter
windows of :func:`pattern_window_sizes` (one expression, built for each length): the native
PreviewController runs the shortest that holds its horizon, so a sample does not sum the
:math:`N_{max} - N` zero products of the full window (the sums of the longer windows add exact
zeros, so every length gives the same numbers).

One control period (``preview_output``)
---------------------------------------
The exact cart-table solution between samples (:math:`t = t_k + \tau`), the stabiliser and
the CPs (:func:`cpmodel.preview.build_preview_control`) and the clamp of the commanded ZMP to
the support polygon: the projection of Sec. III-D (:func:`cpmodel.projection.
build_projection`) with :math:`\xi = \xi_d = p_d`, which is the Euclidean closest point of
the polygon to :math:`p_d` (case 3) or :math:`p_d` itself (case 1, inside).
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from cpmodel.lip import build_capture_point
from cpmodel.parameters import parameter
from cpmodel.polygon import MAX_VERTICES
from cpmodel.projection import projection_branch

__all__ = [
    "DEFAULT_POLE_FACTOR",
    "DEFAULT_WEIGHTS",
    "GRID_TOL",
    "PATTERN_DT",
    "PATTERN_STATE_SIZE",
    "SDA_ITERATIONS",
    "build_augmented_system",
    "build_cart_table",
    "build_default_stabilizer",
    "build_pattern_point",
    "build_pole_placement",
    "build_preview_clamp",
    "build_preview_control",
    "build_preview_gains",
    "build_preview_horizon",
    "build_preview_output",
    "build_preview_pattern_advance",
    "build_preview_pattern_init",
    "build_preview_reference",
    "build_preview_riccati",
    "build_preview_sample",
    "build_preview_stabilizer",
    "max_preview_samples",
    "pattern_window_sizes",
]

#: Sample time of the pattern generator's cart-table model [s] (Kajita 2003: 5 ms).
PATTERN_DT = 0.005
#: Default weights ``(Qe, Qx, R)`` of the preview LQR (Kajita 2003; NOTES.md).
DEFAULT_WEIGHTS: tuple[float, float, float] = (1.0, 0.0, 1e-6)
#: Default COM-error poles of the stabiliser, as a multiple of omega (both at -2 omega).
DEFAULT_POLE_FACTOR = -2.0
#: Fixed number of SDA doublings of ``preview_riccati`` (enough for spectral radii up to
#: 1 - 1e-4: 2^40 samples of doubling; measured residuals in tests/test_native_preview.py).
SDA_ITERATIONS = 40
#: Largest relative Riccati residual of the generated preview gains that a preview path
#: accepts (:func:`cpmodel.preview.compute_preview_gains` and the native PreviewController
#: FMU): the SDA reaches <= 1e-12 on the tested grid; beyond 1e-6 the DARE is too badly
#: conditioned for double precision, e.g. cond(P) ~ 1e17 at com_height 5 m, gravity 0.1.
RICCATI_RESIDUAL_MAX = 1e-6
#: Tolerance [in samples] when mapping a time onto the pattern grid (as cpmodel.preview).
GRID_TOL = 1e-9
#: Length of the pattern state: sample k, cart-table state (3 x 2, column-major), error sum
#: (2), held jerk (2), jerk offset (2); the layout of PreviewState.to_array.
PATTERN_STATE_SIZE = 13


@cache
def build_cart_table() -> ca.Function:
    """``(com_height, gravity, dt) -> (A, B, C)``: the discrete cart-table model (Kajita 2003)
    with the jerk held over ``dt`` (module docstring; :func:`cart_table_matrices`)."""
    zc, g, h = ca.SX.sym("com_height"), ca.SX.sym("gravity"), ca.SX.sym("dt")
    A = ca.SX.eye(3)
    A[0, 1], A[0, 2], A[1, 2] = h, h * h / 2.0, h
    B = ca.vertcat(h**3 / 6.0, h * h / 2.0, h)
    C = ca.horzcat(1.0, 0.0, -zc / g)
    return ca.Function("cart_table", [zc, g, h], [A, B, C], ["com_height", "gravity", "dt"],
                       ["A", "B", "C"])  # fmt: skip


@cache
def build_pole_placement() -> ca.Function:
    r"""``(omega, pole_sum, pole_product) -> (gain_position, gain_velocity)``: the gains placing
    the COM-error poles (no lag) with :math:`\lambda_1 + \lambda_2` and
    :math:`\lambda_1\lambda_2`: :math:`K_v = -(\lambda_1 + \lambda_2)/\omega^2`,
    :math:`K_x = 1 + \lambda_1\lambda_2/\omega^2` (module docstring)."""
    w, s, p = ca.SX.sym("omega"), ca.SX.sym("pole_sum"), ca.SX.sym("pole_product")
    return ca.Function("pole_placement", [w, s, p], [1.0 + p / w**2, -s / w**2],
                       ["omega", "pole_sum", "pole_product"],
                       ["gain_position", "gain_velocity"])  # fmt: skip


@cache
def build_preview_stabilizer() -> ca.Function:
    """Stabiliser law, 2-D: ``(com, com_vel, com_ref, com_vel_ref, zmp_ref, gain_position,
    gain_velocity) -> (zmp_cmd)`` with ``zmp_cmd = zmp_ref + Kx (com - com_ref) + Kv (...)``."""
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    com_ref, vel_ref = ca.SX.sym("com_ref", 2), ca.SX.sym("com_vel_ref", 2)
    zmp_ref = ca.SX.sym("zmp_ref", 2)
    kx, kv = ca.SX.sym("gain_position"), ca.SX.sym("gain_velocity")
    cmd = zmp_ref + kx * (com - com_ref) + kv * (vel - vel_ref)
    return ca.Function(
        "preview_stabilizer",
        [com, vel, com_ref, vel_ref, zmp_ref, kx, kv],
        [cmd],
        ["com", "com_vel", "com_ref", "com_vel_ref", "zmp_ref", "gain_position", "gain_velocity"],
        ["zmp_cmd"],
    )


@cache
def build_preview_control() -> ca.Function:
    """One control period of the preview controller's law, 2-D, without the clamp.

    ``(com, com_vel, com_ref, com_vel_ref, zmp_ref, gain_position, gain_velocity, omega) ->
    (zmp_des, cp, cp_des)``: the stabiliser (:func:`build_preview_stabilizer`), the CP of the
    measured COM state and the CP of the pattern (eq. 7, :func:`cpmodel.lip.
    build_capture_point`).
    """
    names = ["com", "com_vel", "com_ref", "com_vel_ref", "zmp_ref"]
    com, vel, com_ref, vel_ref, zmp_ref = (ca.SX.sym(n, 2) for n in names)
    kx, kv, w = ca.SX.sym("gain_position"), ca.SX.sym("gain_velocity"), ca.SX.sym("omega")
    law = build_preview_stabilizer()(com, vel, com_ref, vel_ref, zmp_ref, kx, kv)
    cp_of = build_capture_point()
    return ca.Function(
        "preview_control",
        [com, vel, com_ref, vel_ref, zmp_ref, kx, kv, w],
        [law, cp_of(com, vel, w), cp_of(com_ref, vel_ref, w)],
        [*names, "gain_position", "gain_velocity", "omega"],
        ["zmp_des", "cp", "cp_des"],
    )


@cache
def build_pattern_point() -> ca.Function:
    r"""``(x, u, tau, com_height, gravity) -> (com_ref, com_vel_ref, com_acc_ref, zmp_ref)``:
    the exact cart-table solution at :math:`\tau` past a sample, state ``x`` (3 x 2: rows c,
    ċ, c̈; columns x, y) and held jerk ``u`` (1 x 2):
    :math:`c + \tau(\dot c + \tau(\ddot c/2 + \tau u/6))`, its derivatives, and the
    cart-table ZMP :math:`c - (z_c/g)\ddot c` (:mod:`cpmodel.preview`)."""
    x, u, tau = ca.SX.sym("x", 3, 2), ca.SX.sym("u", 1, 2), ca.SX.sym("tau")
    zc, g = ca.SX.sym("com_height"), ca.SX.sym("gravity")
    c, v, a = x[0, :].T, x[1, :].T, x[2, :].T
    uj = u.T
    pos = c + tau * (v + tau * (a / 2.0 + tau * uj / 6.0))
    vel = v + tau * (a + tau * uj / 2.0)
    acc = a + tau * uj
    return ca.Function("pattern_point", [x, u, tau, zc, g], [pos, vel, acc, pos - (zc / g) * acc],
                       ["x", "u", "tau", "com_height", "gravity"],
                       ["com_ref", "com_vel_ref", "com_acc_ref", "zmp_ref"])  # fmt: skip


def max_preview_samples(dt: float = PATTERN_DT) -> int:
    """Largest preview horizon in samples of ``dt``: the upper end of the parameter table's
    ``preview_horizon`` range over ``dt``."""
    return round(parameter("preview_horizon").range.high / dt)  # type: ignore[union-attr]


#: Fractions of :func:`max_preview_samples` that :func:`pattern_window_sizes` offers.
_WINDOW_FRACTIONS = (8, 4, 2, 1)


def pattern_window_sizes(n_max: int | None = None) -> tuple[int, ...]:
    """Window lengths of the pattern sample, ascending: :math:`N_{max}/8, N_{max}/4,
    N_{max}/2, N_{max}` (module docstring; the native PreviewController runs the shortest
    that is at least its horizon).

    Parameters
    ----------
    n_max : int, optional
        The longest window (default :func:`max_preview_samples`).
    """
    n_max = max_preview_samples() if n_max is None else int(n_max)
    return tuple(sorted({max(1, n_max // f) for f in _WINDOW_FRACTIONS}))


# ------------------------------------------------------------------------------ model
def _augmented(zc: ca.SX, g: ca.SX, h: ca.SX, qe: ca.SX, qx: ca.SX) -> tuple[ca.SX, ...]:
    A, B, C = build_cart_table()(zc, g, h)
    At = ca.vertcat(ca.horzcat(1.0, C @ A), ca.horzcat(ca.DM.zeros(3, 1), A))
    Bt = ca.vertcat(C @ B, B)
    Qt = ca.diag(ca.vertcat(qe, qx, qx, qx))
    return At, Bt, Qt


@cache
def build_augmented_system() -> ca.Function:
    r"""``(com_height, gravity, dt, Qe, Qx) -> (A, B, Q)``: the integral-augmented cart-table
    system :math:`(\tilde A, \tilde B, \tilde Q)` whose DARE gives the preview gains
    (:mod:`cpmodel.preview`)."""
    zc, g, h = ca.SX.sym("com_height"), ca.SX.sym("gravity"), ca.SX.sym("dt")
    qe, qx = ca.SX.sym("Qe"), ca.SX.sym("Qx")
    return ca.Function("preview_augmented_system", [zc, g, h, qe, qx],
                       list(_augmented(zc, g, h, qe, qx)),
                       ["com_height", "gravity", "dt", "Qe", "Qx"], ["A", "B", "Q"])  # fmt: skip


def _solve_pivoted(W: ca.SX, rhs: ca.SX) -> ca.SX:
    """``W^{-1} rhs`` by Gaussian elimination with partial pivoting, unrolled in SX (the
    pivot choice is an ``if_else`` per candidate row: a data-independent graph)."""
    n = W.shape[0]
    rows = [ca.horzcat(W[i, :], rhs[i, :]) for i in range(n)]
    for k in range(n):
        for i in range(k + 1, n):  # bring the largest |W[., k]| of rows k.. to row k
            swap = ca.fabs(rows[i][k]) > ca.fabs(rows[k][k])
            rows[k], rows[i] = (ca.if_else(swap, rows[i], rows[k]),
                                ca.if_else(swap, rows[k], rows[i]))  # fmt: skip
        for i in range(k + 1, n):
            rows[i] = rows[i] - (rows[i][k] / rows[k][k]) * rows[k]
    x: list[ca.SX] = [ca.SX()] * n
    for k in reversed(range(n)):
        acc = rows[k][n:]
        for j in range(k + 1, n):
            acc = acc - rows[k][j] * x[j]
        x[k] = acc / rows[k][k]
    return ca.vertcat(*x)


def _riccati_map(At: ca.SX, Bt: ca.SX, Qt: ca.SX, r: ca.SX, P: ca.SX) -> ca.SX:
    """The right-hand side of the DARE at ``P``."""
    PA, PB = P @ At, P @ Bt
    S = r + Bt.T @ PB
    return At.T @ PA - (At.T @ PB) @ (PB.T @ At) / S + Qt


@cache
def _sda_step() -> ca.Function:
    """One SDA doubling ``(A_k, G_k, H_k) -> (A_k+1, G_k+1, H_k+1)`` (module docstring)."""
    Ak, G, H = ca.SX.sym("A", 4, 4), ca.SX.sym("G", 4, 4), ca.SX.sym("H", 4, 4)
    WAG = _solve_pivoted(ca.SX.eye(4) + G @ H, ca.horzcat(Ak, G))  # W^{-1} [A_k, G_k]
    WA, WG = WAG[:, :4], WAG[:, 4:]
    Gn = G + Ak @ WG @ Ak.T
    Hn = H + Ak.T @ H @ WA
    return ca.Function("preview_sda_step", [Ak, G, H],
                       [Ak @ WA, 0.5 * (Gn + Gn.T), 0.5 * (Hn + Hn.T)],
                       ["A", "G", "H"], ["A_next", "G_next", "H_next"], {"cse": True})  # fmt: skip


@cache
def build_preview_riccati(iterations: int = SDA_ITERATIONS) -> ca.Function:
    r"""``(com_height, gravity, dt, Qe, Qx, R) -> (P, residual)``: the stabilising DARE
    solution :math:`\tilde P` of the augmented cart-table system by ``iterations`` SDA
    doublings, and its relative Riccati residual (Frobenius norms)."""
    zc, g, h = ca.SX.sym("com_height"), ca.SX.sym("gravity"), ca.SX.sym("dt")
    qe, qx, r = ca.SX.sym("Qe"), ca.SX.sym("Qx"), ca.SX.sym("R")
    At, Bt, Qt = _augmented(zc, g, h, qe, qx)
    start = ca.Function("preview_sda_start", [zc, g, h, qe, qx, r], [At, (Bt @ Bt.T) / r, Qt])
    P = ca.SX.sym("P", 4, 4)
    res = ca.norm_fro(P - _riccati_map(At, Bt, Qt, r, P)) / ca.norm_fro(P)
    residual = ca.Function("preview_riccati_residual", [zc, g, h, qe, qx, r, P], [res],
                           {"cse": True})  # fmt: skip
    # MX: the doubling stays one generated function called `iterations` times
    args = [ca.MX.sym(n) for n in ("com_height", "gravity", "dt", "Qe", "Qx", "R")]
    Ak, G, H = start(*args)
    step = _sda_step()
    for _ in range(iterations):
        Ak, G, H = step(Ak, G, H)
    return ca.Function("preview_riccati", args, [H, residual(*args, H)],
                       ["com_height", "gravity", "dt", "Qe", "Qx", "R"],
                       ["P", "residual"])  # fmt: skip


@cache
def _preview_gain_step() -> ca.Function:
    X, Ac, b = ca.SX.sym("X", 4), ca.SX.sym("Ac", 4, 4), ca.SX.sym("b", 4)
    S, j, n = ca.SX.sym("S"), ca.SX.sym("j"), ca.SX.sym("n_preview")
    gd = ca.if_else(j < n - 0.5, ca.dot(b, X) / S, 0.0)
    return ca.Function("preview_gain_step", [X, Ac, b, S, j, n], [Ac.T @ X, gd],
                       ["X", "Ac", "b", "S", "j", "n_preview"], ["X_next", "gd"])  # fmt: skip


@cache
def build_preview_gains(n_max: int | None = None, iterations: int = SDA_ITERATIONS) -> ca.Function:
    r"""``(com_height, gravity, dt, n_preview, Qe, Qx, R) -> (Gi, Gx, Gd, P, residual)``.

    Kajita's gains (sign convention of :class:`cpmodel.preview.PreviewGains`) from the SDA
    solution (:func:`build_preview_riccati`): ``Gx`` (3,), ``Gd`` (``n_max``,) with
    ``Gd[j] = 0`` for ``j >= n_preview``.

    Parameters
    ----------
    n_max : int, optional
        Length of ``Gd``, the largest horizon in samples (default
        :func:`max_preview_samples` of :data:`PATTERN_DT`).
    iterations : int, optional
        SDA doublings.
    """
    n_max = max_preview_samples() if n_max is None else int(n_max)
    zc, g, h = ca.MX.sym("com_height"), ca.MX.sym("gravity"), ca.MX.sym("dt")
    n = ca.MX.sym("n_preview")
    qe, qx, r = ca.MX.sym("Qe"), ca.MX.sym("Qx"), ca.MX.sym("R")
    # the closed-loop quantities of the DARE solution, in SX
    szc, sg, sh = ca.SX.sym("com_height"), ca.SX.sym("gravity"), ca.SX.sym("dt")
    sqe, sqx, sr = ca.SX.sym("Qe"), ca.SX.sym("Qx"), ca.SX.sym("R")
    sP = ca.SX.sym("P", 4, 4)
    At, Bt, _ = _augmented(szc, sg, sh, sqe, sqx)
    S = sr + Bt.T @ sP @ Bt
    K = (Bt.T @ sP @ At) / S
    Ac = At - Bt @ K
    It = ca.DM([1.0, 0.0, 0.0, 0.0])
    X1 = -Ac.T @ sP @ It
    closed = ca.Function("preview_closed_loop", [szc, sg, sh, sqe, sqx, sr, sP],
                         [K, Ac, Bt, S, X1], {"cse": True})  # fmt: skip
    P, res = build_preview_riccati(iterations)(zc, g, h, qe, qx, r)
    K, Ac, b, S, X1 = closed(zc, g, h, qe, qx, r, P)
    Gi = K[0]
    if n_max > 1:
        j = ca.DM(list(range(1, n_max))).T
        _, gd = _preview_gain_step().mapaccum("preview_gain_loop", n_max - 1)(X1, Ac, b, S, j,
                                                                              n)  # fmt: skip
        Gd = ca.vertcat(-Gi, gd.T)
    else:  # a horizon of one sample: Gd(1) = -Gi only
        Gd = -Gi
    return ca.Function("preview_gains", [zc, g, h, n, qe, qx, r], [Gi, K[1:].T, Gd, P, res],
                       ["com_height", "gravity", "dt", "n_preview", "Qe", "Qx", "R"],
                       ["Gi", "Gx", "Gd", "P", "residual"])  # fmt: skip


@cache
def build_default_stabilizer() -> ca.Function:
    """``(com_height, gravity) -> (gain_position, gain_velocity)``: the stabiliser's default
    gains, both COM-error poles at ``DEFAULT_POLE_FACTOR`` omega
    (:meth:`cpmodel.preview.ZmpComStabilizer.from_poles` with ``poles=None``)."""
    # MX: pole_placement stays a call (SX would simplify its sq(sqrt(g / zc)) to g / zc,
    # which is not the same double as the Python path's omega**2)
    zc, g = ca.MX.sym("com_height"), ca.MX.sym("gravity")
    w = ca.sqrt(g / zc)
    lam = DEFAULT_POLE_FACTOR * w
    kx, kv = build_pole_placement()(w, lam + lam, lam * lam)
    return ca.Function("preview_default_stabilizer", [zc, g], [kx, kv],
                       ["com_height", "gravity"], ["gain_position", "gain_velocity"])  # fmt: skip


# ------------------------------------------------------------------------------ plan
@cache
def build_preview_reference() -> ca.Function:
    """``(t_start, dt) -> (k_break)``: the first pattern sample of a reference segment
    starting at ``t_start`` [s]: :math:`\\max(\\lceil t/dt - 10^{-9}\\rceil, 0)`
    (:class:`cpmodel.preview.PreviewPatternGenerator`)."""
    t, h = ca.SX.sym("t_start"), ca.SX.sym("dt")
    k = ca.fmax(ca.ceil(t / h - GRID_TOL), 0.0)
    return ca.Function("preview_reference", [t, h], [k], ["t_start", "dt"], ["k_break"])


@cache
def build_preview_horizon() -> ca.Function:
    """``(horizon, dt) -> (n_preview)``: the horizon in samples, ``round(horizon / dt)`` with
    Python's rounding (half to even; :func:`cpmodel.preview.compute_preview_gains`)."""
    hor, h = ca.SX.sym("horizon"), ca.SX.sym("dt")
    x = hor / h
    f = ca.floor(x)
    d = x - f
    odd = ca.fmod(f, 2.0) > 0.5
    n = ca.if_else(d > 0.5, f + 1.0, ca.if_else(d < 0.5, f, ca.if_else(odd, f + 1.0, f)))
    return ca.Function("preview_horizon", [hor, h], [n], ["horizon", "dt"], ["n_preview"])


@cache
def build_preview_sample() -> ca.Function:
    """``(t, dt) -> (sample, tau)``: the pattern sample of time ``t`` and the time since it,
    :math:`n = \\lfloor t/dt + 10^{-9}\\rfloor`, :math:`\\tau = t - n\\,dt`."""
    t, h = ca.SX.sym("t"), ca.SX.sym("dt")
    n = ca.floor(t / h + GRID_TOL)
    return ca.Function("preview_sample", [t, h], [n, t - n * h], ["t", "dt"],
                       ["sample", "tau"])  # fmt: skip


# ------------------------------------------------------------------------------ pattern
def _pattern_symbols(n_max: int) -> tuple[ca.MX, ...]:
    return (ca.MX.sym("Gd", n_max), ca.MX.sym("Gi"), ca.MX.sym("Gx", 1, 3),
            ca.MX.sym("com_height"), ca.MX.sym("gravity"), ca.MX.sym("dt"))  # fmt: skip


@cache
def build_preview_pattern_init(n_max: int | None = None) -> ca.Function:
    r"""``(com0, ref_first, ref_window, Gd, Gi, Gx, com_height, gravity, dt) -> (x, s, u,
    offset)``: the pattern at rest at ``com0`` (2,) at sample 0.

    ``ref_first`` (``n_max`` x 2) are the references of samples :math:`0..N_{max}-1`,
    ``ref_window`` those of :math:`1..N_{max}`; ``x`` is 3 x 2 (rows c, ċ, c̈).
    """
    n_max = max_preview_samples() if n_max is None else int(n_max)
    com0 = ca.MX.sym("com0", 1, 2)
    first, window = ca.MX.sym("ref_first", n_max, 2), ca.MX.sym("ref_window", n_max, 2)
    Gd, Gi, Gx, zc, g, h = _pattern_symbols(n_max)
    _, _, C = build_cart_table()(zc, g, h)
    x = ca.vertcat(com0, ca.MX.zeros(2, 2))
    # the preview sums as matrix products (a loop in the generated C)
    offset = Gx[0] * com0 + ca.mtimes(Gd.T, first)
    s = C @ x - first[0, :]
    u = offset - Gi * s - Gx @ x - ca.mtimes(Gd.T, window)
    return ca.Function(
        "preview_pattern_init", [com0, first, window, Gd, Gi, Gx, zc, g, h], [x, s, u, offset],
        ["com0", "ref_first", "ref_window", "Gd", "Gi", "Gx", "com_height", "gravity", "dt"],
        ["x", "s", "u", "offset"],
    )  # fmt: skip


@cache
def build_preview_pattern_advance(n_max: int | None = None, *, sized_name: bool = False
                                  ) -> ca.Function:  # fmt: skip
    r"""``(x, s, u, offset, ref, ref_window, Gd, Gi, Gx, com_height, gravity, dt) -> (x_next,
    s_next, u_next)``: one pattern sample, :math:`k \to k + 1` (module docstring).

    ``ref`` (1 x 2) is :math:`p^{ref}_{k+1}`, ``ref_window`` (``n_max`` x 2) the references
    of samples :math:`k+2 .. k+1+N_{max}`.

    Parameters
    ----------
    n_max : int, optional
        Window length (default :func:`max_preview_samples`).
    sized_name : bool
        Name the Function ``preview_pattern_advance_<n_max>`` (the windows of
        :func:`pattern_window_sizes` side by side in one generated C file) instead of
        ``preview_pattern_advance``.
    """
    n_max = max_preview_samples() if n_max is None else int(n_max)
    name = f"preview_pattern_advance_{n_max}" if sized_name else "preview_pattern_advance"
    x, s, u = ca.MX.sym("x", 3, 2), ca.MX.sym("s", 1, 2), ca.MX.sym("u", 1, 2)
    offset, ref = ca.MX.sym("offset", 1, 2), ca.MX.sym("ref", 1, 2)
    window = ca.MX.sym("ref_window", n_max, 2)
    Gd, Gi, Gx, zc, g, h = _pattern_symbols(n_max)
    A, B, C = build_cart_table()(zc, g, h)
    xn = A @ x + B @ u
    sn = s + (C @ xn - ref)
    un = offset - Gi * sn - Gx @ xn - ca.mtimes(Gd.T, window)
    return ca.Function(
        name, [x, s, u, offset, ref, window, Gd, Gi, Gx, zc, g, h],
        [xn, sn, un],
        ["x", "s", "u", "offset", "ref", "ref_window", "Gd", "Gi", "Gx", "com_height",
         "gravity", "dt"], ["x_next", "s_next", "u_next"],
    )  # fmt: skip


@cache
def build_preview_clamp(max_vertices: int = MAX_VERTICES) -> ca.Function:
    r"""``(zmp_desired, vertices, n_vertices) -> (zmp_cmd, projection_case)``: the clamp of
    the preview controller's ZMP to the support polygon, the projection of Sec. III-D
    (:func:`cpmodel.projection.build_projection`) with :math:`\xi = \xi_d = p_d`: the
    Euclidean closest point of the polygon (case 3), or :math:`p_d` when it is inside (case 1;
    within the projection's relative tolerance of the boundary).

    An MX Function: the outside case is a short-circuit branch of the generated code
    (:func:`cpmodel.projection.projection_branch`, the numbers of ``build_projection`` bit for
    bit), so a period whose ZMP is inside does not compute it."""
    p_d = ca.MX.sym("zmp_desired", 2)
    verts, nv = ca.MX.sym("vertices", 2, max_vertices), ca.MX.sym("n_vertices")
    p_c, case = projection_branch(p_d, p_d, p_d, verts, nv)
    return ca.Function("preview_clamp", [p_d, verts, nv], [p_c, case],
                       ["zmp_desired", "vertices", "n_vertices"],
                       ["zmp_cmd", "projection_case"])  # fmt: skip


@cache
def _build_preview_law() -> ca.Function:
    """The SX part of :func:`build_preview_output` before the clamp: ``(x, u, tau, com,
    com_vel, com_height, gravity, gain_position, gain_velocity) -> (com_ref, com_vel_ref,
    zmp_ref, zmp_desired, cp, cp_desired)``."""
    x, u, tau = ca.SX.sym("x", 3, 2), ca.SX.sym("u", 1, 2), ca.SX.sym("tau")
    com, vel = ca.SX.sym("com", 2), ca.SX.sym("com_vel", 2)
    zc, g = ca.SX.sym("com_height"), ca.SX.sym("gravity")
    kx, kv = ca.SX.sym("gain_position"), ca.SX.sym("gain_velocity")
    pos, vel_ref, _, zmp_ref = build_pattern_point()(x, u, tau, zc, g)
    omega = ca.sqrt(g / zc)
    p_d, cp, cp_des = build_preview_control()(com, vel, pos, vel_ref, zmp_ref, kx, kv, omega)
    return ca.Function(
        "preview_law", [x, u, tau, com, vel, zc, g, kx, kv],
        [pos, vel_ref, zmp_ref, p_d, cp, cp_des],
        ["x", "u", "tau", "com", "com_vel", "com_height", "gravity", "gain_position",
         "gain_velocity"], ["com_ref", "com_vel_ref", "zmp_ref", "zmp_desired", "cp",
                            "cp_desired"], {"cse": True},
    )  # fmt: skip


@cache
def build_preview_output(max_vertices: int = MAX_VERTICES) -> ca.Function:
    r"""One control period's law: ``(x, u, tau, com, com_vel, com_height, gravity,
    gain_position, gain_velocity, vertices, n_vertices) -> (com_ref, com_vel_ref, zmp_ref,
    zmp_desired, cp, cp_desired, zmp_cmd, projection_case)``.

    The cart-table solution at :math:`\tau` past the sample of ``x`` (3 x 2) with the held
    jerk ``u`` (1 x 2), the stabiliser and the CPs (:func:`cpmodel.preview.
    build_preview_control`, :math:`\omega = \sqrt{g/z_c}`), the clamp to the support polygon
    (``vertices`` 2 x ``max_vertices``, module docstring). An MX Function: the clamp's
    outside case is a short-circuit branch (:func:`build_preview_clamp`).
    """
    x, u, tau = ca.MX.sym("x", 3, 2), ca.MX.sym("u", 1, 2), ca.MX.sym("tau")
    com, vel = ca.MX.sym("com", 2), ca.MX.sym("com_vel", 2)
    zc, g = ca.MX.sym("com_height"), ca.MX.sym("gravity")
    kx, kv = ca.MX.sym("gain_position"), ca.MX.sym("gain_velocity")
    verts, nv = ca.MX.sym("vertices", 2, max_vertices), ca.MX.sym("n_vertices")
    pos, vel_ref, zmp_ref, p_d, cp, cp_des = _build_preview_law()(x, u, tau, com, vel, zc, g,
                                                                  kx, kv)  # fmt: skip
    p_c, case = build_preview_clamp(max_vertices)(p_d, verts, nv)
    return ca.Function(
        "preview_output", [x, u, tau, com, vel, zc, g, kx, kv, verts, nv],
        [pos, vel_ref, zmp_ref, p_d, cp, cp_des, p_c, case],
        ["x", "u", "tau", "com", "com_vel", "com_height", "gravity", "gain_position",
         "gain_velocity", "vertices", "n_vertices"],
        ["com_ref", "com_vel_ref", "zmp_ref", "zmp_desired", "cp", "cp_desired", "zmp_cmd",
         "projection_case"],
    )  # fmt: skip
