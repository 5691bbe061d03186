r"""The FMU co-simulation equals the in-process simulation; the LIP plant FMU equals eq. (4).

Three comparisons of independent computations:

1. For every controller (CPT, CPS, preview) and every benchmark scenario
   (:data:`verification.scenarios.SCENARIOS`), :func:`fmu.cosim.run_cosim` (controller FMU +
   ``LipPlant`` FMU in the fmpy master, default Gauss-Seidel ordering) and the in-process
   simulation (:func:`~cpmodel.simulation.simulate_cp`,
   :func:`~cpmodel.simulation.simulate_preview`: CasADi / NumPy, no FMI) agree to 1e-9 on
   every recorded signal (the CSV schema and the extras); the master's Python and compiled
   stepping loops agree bitwise.
2. The Jacobi ordering (what libcosim does) differs from Gauss-Seidel by a one-period delay in
   the loop. Measured on the benchmark (max over time, Euclidean CP, per-axis COM):

   ==========  ===========  ================  ================
   controller  scenario     max |Δ CP| [mm]   max |Δ COM| [mm]
   ==========  ===========  ================  ================
   CPT         nominal      0.65              0.10
   CPT         lag          1.65              0.58
   CPS         nominal      0.72              0.41
   CPS         bias_pos     3.13              0.54
   preview     nominal      0.75              0.13
   preview     lag          2.29              1.01
   ==========  ===========  ================  ================

   (all 18 cases: CP 0.65-3.13 mm, COM 0.10-1.01 mm).
3. ``LipPlant`` alone, run by ``fmpy.simulate_fmu`` with a piecewise-constant ZMP command
   and push force, equals the closed-form solution of eqs. (2) and (24) written out below.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from cpmodel.codegen import have_compiler
from cpmodel.cp_control import ControlMode
from cpmodel.gait import default_gait
from cpmodel.simulation import CSV_COLUMNS, SimulationResult, simulate_cp, simulate_preview
from fmu.cosim import build_system, run_cosim
from verification.scenarios import CONTROLLERS, SCENARIOS

pytestmark = pytest.mark.fmu

#: The FMUs of the LIP benchmark systems.
LIP_MODELS = ("CapturePointController", "PreviewController", "LipPlant")

#: Columns holding integers or booleans: compared exactly.
_DISCRETE = ("support", "step_index", "walking_done", "projection_case")
#: FMU vs in-process: both evaluate the same generated Functions in float64 (the FMUs call
#: the same cpmodel code or its generated C); the README states < 2e-15 m, measured
#: <= 1.8e-15 (preview), <= 2.2e-16 m (CPT/CPS).
EQUIV_TOL = 2e-15


CosimRun = Callable[..., SimulationResult]


@pytest.fixture(scope="session")
def cosim(fmu_dir: Path) -> CosimRun:
    """``cosim(controller, scenario, ordering="gauss-seidel")``, memoised (Gauss-Seidel runs
    are shared by the equivalence and the ordering tests)."""
    cache: dict[tuple[str, str], SimulationResult] = {}

    def run(controller: str, scenario: str, ordering: str = "gauss-seidel") -> SimulationResult:
        sc = SCENARIOS[scenario]
        plan = default_gait()

        def go() -> SimulationResult:
            return run_cosim(controller, fmu_dir, plan=plan, plant=sc.plant(), push=sc.push,
                             ordering=ordering)  # type: ignore[arg-type]  # fmt: skip

        if ordering != "gauss-seidel":
            return go()
        key = (controller, scenario)
        if key not in cache:
            cache[key] = go()
        return cache[key]

    return run


def in_process(controller: str, scenario: str) -> SimulationResult:
    """The benchmark run without FMI (the computation the FMUs must reproduce)."""
    plan = default_gait()
    sc = SCENARIOS[scenario]
    plant = sc.plant(plan.params.com_height, plan.params.gravity)
    if controller == "preview":
        return simulate_preview(plan, plant=plant, push=sc.push)
    mode = ControlMode.CPT if controller == "cpt" else ControlMode.CPS
    return simulate_cp(plan, mode, plant=plant, push=sc.push)


# ----------------------------------------------------------------------------- 1. equivalence
@pytest.mark.parametrize("scenario", list(SCENARIOS))
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fmu_cosimulation_equals_in_process(
    cosim: CosimRun, controller: str, scenario: str
) -> None:
    fmu = cosim(controller, scenario)
    ref = in_process(controller, scenario)
    assert set(CSV_COLUMNS) <= set(ref.columns)
    assert set(fmu.columns) == set(ref.columns)  # same schema, same extras
    np.testing.assert_array_equal(fmu.time, ref.time)
    for name in fmu.columns:
        if name in _DISCRETE:
            np.testing.assert_array_equal(fmu[name], ref[name], err_msg=name)
        else:
            np.testing.assert_allclose(fmu[name], ref[name], rtol=0, atol=EQUIV_TOL,
                                       err_msg=name)  # fmt: skip
    assert fmu["walking_done"][-1] == 1  # the whole plan was walked


@pytest.mark.skipif(not have_compiler(), reason="the compiled loop needs a C compiler")
@pytest.mark.parametrize(("controller", "scenario", "ordering"), [
    ("cpt", "push_lateral", "gauss-seidel"),
    ("cps", "bias_neg", "jacobi"),
    ("preview", "lag", "gauss-seidel"),
])  # fmt: skip
def test_python_and_compiled_loops_are_bitwise_equal(
    fmu_dir: Path, controller: str, scenario: str, ordering: str
) -> None:
    """Same macro steps, same FMI calls in the same order: identical floats."""
    plan = default_gait()
    sc = SCENARIOS[scenario]
    results = {}
    for loop in ("python", "compiled"):
        sim = build_system(controller, fmu_dir, plan=plan, plant=sc.plant(), push=sc.push,
                           ordering=ordering)  # type: ignore[arg-type]  # fmt: skip
        try:
            results[loop] = sim.run(plan.duration, loop=loop)  # type: ignore[arg-type]
        finally:
            sim.close()
    py, c = results["python"], results["compiled"]
    assert (py.meta["loop"], c.meta["loop"]) == ("python", "compiled")
    assert list(py.columns) == list(c.columns)
    for name in py.columns:
        np.testing.assert_array_equal(py.columns[name], c.columns[name], err_msg=name)


# --------------------------------------------------------------------- 2. Jacobi vs Gauss-Seidel
@pytest.mark.parametrize("scenario", list(SCENARIOS))
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_jacobi_differs_from_gauss_seidel_by_a_one_step_delay(
    cosim: CosimRun, controller: str, scenario: str
) -> None:
    r"""How much the Jacobi ordering changes the benchmark, with a bound derived from the delay.

    In Jacobi order the plant steps over :math:`[t_k, t_{k+1})` with the controller output
    computed at :math:`t_{k-1}`: the Gauss-Seidel loop with the command delayed by one period
    :math:`h`. The plant input then differs by :math:`\delta_k = u_{k-1} - u_k`, which is
    largest at the ZMP jumps of the plan and of the projection. Through
    :math:`\dot\xi = \omega(\xi - p)` a command error :math:`\delta` held for one period moves
    the CP by :math:`(e^{\omega h} - 1)|\delta|` ("kick"); the CP feedback removes it on the
    time scale :math:`dT`, so the CP difference is a few kicks of the largest jump
    :math:`\max_k |u_k - u_{k-1}|` (measured: 1.2 to 8.2 kicks, the most with the 50 ms lag,
    whose loop is less damped). The COM is a first-order low pass of the CP,
    :math:`\dot x = \omega(\xi - x)` (eq. 7), with unit DC gain and a positive impulse
    response, so per axis :math:`\max|\Delta x| \le \max|\Delta\xi|`.
    """
    gs = cosim(controller, scenario)
    jac = cosim(controller, scenario, "jacobi")
    p = default_gait().params
    omega, h = math.sqrt(p.gravity / p.com_height), gs.Ts
    jump = float(np.max(np.linalg.norm(np.diff(gs.xy("zmp_cmd"), axis=0), axis=1)))
    kick = math.expm1(omega * h) * jump
    d_cp = np.abs(jac.xy("cp") - gs.xy("cp"))
    d_com = np.abs(jac.xy("com") - gs.xy("com"))
    cp_diff = float(np.max(np.linalg.norm(jac.xy("cp") - gs.xy("cp"), axis=1)))
    assert cp_diff >= 0.5 * kick  # really different: the delay shows at every jump
    assert cp_diff <= 10.0 * kick  # a few kicks (measured <= 8.2)
    assert cp_diff < 5e-3  # "a few mm" (measured 0.65-3.13 mm)
    # COM = low pass of the CP; 1e-12 m: sampling of the continuous bound, round-off
    assert np.all(d_com.max(axis=0) <= d_cp.max(axis=0) + 1e-12)
    # the recording shows the delay exactly: a Jacobi row holds the controller outputs of the
    # previous step (row 0: those of the initialization, at t0), so the time-only outputs of
    # the plan are the Gauss-Seidel ones shifted by one row
    for name in ("cp_ref_x", "cp_ref_y", "foot_left_x", "foot_right_y", "step_index"):
        np.testing.assert_array_equal(jac[name][1:], gs[name][:-1], err_msg=name)
        assert jac[name][0] == gs[name][0]


# ----------------------------------------------------------------- 3. LipPlant vs eq. (4) + lag
#: Piecewise-constant inputs: (start [s], zmp_cmd_x, zmp_cmd_y [m], push_force_x, _y [N]);
#: every change on a communication point (multiples of H), one interval a single step long.
_SEGMENTS = (
    (0.000, 0.05, -0.03, 0.0, 0.0),
    (0.250, 0.15, 0.04, 20.0, 0.0),
    (0.600, 0.10, 0.00, 0.0, -15.0),
    (0.601, 0.12, 0.02, 0.0, 0.0),
)
_STOP = 1.0
H = 0.001
_PLANT_START = {
    "com_height": 0.9, "gravity": 9.81, "mass": 50.0,
    "com_bias_x": 0.01, "com_bias_y": -0.02,
    "com0_x": 0.02, "com0_y": -0.01, "com_vx0": 0.1, "com_vy0": -0.05,
}  # fmt: skip
_OUTPUTS = ("com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y", "cp_x", "cp_y")


def _input_signal() -> np.ndarray:
    """The segments as an fmpy input table: each value at both ends of its interval.

    fmpy interpolates continuous Real inputs linearly between table rows and, at a repeated
    time (an event), applies the value after it (``Input.apply(..., after_event=True)``)
    before each ``doStep``; so the value of a segment is held over ``[t_i, t_{i+1})``, a
    zero-order hold matching the communication points when the changes lie on them.
    """
    names = ("zmp_cmd_x", "zmp_cmd_y", "push_force_x", "push_force_y")
    dtype = [("time", np.float64)] + [(n, np.float64) for n in names]
    ends = [s[0] for s in _SEGMENTS[1:]] + [_STOP]
    rows = []
    for seg, t_end in zip(_SEGMENTS, ends, strict=True):
        rows += [(seg[0], *seg[1:]), (t_end, *seg[1:])]
    return np.array(rows, dtype=dtype)


def _closed_form(
    t: np.ndarray, x0: float, v0: float, omega: float, lag: float, mass: float, axis: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""COM position, velocity and real ZMP of one axis at the times ``t`` (closed form).

    On a segment with constant command :math:`p_c` and force :math:`F`, starting at
    :math:`(x_0, v_0, p_0)`, let :math:`q = p_c - F/(m\omega^2)` and :math:`\tau` the time
    since the segment start. Eq. (2) with the force is
    :math:`\ddot x = \omega^2 (x - p) + F/m = \omega^2 (x - q - (p - p_c))`.

    * :math:`T = 0` (ideal ZMP, :math:`p = p_c`): eq. (4) about :math:`q`,
      :math:`x = q + (x_0 - q)\cosh\omega\tau + (v_0/\omega)\sinh\omega\tau`,
      :math:`v = (x_0 - q)\,\omega\sinh\omega\tau + v_0\cosh\omega\tau`.
    * :math:`T > 0`, eq. (24) :math:`\dot p = (p_c - p)/T`:
      :math:`p = p_c + d\,e^{-\tau/T}` with :math:`d = p_0 - p_c`. The particular solution
      :math:`x_p = q + A e^{-\tau/T}` needs :math:`A/T^2 = \omega^2 (A - d)`, i.e.
      :math:`A = \omega^2 T^2 d / (\omega^2 T^2 - 1)` (:math:`\omega T \ne 1`); adding the
      homogeneous solution for :math:`x(0) = x_0`, :math:`\dot x(0) = v_0`:
      :math:`x = q + A e^{-\tau/T} + (x_0 - q - A)\cosh\omega\tau
      + (v_0 + A/T)\sinh(\omega\tau)/\omega`,
      :math:`v = -(A/T) e^{-\tau/T} + (x_0 - q - A)\,\omega\sinh\omega\tau
      + (v_0 + A/T)\cosh\omega\tau`.

    The plant starts at rest with its ZMP under the true COM (:math:`p(0) = x_0`). The ideal
    plant reports the ZMP it applied over the last step, so samples are evaluated
    left-continuously: a sample at a segment start belongs to the previous segment.
    """
    starts = [s[0] for s in _SEGMENTS]
    ends = [*starts[1:], math.inf]
    x_out, v_out, p_out = np.empty_like(t), np.empty_like(t), np.empty_like(t)
    x_out[t == 0], v_out[t == 0], p_out[t == 0] = x0, v0, x0
    x, v, p = x0, v0, x0
    for seg, t0, t1 in zip(_SEGMENTS, starts, ends, strict=True):
        pc, force = seg[1 + axis], seg[3 + axis]
        q = pc - force / (mass * omega**2)

        def state(tau: np.ndarray, x: float = x, v: float = v, p: float = p,
                  pc: float = pc, q: float = q) -> tuple[np.ndarray, ...]:  # fmt: skip
            ch, sh = np.cosh(omega * tau), np.sinh(omega * tau)
            if lag == 0.0:
                return (q + (x - q) * ch + v / omega * sh, (x - q) * omega * sh + v * ch,
                        np.full_like(tau, pc))  # fmt: skip
            d = p - pc
            a = (omega * lag) ** 2 * d / ((omega * lag) ** 2 - 1.0)
            e = np.exp(-tau / lag)
            return (q + a * e + (x - q - a) * ch + (v + a / lag) * sh / omega,
                    -(a / lag) * e + (x - q - a) * omega * sh + (v + a / lag) * ch,
                    pc + d * e)  # fmt: skip

        sel = (t > t0) & (t <= t1)
        x_out[sel], v_out[sel], p_out[sel] = state(t[sel] - t0)
        if math.isfinite(t1):
            x, v, p = (float(s[0]) for s in state(np.array([t1 - t0])))
    return x_out, v_out, p_out


@pytest.mark.parametrize("lag", [0.0, 0.05], ids=["T=0", "T=0.05"])
def test_lip_plant_fmu_equals_closed_form(fmu_dir: Path, lag: float) -> None:
    from fmpy import simulate_fmu

    start = {**_PLANT_START, "zmp_lag": lag}
    # for co-simulation FMUs fmpy's communication step is `output_interval` (`step_size` is
    # the step of its model-exchange solvers); without it fmpy would take the default
    # experiment's step and double it until there are at most 1000 steps
    res = simulate_fmu(str(fmu_dir / "LipPlant.fmu"), start_values=start, input=_input_signal(),
                       output=list(_OUTPUTS), output_interval=H, stop_time=_STOP)  # fmt: skip
    n = round(_STOP / H) + 1
    assert len(res) == n  # one row per communication point, no extra event rows
    np.testing.assert_allclose(res["time"], np.arange(n) * H, rtol=0, atol=1e-12)
    t = np.arange(n) * H
    omega = math.sqrt(start["gravity"] / start["com_height"])
    # 1e-9 m (m/s): the FMU integrates with the exact ZOH discretisation (expm) over 1000
    # steps; round-off grows with the unstable mode e^{omega t} ~ 27 over 1 s: <= 3e-14
    for axis, ax in enumerate("xy"):
        x, v, p = _closed_form(t, start[f"com0_{ax}"], start[f"com_v{ax}0"], omega, lag,
                               start["mass"], axis)  # fmt: skip
        bias = start[f"com_bias_{ax}"]
        np.testing.assert_allclose(res[f"com_{ax}"], x + bias, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[f"com_v{ax}"], v, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[f"zmp_{ax}"], p, rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[f"cp_{ax}"], x + bias + v / omega, rtol=0, atol=1e-9)
    # the inputs really mattered: the COM left its start by decimetres
    assert np.ptp(res["com_x"]) > 0.1
