r"""In-process closed-loop simulation: CP controllers (CPT/CPS) and preview control on the LIP.

One macro step at :math:`t_k` follows DESIGN.md ("Semantics of one co-simulation macro
step"): read the plant outputs :math:`y(t_k)` → controller step (outputs computed from the
inputs at :math:`t_k`, held over the period) → plant step with the commanded ZMP and the push
force held constant (ZOH). Row :math:`k` of the result holds the plant outputs at
:math:`t_k` and the controller outputs computed from them.

Fast path: for the CP controllers one macro step is the controller system ``cp_controller``
(:mod:`cpmodel.cp_system`: the plan window in its state) between the plant's output and step
Functions, the MX Function ``cp_closed_loop`` (:func:`build_cp_closed_loop`). By default its
three generated parts (the phase-change test, the plan advance, the SX body of the period)
run in one compiled C loop (:class:`~cpmodel.codegen.CompiledEventLoop`); without a compiler
CasADi's virtual machine evaluates ``cp_closed_loop`` as ``mapaccum`` chunks of
``HORIZON_CHUNK`` steps (:class:`~cpmodel.fast.ChunkedMap`). Only the push forces are sampled
beforehand. With externally given targets (``targets=``) the law and the projection run on
the plan's sampled support polygons (``cp_closed_loop_step``).
:func:`simulate_stepwise` runs the same loop step by step with
:class:`~cpmodel.controllers.CapturePointController` and :class:`~cpmodel.plant.LipPlant`:
the second computation the tests compare with.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from cpmodel._validation import check_finite, check_nonnegative, check_points
from cpmodel.branch import first_argument, short_circuit
from cpmodel.codegen import CompiledEventLoop, CompilerUnavailableError, have_compiler
from cpmodel.controllers import CapturePointController
from cpmodel.cp_control import ControlMode, CptReference, control_mode, cpt_reference_option
from cpmodel.cp_system import (
    N_LOOP_OUTPUTS,
    PARAMETER_NAMES,
    RECORD_FIELDS,
    WINDOW,
    build_cp_adjust_due,
    build_cp_advance_due,
    build_cp_control_output,
    build_cp_controller_step,
    build_cp_plan_advance,
    build_cp_plan_init,
    build_cp_step_adjust,
    layout,
)
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.fast import chunked
from cpmodel.gait import GaitPlan, controller_parameter_values, initial_window, parameter_vector
from cpmodel.plant import LipPlant, LipPlantParameters, build_lip_plant_output, build_lip_plant_step
from cpmodel.polygon import MAX_VERTICES, closest_point_unchecked
from cpmodel.preview import (
    PreviewGains,
    PreviewPatternGenerator,
    ZmpComStabilizer,
    compute_preview_gains,
)

__all__ = [
    "CLOSED_LOOP_RECORD",
    "CSV_COLUMNS",
    "PushProfile",
    "SimulationResult",
    "build_cp_closed_loop",
    "build_cp_closed_loop_body",
    "build_cp_closed_loop_step",
    "closed_loop_columns",
    "cp_event_loop",
    "require_plan_timing",
    "schema_columns",
    "simulate_cp",
    "simulate_preview",
    "simulate_stepwise",
]

#: Column order of the time-series schema (DESIGN.md), after which extras follow.
CSV_COLUMNS: tuple[str, ...] = (
    "time",
    "com_x", "com_y", "com_vx", "com_vy", "zmp_x", "zmp_y",
    "zmp_cmd_x", "zmp_cmd_y", "zmp_des_x", "zmp_des_y",
    "cp_x", "cp_y", "cp_des_x", "cp_des_y", "cp_ref_x", "cp_ref_y", "dT_now",
    "foot_left_x", "foot_left_y", "foot_left_z", "foot_right_x", "foot_right_y", "foot_right_z",
    "support", "step_index",
)  # fmt: skip

_INT_COLUMNS = {"support", "step_index", "projection_case", "walking_done"}


@dataclass(frozen=True)
class PushProfile:
    """A constant external force on the COM over a time window.

    Parameters
    ----------
    force : tuple of float
        (Fx, Fy) [N].
    t_start : float
        Start [s].
    duration : float
        Length of the window [s] (impulse = force * duration).
    """

    force: tuple[float, float] = (0.0, 0.0)
    t_start: float = 0.0
    duration: float = 0.0

    def __post_init__(self) -> None:
        f = check_points(self.force, "force")[0][0]
        if np.any(np.abs(f) > 1e4):
            raise InvalidParameterError("force", self.force, "|F| <= 1e4 N per axis")
        check_finite(self.t_start, "t_start")
        check_nonnegative(self.duration, "duration", "s")

    @property
    def impulse(self) -> np.ndarray:
        """Force impulse [N s]."""
        return np.asarray(self.force, dtype=float) * self.duration

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Force held over ``[t_k, t_k + Ts)``, sampled at ``t`` (N, 2) [N]."""
        on = (t >= self.t_start - 1e-12) & (t < self.t_start + self.duration - 1e-12)
        return np.where(on[:, None], np.asarray(self.force, dtype=float)[None, :], 0.0)


@dataclass(frozen=True)
class SimulationResult:
    """A recorded closed-loop run: one row per control period.

    ``columns`` maps the DESIGN.md time-series names (plus extras such as
    ``projection_case``, ``push_force_x/y``, ``walking_done``) to arrays of equal length.
    """

    controller: str
    columns: dict[str, np.ndarray]
    plan: GaitPlan
    Ts: float
    meta: dict[str, object] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def time(self) -> np.ndarray:
        """Sample instants [s]."""
        return self.columns["time"]

    def xy(self, name: str) -> np.ndarray:
        """Stack ``name_x``, ``name_y`` as (N, 2)."""
        return np.column_stack([self.columns[f"{name}_x"], self.columns[f"{name}_y"]])

    def column_names(self) -> list[str]:
        """Schema columns first, then extras in insertion order."""
        extras = [c for c in self.columns if c not in CSV_COLUMNS]
        return [c for c in CSV_COLUMNS if c in self.columns] + extras

    def to_csv(self, path: str | Path) -> Path:
        """Write the DESIGN.md CSV (``time`` first, then the schema, then extras)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = self.column_names()
        data = [self.columns[n] for n in names]
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(names)
            for row in zip(*data, strict=True):
                writer.writerow(
                    [
                        str(int(v)) if n in _INT_COLUMNS else repr(float(v))
                        for n, v in zip(names, row, strict=True)
                    ]
                )
        return path

    def max_cp_error(self) -> float:
        """Max over time of ``|cp - cp_ref|`` (Euclidean) [m]."""
        return float(np.max(np.linalg.norm(self.xy("cp") - self.xy("cp_ref"), axis=1)))


# ------------------------------------------------------------------------------ fast path
@cache
def build_cp_closed_loop_step(max_vertices: int = MAX_VERTICES) -> ca.Function:
    """One macro step of CP controller + LIP plant as a single Function.

    ``(state, cp_desired, dT, vertices, n_vertices, push_force, com_bias, omega, Ad, Bd)
    -> (state_next, record)`` with ``record = [com, com_vel, zmp, cp, zmp_desired, zmp_cmd,
    projection_case]`` (13 rows) at the start of the step.
    """
    state = ca.MX.sym("state", 3, 2)
    cpd, dT = ca.MX.sym("cp_desired", 2), ca.MX.sym("dT")
    verts, nv = ca.MX.sym("vertices", 2, max_vertices), ca.MX.sym("n_vertices")
    push, bias, w = ca.MX.sym("push_force", 2), ca.MX.sym("com_bias", 2), ca.MX.sym("omega")
    ad, bd = ca.MX.sym("Ad", 3, 3), ca.MX.sym("Bd", 3, 2)
    com, vel, zmp, _cp_meas = build_lip_plant_output()(state, bias, w)
    cp, p_d, p_p, case = build_cp_controller_step(max_vertices)(com, vel, cpd, dT, w, verts, nv)
    nxt = build_lip_plant_step()(state, p_p, push, ad, bd)
    record = ca.vertcat(com, vel, zmp, cp, p_d, p_p, case)
    return ca.Function(
        "cp_closed_loop_step",
        [state, cpd, dT, verts, nv, push, bias, w, ad, bd],
        [nxt, record],
        ["state", "cp_desired", "dT", "vertices", "n_vertices", "push_force", "com_bias",
         "omega", "Ad", "Bd"],
        ["state_next", "record"],
    )  # fmt: skip


@cache
def build_cp_closed_loop_body(window: int = WINDOW) -> ca.Function:
    """The closed-loop macro step for a controller state already advanced to ``t``'s phase.

    ``(state, t, push_force, com_bias, omega, Ad, Bd, p) -> (plant_next, record)``: plant
    outputs, ``cp_control_output``, plant step (:data:`CLOSED_LOOP_RECORD`); an MX Function,
    so that the projection's outside cases stay a short-circuit branch.

    Parameters
    ----------
    window : int, optional
        Plan window of the controller state.
    """
    nx = layout(window).size
    state = ca.MX.sym("state", 6 + nx)
    t, push = ca.MX.sym("t"), ca.MX.sym("push_force", 2)
    bias, w = ca.MX.sym("com_bias", 2), ca.MX.sym("omega")
    ad, bd = ca.MX.sym("Ad", 3, 3), ca.MX.sym("Bd", 3, 2)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    plant = ca.reshape(state[:6], 3, 2)
    com, vel, zmp, _cp_meas = build_lip_plant_output()(plant, bias, w)
    y = build_cp_control_output(window)(state[6:], t, com, vel, p)
    cp, p_d, p_p, case, cp_des, cp_ref, dT, fl, fr, support, k, done = y[:N_LOOP_OUTPUTS]
    nxt = build_lip_plant_step()(plant, p_p, push, ad, bd)
    record = ca.vertcat(com, vel, zmp, cp, p_d, p_p, case, cp_des, cp_ref, dT, fl, fr, support, k,
                        done)  # fmt: skip
    return ca.Function(
        "cp_closed_loop_body",
        [state, t, push, bias, w, ad, bd, p],
        [ca.vec(nxt), record],
        ["state", "t", "push_force", "com_bias", "omega", "Ad", "Bd", "p"],
        ["plant_next", "record"],
    )


@cache
def _build_cp_closed_loop_adjust(window: int) -> ca.Function:
    """``(state, t, com_bias, omega, p) -> (x_next)``: the step adjustment
    (``cp_step_adjust``) on the plant's measured outputs at ``t``."""
    nx = layout(window).size
    # MX: the projection's outside cases stay a short-circuit branch (cp_step_adjust)
    state = ca.MX.sym("state", 6 + nx)
    t, bias, w = ca.MX.sym("t"), ca.MX.sym("com_bias", 2), ca.MX.sym("omega")
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    com, vel, _zmp, _cp = build_lip_plant_output()(ca.reshape(state[:6], 3, 2), bias, w)
    x_next = build_cp_step_adjust(window)(state[6:], t, com, vel, p)
    return ca.Function("cp_closed_loop_adjust", [state, t, bias, w, p], [x_next],
                       ["state", "t", "com_bias", "omega", "p"], ["x_next"])


@cache
def build_cp_closed_loop(n_rows: int, window: int = WINDOW) -> ca.Function:
    """One macro step of the CP controller system ``cp_controller`` and the LIP plant.

    ``(state, t, push_force, com_bias, omega, Ad, Bd, p, plan) -> (state_next, record)``;
    ``state`` is the plant state (3x2, column-major) followed by the controller state,
    ``plan`` the plan table (``n_rows`` rows of :data:`~cpmodel.cp_system.RECORD_FIELDS`,
    row-major), ``record`` the :data:`CLOSED_LOOP_RECORD` rows at the start of the step
    (DESIGN.md ordering: plant outputs, controller on them, plant step with the command held).
    The controller part is ``cp_controller`` (:func:`cpmodel.cp_system.build_cp_controller`)
    with its ``next_record`` looked up in ``plan`` (row
    :func:`~cpmodel.cp_system.plan_row_index`): the plan window advances in a short-circuit
    branch, then one SX body evaluates ``cp_control_output`` between the plant's output and
    step Functions.
    """
    nx = layout(window).size
    nf = len(RECORD_FIELDS)
    state = ca.MX.sym("state", 6 + nx)
    t, push = ca.MX.sym("t"), ca.MX.sym("push_force", 2)
    bias, w = ca.MX.sym("com_bias", 2), ca.MX.sym("omega")
    ad, bd = ca.MX.sym("Ad", 3, 3), ca.MX.sym("Bd", 3, 2)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    plan = ca.MX.sym("plan", n_rows * nf)
    x = state[6:]
    row = ca.fmin(x[0] + window, n_rows - 1)  # plan_row_index
    incoming = plan[ca.DM(range(nf)) + nf * row]
    due = build_cp_advance_due(window)(x, t)
    x1 = short_circuit("advance_if_due", due, build_cp_plan_advance(window), first_argument,
                       (x, incoming, p))  # fmt: skip
    adjust = build_cp_adjust_due(window)(x1, t, p)
    adjust_fn = _build_cp_closed_loop_adjust(window)
    x2 = short_circuit("adjust_if_due", adjust,
                       lambda x_, lip, *r: adjust_fn(ca.vertcat(lip, x_), *r), first_argument,
                       (x1, state[:6], t, bias, w, p))  # fmt: skip
    nxt, record = build_cp_closed_loop_body(window)(ca.vertcat(state[:6], x2), t, push, bias,
                                                    w, ad, bd, p)  # fmt: skip
    return ca.Function(
        "cp_closed_loop",
        [state, t, push, bias, w, ad, bd, p, plan],
        [ca.vertcat(nxt, x2), record],
        ["state", "t", "push_force", "com_bias", "omega", "Ad", "Bd", "p", "plan"],
        ["state_next", "record"],
    )


#: Rows of the ``record`` output of :func:`build_cp_closed_loop`: (name, first row, size).
CLOSED_LOOP_RECORD: tuple[tuple[str, int, int], ...] = (
    ("com", 0, 2), ("com_vel", 2, 2), ("zmp", 4, 2), ("cp", 6, 2), ("zmp_des", 8, 2),
    ("zmp_cmd", 10, 2), ("projection_case", 12, 1), ("cp_des", 13, 2), ("cp_ref", 15, 2),
    ("dT_now", 17, 1), ("foot_left", 18, 4), ("foot_right", 22, 4), ("support", 26, 1),
    ("step_index", 27, 1), ("walking_done", 28, 1),
)  # fmt: skip


Evaluator = Literal["auto", "compiled", "vm"]

#: Samples per call of the compiled closed-loop horizon.
HORIZON_CHUNK = 1024


def require_plan_timing(plan: GaitPlan) -> None:
    """Refuse a plan with ``contact_timing = "contact"`` for a LIP closed loop.

    The LIP plant has no touchdown outputs, so the touchdown rule
    (:func:`cpmodel.cp_system.build_cp_touchdown`) would hold every step; the in-process LIP
    loops refuse such a plan instead (the biped, :func:`cpmodel.biped.simulate_biped`, and
    the controller FMUs with the ``BipedPlant`` take it).

    Parameters
    ----------
    plan : GaitPlan

    Raises
    ------
    InvalidParameterError
        ``contact_timing`` is ``"contact"``.
    """
    if plan.params.contact_timing != "plan":
        raise InvalidParameterError(
            "contact_timing", plan.params.contact_timing, "'plan' on the LIP",
            "the LIP plant has no touchdown outputs (the biped and the controller FMUs with "
            "BipedPlant take 'contact')",
        )


def _initial_state(
    plan: GaitPlan, com0: np.ndarray | None, com_vel0: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    c = plan.com_start if com0 is None else check_points(com0, "com0")[0][0]
    v = np.zeros(2) if com_vel0 is None else check_points(com_vel0, "com_vel0")[0][0]
    return c, v


def simulate_cp(
    plan: GaitPlan,
    mode: ControlMode | int = ControlMode.CPT,
    *,
    plant: LipPlantParameters | None = None,
    push: PushProfile | None = None,
    cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    dT: float | None = None,
    dT_min: float | None = None,
    extra_time: float = 0.0,
    targets: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
    com0: Sequence[float] | None = None,
    com_vel0: Sequence[float] | None = None,
    evaluator: Evaluator = "auto",
) -> SimulationResult:
    """Simulate a CP controller (CPT or CPS) on the LIP plant over the plan (fast path).

    Parameters
    ----------
    plan : GaitPlan
    mode : ControlMode
        CPT (0) or CPS (1).
    plant : LipPlantParameters, optional
        Plant (ZMP lag, COM bias, mass, Ts); default ideal LIP at the plan's COM height.
    push : PushProfile, optional
        External force on the COM.
    cpt_reference : CptReference
        CPT's target past a phase end (see :class:`~cpmodel.cp_control.CptReference`).
    dT, dT_min : float, optional
        Override the plan's CPT dT / CPS dT_min [s].
    extra_time : float
        Simulate this long past the end of the plan [s] (the plan holds its rest point).
    targets : callable, optional
        ``targets(t) -> (cp_desired (N, 2), dT (N,))`` replacing the plan's, e.g. a constant
        target for standing experiments.
    com0, com_vel0 : array_like, optional
        Initial true COM state (default: the plan's start, at rest).
    evaluator : {"auto", "compiled", "vm"}
        Generated C (``"compiled"``), CasADi's VM (``"vm"``), or compiled when possible.

    Returns
    -------
    SimulationResult
    """
    mode = control_mode(mode)
    require_plan_timing(plan)
    pp = plant if plant is not None else LipPlantParameters(
        com_height=plan.params.com_height, gravity=plan.params.gravity
    )
    if abs(pp.com_height - plan.params.com_height) > 1e-12:
        raise InvalidParameterError(
            "plant.com_height", pp.com_height, f"equal to the plan's {plan.params.com_height} m"
        )
    check_nonnegative(extra_time, "extra_time", "s")
    if targets is not None:
        return _simulate_cp_targets(plan, mode, pp, push, extra_time, targets, com0, com_vel0,
                                    evaluator)  # fmt: skip
    t = plan.time_grid(pp.Ts, extra_time)
    n = len(t)
    values = controller_parameter_values(plan.params, mode=mode, dT=dT, dT_min=dT_min,
                                         cpt_reference=cpt_reference)  # fmt: skip
    pvec = parameter_vector(values)
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    c0, v0 = _initial_state(plan, com0, com_vel0)
    lip = LipPlant(pp, c0, v0)
    table = plan.records
    x0 = np.asarray(build_cp_plan_init()(initial_window(table), pvec)).ravel()
    state0 = np.concatenate([lip.state.ravel(order="F"), x0])
    args = (t.reshape(n, 1), forces, np.asarray(pp.com_bias, dtype=float), pp.omega,
            lip.Ad.ravel(order="F"), lip.Bd.ravel(order="F"), pvec)  # fmt: skip
    loop = _event_loop() if evaluator != "vm" else None
    if loop is not None:
        final_state, records = loop(n, state0, *args, table=table)
        used = "compiled"
    elif evaluator == "compiled":
        raise CompilerUnavailableError("evaluator='compiled' needs a C compiler")
    else:
        horizon = chunked(build_cp_closed_loop(len(table)), HORIZON_CHUNK, accumulate=True,
                          evaluator="vm")  # fmt: skip
        states, records = horizon(n, state0, *args, table.ravel())
        final_state, used = states[-1], "vm"
    rec = records.T.copy()
    if not np.all(np.isfinite(rec)):
        raise SimulationError("the closed loop produced non-finite values")
    cols = closed_loop_columns(t, rec, forces)
    final = final_state[:6].reshape(3, 2, order="F")
    return SimulationResult(
        controller=mode.name,
        columns=cols,
        plan=plan,
        Ts=pp.Ts,
        meta={"evaluator": used, "final_state": final, "plant": pp,
              "cpt_reference": cpt_reference_option(cpt_reference).name,
              "controller_state": final_state[6:].copy()},
    )  # fmt: skip


@cache
def _event_loop() -> CompiledEventLoop | None:
    """The compiled closed loop of :func:`simulate_cp` (None without a C compiler)."""
    try:
        return cp_event_loop()
    except CompilerUnavailableError:
        return None


def cp_event_loop(body: ca.Function | None = None) -> CompiledEventLoop:
    """The compiled closed loop of :func:`simulate_cp`: ``cp_advance_due`` /
    ``cp_plan_advance`` / the step adjustment / the closed-loop body
    (:func:`build_cp_closed_loop_body`), stepped in C; the same computation as the
    ``mapaccum`` of :func:`build_cp_closed_loop` (the VM path). Cached per ``body``.

    Parameters
    ----------
    body : casadi.Function, optional
        Another body with the signature of :func:`build_cp_closed_loop_body` (e.g. the
        same one expanded into one SX Function, for measurements in
        :mod:`verification.perf`); default the body itself.

    Raises
    ------
    CompilerUnavailableError
        Without a C compiler.
    """
    if not have_compiler():
        raise CompilerUnavailableError("the compiled closed loop needs a C compiler (set $CC)")
    return _cp_event_loop(build_cp_closed_loop_body(WINDOW) if body is None else body)


@cache
def _cp_event_loop(body: ca.Function) -> CompiledEventLoop:
    return CompiledEventLoop(build_cp_advance_due(), build_cp_plan_advance(), body,
                             per_sample=(2,), p_index=7, lookahead=WINDOW,
                             adjust_due=build_cp_adjust_due(),
                             adjust=_build_cp_closed_loop_adjust(WINDOW),
                             adjust_inputs=(3, 4, 7))  # fmt: skip


def closed_loop_columns(
    t: np.ndarray, rec: np.ndarray, forces: np.ndarray
) -> dict[str, np.ndarray]:
    """Schema columns (and the extras of :func:`simulate_cp`) from the rows of
    :func:`build_cp_closed_loop`'s record (:data:`CLOSED_LOOP_RECORD` x N samples).

    Parameters
    ----------
    t : ndarray
        Sample instants (N,) [s].
    rec : ndarray
        The record rows, (rows, N).
    forces : ndarray
        Push forces (N, 2) [N].
    """
    rows = {name: rec[start : start + size] for name, start, size in CLOSED_LOOP_RECORD}
    cols: dict[str, np.ndarray] = {"time": t}
    for name in ("com", "zmp", "zmp_cmd", "zmp_des", "cp", "cp_des", "cp_ref"):
        cols[f"{name}_x"], cols[f"{name}_y"] = rows[name][0].copy(), rows[name][1].copy()
    cols["com_vx"], cols["com_vy"] = rows["com_vel"][0].copy(), rows["com_vel"][1].copy()
    cols["dT_now"] = rows["dT_now"][0].copy()
    for side in ("left", "right"):
        f = rows[f"foot_{side}"]
        for i, ax in enumerate("xyz"):
            cols[f"foot_{side}_{ax}"] = f[i].copy()
    for name in ("support", "step_index", "walking_done"):
        cols[name] = np.round(rows[name][0]).astype(int)
    cols["push_force_x"], cols["push_force_y"] = forces[:, 0].copy(), forces[:, 1].copy()
    for side in ("left", "right"):  # extras after the schema columns
        cols[f"foot_{side}_yaw"] = rows[f"foot_{side}"][3].copy()
    cols["projection_case"] = np.round(rows["projection_case"][0]).astype(int)
    return cols


def _simulate_cp_targets(
    plan: GaitPlan,
    mode: ControlMode,
    pp: LipPlantParameters,
    push: PushProfile | None,
    extra_time: float,
    targets: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    com0: Sequence[float] | None,
    com_vel0: Sequence[float] | None,
    evaluator: Evaluator,
) -> SimulationResult:
    """:func:`simulate_cp` with externally given targets ``(cp_desired, dT)`` (the plan only
    supplies the support polygons): the law (12) and the projection without the plan."""
    t = plan.time_grid(pp.Ts, extra_time)
    n = len(t)
    samples = plan.sample(t)
    cp_des, dts = targets(t)
    cp_des = np.broadcast_to(np.asarray(cp_des, dtype=float), (n, 2))
    dts = np.broadcast_to(np.asarray(dts, dtype=float), (n,))
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    c0, v0 = _initial_state(plan, com0, com_vel0)
    lip = LipPlant(pp, c0, v0)
    horizon = chunked(
        build_cp_closed_loop_step(), HORIZON_CHUNK, accumulate=True, evaluator=evaluator
    )
    # a (rows, cols) matrix input per sample is its column-major ravel
    states, records = horizon(
        n,
        lip.state.ravel(order="F"),
        cp_des,
        dts.reshape(n, 1),
        samples.polygon_vertices.reshape(n, 2 * MAX_VERTICES),
        samples.polygon_n.reshape(n, 1),
        forces,
        np.asarray(pp.com_bias, dtype=float),
        pp.omega,
        lip.Ad.ravel(order="F"),
        lip.Bd.ravel(order="F"),
    )
    rec = records.T.copy()
    if not np.all(np.isfinite(rec)):
        raise SimulationError("the closed loop produced non-finite values")
    cols = schema_columns(t, rec[0:2], rec[2:4], rec[4:6], rec[6:8], rec[8:10], rec[10:12],
                    cp_des, samples.cp_ref, dts, samples, forces)  # fmt: skip
    cols["projection_case"] = np.round(rec[12]).astype(int)
    final = states[-1].reshape(3, 2, order="F")
    return SimulationResult(
        controller=mode.name, columns=cols, plan=plan, Ts=pp.Ts,
        meta={"evaluator": horizon.evaluator, "final_state": final, "plant": pp,
              "cpt_reference": "external targets"},
    )  # fmt: skip


def schema_columns(
    t: np.ndarray,
    com: np.ndarray,
    vel: np.ndarray,
    zmp: np.ndarray,
    cp: np.ndarray,
    zmp_des: np.ndarray,
    zmp_cmd: np.ndarray,
    cp_des: np.ndarray,
    cp_ref: np.ndarray,
    dts: np.ndarray,
    samples: object,
    forces: np.ndarray,
) -> dict[str, np.ndarray]:
    """Assemble the DESIGN.md schema columns of a run.

    Parameters
    ----------
    t : ndarray
        Sample instants (N,) [s].
    com, vel, zmp, cp, zmp_des, zmp_cmd : ndarray
        Rows (2, N) [m, m/s].
    cp_des, cp_ref : ndarray
        Points (N, 2) [m].
    dts : ndarray
        dT per sample (N,) [s].
    samples : PlanSamples
        The plan sampled on ``t`` (feet, support, phase).
    forces : ndarray
        Push forces (N, 2) [N].
    """
    cols: dict[str, np.ndarray] = {"time": t}
    for name, arr in (("com", com), ("zmp", zmp), ("zmp_cmd", zmp_cmd), ("zmp_des", zmp_des),
                      ("cp", cp)):  # fmt: skip
        cols[f"{name}_x"], cols[f"{name}_y"] = arr[0].copy(), arr[1].copy()
    cols["com_vx"], cols["com_vy"] = vel[0].copy(), vel[1].copy()
    for name, arr in (("cp_des", cp_des), ("cp_ref", cp_ref)):
        cols[f"{name}_x"], cols[f"{name}_y"] = arr[:, 0].copy(), arr[:, 1].copy()
    cols["dT_now"] = np.asarray(dts, dtype=float).copy()
    for side in ("left", "right"):
        f = getattr(samples, f"foot_{side}")
        for i, ax in enumerate("xyz"):
            cols[f"foot_{side}_{ax}"] = f[:, i].copy()
    cols["support"] = samples.support.astype(int)
    cols["step_index"] = samples.step_index.astype(int)
    cols["walking_done"] = samples.walking_done.astype(int)
    cols["push_force_x"], cols["push_force_y"] = forces[:, 0].copy(), forces[:, 1].copy()
    for side in ("left", "right"):  # extras after the schema columns
        cols[f"foot_{side}_yaw"] = np.asarray(getattr(samples, f"foot_{side}_yaw"),
                                              dtype=float).copy()  # fmt: skip
    return cols


# ------------------------------------------------------------------------------ step-wise
def simulate_stepwise(
    plan: GaitPlan,
    mode: ControlMode | int = ControlMode.CPT,
    *,
    plant: LipPlantParameters | None = None,
    push: PushProfile | None = None,
    cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    dT: float | None = None,
    dT_min: float | None = None,
    extra_time: float = 0.0,
) -> SimulationResult:
    """The same closed loop as :func:`simulate_cp`, one Python step at a time.

    Uses :class:`~cpmodel.controllers.CapturePointController` (buffered CasADi) and the
    numeric :class:`~cpmodel.plant.LipPlant`; slower, and the independent second computation.
    """
    require_plan_timing(plan)
    pp = plant if plant is not None else LipPlantParameters(
        com_height=plan.params.com_height, gravity=plan.params.gravity
    )
    ctrl = CapturePointController(plan, mode, dT=dT, dT_min=dT_min, cpt_reference=cpt_reference)
    lip = LipPlant(pp, plan.com_start, np.zeros(2))
    t = plan.time_grid(pp.Ts, extra_time)
    n = len(t)
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    buf = {k: np.zeros((n, 2)) for k in ("com", "vel", "zmp", "cp", "zd", "zc", "cpd", "cpr")}
    dts = np.zeros(n)
    case = np.zeros(n, dtype=int)
    feet = np.zeros((n, 8))  # the controller's feet (x, y, z, yaw each): adjusted ones too
    phase = np.zeros((n, 3), dtype=int)  # support, step_index, walking_done
    for k, tk in enumerate(t):
        y = lip.outputs()
        o = ctrl.step(float(tk), y["com"], y["com_vel"])
        buf["com"][k], buf["vel"][k], buf["zmp"][k] = y["com"], y["com_vel"], y["zmp"]
        buf["cp"][k], buf["zd"][k], buf["zc"][k] = o.cp, o.zmp_des, o.zmp_cmd
        buf["cpd"][k], buf["cpr"][k] = o.cp_des, o.cp_ref
        dts[k], case[k] = o.dT_now, o.projection_case
        feet[k, 0:3], feet[k, 3], feet[k, 4:7], feet[k, 7] = (o.foot_left, o.foot_left_yaw,
                                                              o.foot_right, o.foot_right_yaw)
        phase[k] = o.support, o.step_index, o.walking_done
        lip.step(o.zmp_cmd, forces[k])
    samples = replace(plan.sample(t), foot_left=feet[:, 0:3], foot_left_yaw=feet[:, 3],
                      foot_right=feet[:, 4:7], foot_right_yaw=feet[:, 7], support=phase[:, 0],
                      step_index=phase[:, 1], walking_done=phase[:, 2].astype(bool))
    cols = schema_columns(t, buf["com"].T, buf["vel"].T, buf["zmp"].T, buf["cp"].T, buf["zd"].T,
                    buf["zc"].T, buf["cpd"], buf["cpr"], dts, samples, forces)  # fmt: skip
    cols["projection_case"] = case
    return SimulationResult(
        controller=control_mode(mode).name, columns=cols, plan=plan, Ts=pp.Ts,
        meta={"evaluator": "stepwise", "final_state": lip.state, "plant": pp},
    )  # fmt: skip


# ------------------------------------------------------------------------------ preview
def simulate_preview(
    plan: GaitPlan,
    *,
    plant: LipPlantParameters | None = None,
    push: PushProfile | None = None,
    extra_time: float = 0.0,
    gains: PreviewGains | None = None,
    stabilizer: ZmpComStabilizer | None = None,
    reference: Literal["footsteps", "plan"] = "footsteps",
) -> SimulationResult:
    r"""Preview control (Kajita 2003 pattern + ZMP/COM stabiliser) on the LIP plant.

    The pattern generator sees a piecewise-constant ZMP reference, by default the
    conventional footstep reference (:attr:`~cpmodel.gait.GaitPlan.footstep_zmp`: stance
    ankle in single support, midpoint of the feet in double support), or with
    ``reference="plan"`` the CP plan's own ideal ZMP, and produces
    :math:`(c_{ref}, \dot c_{ref}, p_{ref})` at every 1 ms instant
    (computed for the whole grid at once: it depends on time only). Each control period the
    stabiliser commands :math:`p = p_{ref} + K_x (c_m - c_{ref}) + K_v(\dot c_m - \dot c_{ref})`
    from the measured COM state, clamped to the current support polygon by Euclidean
    projection (the preview controller has no CP line, so the paper's projection does not
    apply). Columns: ``zmp_des`` is the stabiliser's command before the clamp, ``zmp_cmd``
    after; ``cp_des`` is the CP of the pattern, :math:`c_{ref} + \dot c_{ref}/\omega`;
    ``cp_ref`` the plan's ideal CP (for comparison, as in the paper's Fig. 13); ``dT_now`` is
    0 (not applicable); ``projection_case`` is 1 when the clamp did nothing, 3 when it moved
    the ZMP.

    Parameters
    ----------
    gains : PreviewGains, optional
        Default :func:`~cpmodel.preview.compute_preview_gains` at the plan's COM height
        (dt = 5 ms, 1.6 s preview, Qe = 1, Qx = 0, R = 1e-6).
    stabilizer : ZmpComStabilizer, optional
        Default :meth:`ZmpComStabilizer.from_poles` (both COM-error poles at -2 omega).
    reference : {"footsteps", "plan"}
        The ZMP reference of the pattern generator (see above).
    """
    if reference not in ("footsteps", "plan"):
        raise InvalidParameterError("reference", reference, "'footsteps' or 'plan'")
    pp = plant if plant is not None else LipPlantParameters(
        com_height=plan.params.com_height, gravity=plan.params.gravity
    )
    w = pp.omega
    g = gains if gains is not None else _default_preview_gains(plan.params.com_height,
                                                                 plan.params.gravity)
    stab = stabilizer if stabilizer is not None else ZmpComStabilizer.from_poles(w)
    zmp_ref = plan.footstep_zmp if reference == "footsteps" else plan.zmp_ideal
    gen = PreviewPatternGenerator(g, plan.phase_starts, zmp_ref, com0=plan.com_start)
    check_nonnegative(extra_time, "extra_time", "s")
    t = plan.time_grid(pp.Ts, extra_time)
    n = len(t)
    pat = gen.generate(t)
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    lip = LipPlant(pp, plan.com_start, np.zeros(2))
    k_phase = plan.phase_index(t)
    polys = [ph.polygon for ph in plan.phases]
    # the stabiliser law and eq. (7) of the pattern (cpmodel.preview.build_preview_control)
    law = stab.evaluator(w)
    ins, (law_zd, _, law_cp_des) = law.inputs, law.outputs
    com, vel, zmp, cp = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    zd, zc, cp_des = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    case = np.ones(n, dtype=int)
    for k in range(n):
        y = lip.outputs()
        com[k], vel[k], zmp[k], cp[k] = y["com"], y["com_vel"], y["zmp"], y["cp"]
        ins[0][:], ins[1][:] = y["com"], y["com_vel"]
        ins[2][:], ins[3][:], ins[4][:] = pat.com[k], pat.com_vel[k], pat.zmp[k]
        law.evaluate()
        zd[k], cp_des[k] = law_zd, law_cp_des
        zc[k] = closest_point_unchecked(zd[k], polys[k_phase[k]])
        if np.any(zc[k] != zd[k]):
            case[k] = 3
        lip.step(zc[k], forces[k])
    samples = plan.sample(t)
    cols = schema_columns(t, com.T, vel.T, zmp.T, cp.T, zd.T, zc.T, cp_des,
                    samples.cp_ref, np.zeros(n), samples, forces)  # fmt: skip
    cols["projection_case"] = case
    if not np.all(np.isfinite(zc)):
        raise SimulationError("the preview closed loop produced non-finite values")
    return SimulationResult(
        controller="PREVIEW", columns=cols, plan=plan, Ts=pp.Ts,
        meta={"evaluator": "stepwise", "final_state": lip.state, "plant": pp,
              "pattern": pat, "stabilizer": stab, "preview_reference": reference},
    )  # fmt: skip


@cache
def _default_preview_gains(com_height: float, gravity: float) -> PreviewGains:
    return compute_preview_gains(com_height, gravity)
