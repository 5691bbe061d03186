r"""The CP closed loop on a perturbed LIP: measurement noise, computation delay, model error.

Robustness campaigns (:mod:`verification.campaign`) need three perturbations that
:func:`cpmodel.simulation.simulate_cp` does not model:

* **measurement noise**: the controller reads
  :math:`c_m(t_k) = c(t_k) + \Delta x_c + n_c(k)`, :math:`\dot c_m(t_k) = \dot c(t_k) + n_v(k)`,
  white Gaussian per axis and control period, std ``com_noise_std`` [m] and
  ``com_vel_noise_std`` [m/s], drawn by :func:`measurement_noise` from
  ``numpy.random.default_rng(noise_seed)`` (so a sample is reproducible from its seed);
* **computation delay** of :math:`k` control periods: the plant applies at :math:`t_j` the
  command the controller computed at :math:`t_{j-k}` (a FIFO of :math:`k` commands in the
  loop state, initialised with the plant's initial real ZMP, i.e. at rest);
* **model error**: the plant's :class:`~cpmodel.plant.LipPlantParameters` may have another
  ``com_height``/``gravity`` than the plan the controller was designed for (the controller's
  :math:`\omega` comes from its parameter vector, the plant's from its own parameters).

The parameters are the :class:`PlantPerturbation` rows of the one parameter table
(:mod:`cpmodel.parameters`). One macro step is composed, as in
:func:`cpmodel.simulation.build_cp_closed_loop`, of the plant's output Function
(:func:`~cpmodel.plant.build_lip_plant_output`), the controller system's period
(:func:`~cpmodel.cp_system.build_cp_control_output`) and the plant step
(:func:`~cpmodel.plant.build_lip_plant_step`), plus the noise inputs and the delay FIFO; it runs
in the same compiled event loop (:class:`~cpmodel.codegen.CompiledEventLoop`). With no noise,
no delay and no model error every number equals :func:`~cpmodel.simulation.simulate_cp`'s
bit for bit (adding a zero noise and a FIFO of length zero change no arithmetic;
``tests/test_campaign_perturbed.py`` compares them).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from cpmodel.codegen import CompiledEventLoop, CompilerUnavailableError, have_compiler
from cpmodel.cp_control import ControlMode, CptReference, control_mode
from cpmodel.cp_system import (
    N_LOOP_OUTPUTS,
    PARAMETER_NAMES,
    WINDOW,
    build_cp_adjust_due,
    build_cp_advance_due,
    build_cp_control_output,
    build_cp_plan_advance,
    build_cp_plan_init,
    build_cp_step_adjust,
    layout,
)
from cpmodel.errors import SimulationError
from cpmodel.gait import GaitPlan, controller_parameter_values, initial_window, parameter_vector
from cpmodel.parameters import check_parameters, dataclass_values
from cpmodel.plant import LipPlant, LipPlantParameters, build_lip_plant_output, build_lip_plant_step
from cpmodel.simulation import (
    PushProfile,
    SimulationResult,
    closed_loop_columns,
    require_plan_timing,
)

__all__ = [
    "PerturbedRun",
    "PlantPerturbation",
    "build_cp_perturbed_adjust",
    "build_cp_perturbed_body",
    "measurement_noise",
    "perturbed_event_loop",
    "perturbed_run",
    "simulate_cp_perturbed",
]


@dataclass(frozen=True)
class PlantPerturbation:
    """Measurement noise and computation delay of :func:`simulate_cp_perturbed`.

    Parameters
    ----------
    com_noise_std : float
        Std of the noise on the measured COM position, per axis [m], in [0, 0.5].
    com_vel_noise_std : float
        Std of the noise on the measured COM velocity, per axis [m/s], in [0, 10].
    noise_seed : int
        Seed of :func:`measurement_noise`, in [0, 2^31 - 1].
    control_delay : int
        Computation delay in control periods, in [0, 1000].
    """

    com_noise_std: float = 0.0
    com_vel_noise_std: float = 0.0
    noise_seed: int = 0
    control_delay: int = 0

    def __post_init__(self) -> None:
        # ranges: the one parameter table (cpmodel.parameters)
        check_parameters(dataclass_values(self), "PlantPerturbation")

    @property
    def is_zero(self) -> bool:
        """No noise and no delay."""
        return self.com_noise_std == 0 and self.com_vel_noise_std == 0 and self.control_delay == 0


def measurement_noise(n: int, perturbation: PlantPerturbation) -> np.ndarray:
    """Noise of ``n`` control periods, shape (n, 4): COM x, y [m], COM velocity x, y [m/s].

    ``numpy.random.default_rng(noise_seed).standard_normal((n, 4))`` scaled per column (all
    zeros without noise, so that the sum with the measurement is exact).

    Parameters
    ----------
    n : int
        Number of control periods.
    perturbation : PlantPerturbation
    """
    if perturbation.com_noise_std == 0 and perturbation.com_vel_noise_std == 0:
        return np.zeros((n, 4))
    z = np.random.default_rng(perturbation.noise_seed).standard_normal((n, 4))
    z[:, :2] *= perturbation.com_noise_std
    z[:, 2:] *= perturbation.com_vel_noise_std
    return z


@cache
def build_cp_perturbed_body(delay: int = 0, window: int = WINDOW) -> ca.Function:
    """The macro step of the perturbed loop for a controller state already at ``t``'s phase.

    ``(state, t, push_force, noise, com_bias, omega, Ad, Bd, p) -> (fast_next, record)``;
    ``state = [plant (6, column-major 3x2), fifo (2 delay), x (controller)]``,
    ``fast_next`` its first ``6 + 2 delay`` entries after the step, ``record`` the rows of
    :data:`cpmodel.simulation.CLOSED_LOOP_RECORD` (``com``/``com_vel`` as measured, with the
    noise; ``zmp_cmd`` the command the controller output at ``t``). ``omega``, ``Ad``, ``Bd``
    are the plant's, ``p`` the controller's.

    Parameters
    ----------
    delay : int
        Computation delay in control periods (>= 0).
    window : int
        Plan window of the controller state.
    """
    nx = layout(window).size
    nf = 6 + 2 * delay
    # MX: the projection's outside cases stay a short-circuit branch (cp_control_output)
    state = ca.MX.sym("state", nf + nx)
    t, push, noise = ca.MX.sym("t"), ca.MX.sym("push_force", 2), ca.MX.sym("noise", 4)
    bias, w = ca.MX.sym("com_bias", 2), ca.MX.sym("omega")
    ad, bd = ca.MX.sym("Ad", 3, 3), ca.MX.sym("Bd", 3, 2)
    p = ca.MX.sym("p", len(PARAMETER_NAMES))
    plant = ca.reshape(state[:6], 3, 2)
    com, vel, zmp, _cp_meas = build_lip_plant_output()(plant, bias, w)
    com, vel = com + noise[:2], vel + noise[2:]
    y = build_cp_control_output(window)(state[nf:], t, com, vel, p)
    cp, p_d, p_p, case, cp_des, cp_ref, dT, fl, fr, support, k, done = y[:N_LOOP_OUTPUTS]
    if delay:
        fifo = state[6:nf]
        applied, fifo_next = fifo[:2], ca.vertcat(fifo[2:], p_p)
    else:
        applied, fifo_next = p_p, ca.MX(0, 1)
    nxt = build_lip_plant_step()(plant, applied, push, ad, bd)
    record = ca.vertcat(com, vel, zmp, cp, p_d, p_p, case, cp_des, cp_ref, dT, fl, fr, support, k,
                        done)  # fmt: skip
    return ca.Function(
        f"cp_perturbed_body_d{delay}",
        [state, t, push, noise, bias, w, ad, bd, p],
        [ca.vertcat(ca.vec(nxt), fifo_next), record],
        ["state", "t", "push_force", "noise", "com_bias", "omega", "Ad", "Bd", "p"],
        ["fast_next", "record"],
    )


@cache
def build_cp_perturbed_adjust(delay: int = 0, window: int = WINDOW) -> ca.Function:
    """``(state, t, noise, com_bias, omega, p) -> (x_next)``: the step adjustment
    (``cp_step_adjust``) on the measured (noisy) COM state at ``t``, for the state layout of
    :func:`build_cp_perturbed_body`."""
    nx = layout(window).size
    nf = 6 + 2 * delay
    state = ca.SX.sym("state", nf + nx)
    t, noise = ca.SX.sym("t"), ca.SX.sym("noise", 4)
    bias, w = ca.SX.sym("com_bias", 2), ca.SX.sym("omega")
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    com, vel, _zmp, _cp = build_lip_plant_output()(ca.reshape(state[:6], 3, 2), bias, w)
    x_next = build_cp_step_adjust(window)(state[nf:], t, com + noise[:2], vel + noise[2:], p)
    return ca.Function(f"cp_perturbed_adjust_d{delay}", [state, t, noise, bias, w, p], [x_next],
                       ["state", "t", "noise", "com_bias", "omega", "p"], ["x_next"])


@cache
def perturbed_event_loop(delay: int = 0) -> CompiledEventLoop:
    """The compiled loop of :func:`simulate_cp_perturbed` for ``delay`` (cached per process).

    Raises
    ------
    CompilerUnavailableError
        Without a C compiler (campaign workers refuse rather than fall back to the VM).
    """
    if not have_compiler():
        raise CompilerUnavailableError("the perturbed closed loop needs a C compiler (set $CC)")
    return CompiledEventLoop(build_cp_advance_due(), build_cp_plan_advance(),
                             build_cp_perturbed_body(delay), per_sample=(2, 3),
                             p_index=8, lookahead=WINDOW, adjust_due=build_cp_adjust_due(),
                             adjust=build_cp_perturbed_adjust(delay),
                             adjust_inputs=(3, 4, 5, 8))  # fmt: skip


@dataclass(frozen=True)
class PerturbedRun:
    """The arguments of the perturbed loop (:func:`perturbed_event_loop`) for one run.

    Parameters
    ----------
    plant : LipPlantParameters
        The true plant.
    perturbation : PlantPerturbation
    time : ndarray, shape (n,)
        The control instants [s].
    forces : ndarray, shape (n, 2)
        The push force per instant [N].
    state0 : ndarray
        ``[plant (6), fifo (2 delay), controller state]`` at the start.
    inputs : tuple of ndarray
        The loop body's inputs after its state: ``t``, push force, noise, COM bias, omega,
        Ad, Bd, p.
    table : ndarray
        The plan's record table.
    """

    plant: LipPlantParameters
    perturbation: PlantPerturbation
    time: np.ndarray
    forces: np.ndarray
    state0: np.ndarray
    inputs: tuple[np.ndarray | float, ...]
    table: np.ndarray


def perturbed_run(
    plan: GaitPlan,
    mode: ControlMode | int = ControlMode.CPT,
    *,
    plant: LipPlantParameters | None = None,
    perturbation: PlantPerturbation | None = None,
    push: PushProfile | None = None,
    cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    dT: float | None = None,
    dT_min: float | None = None,
    extra_time: float = 0.0,
) -> PerturbedRun:
    """The loop arguments of :func:`simulate_cp_perturbed` (same parameters), for callers
    that run many walks in one call (:meth:`~cpmodel.codegen.CompiledEventLoop.batch`).

    Parameters
    ----------
    plan, mode, plant, perturbation, push, cpt_reference, dT, dT_min, extra_time
        As :func:`simulate_cp_perturbed`.
    """
    mode = control_mode(mode)
    require_plan_timing(plan)  # the LIP has no touchdown outputs
    pp = plant if plant is not None else LipPlantParameters(
        com_height=plan.params.com_height, gravity=plan.params.gravity
    )
    pert = perturbation if perturbation is not None else PlantPerturbation()
    t = plan.time_grid(pp.Ts, extra_time)
    n = len(t)
    pvec = parameter_vector(controller_parameter_values(
        plan.params, mode=mode, dT=dT, dT_min=dT_min, cpt_reference=cpt_reference))
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    lip = LipPlant(pp, plan.com_start, np.zeros(2))
    table = plan.records
    x0 = np.asarray(build_cp_plan_init()(initial_window(table), pvec)).ravel()
    fifo = np.tile(lip.state[2], pert.control_delay)  # at rest: the command = the real ZMP
    state0 = np.concatenate([lip.state.ravel(order="F"), fifo, x0])
    inputs = (t.reshape(n, 1), forces, measurement_noise(n, pert),
              np.asarray(pp.com_bias, dtype=float), pp.omega, lip.Ad.ravel(order="F"),
              lip.Bd.ravel(order="F"), pvec)  # fmt: skip
    return PerturbedRun(plant=pp, perturbation=pert, time=t, forces=forces, state0=state0,
                        inputs=inputs, table=table)  # fmt: skip


def simulate_cp_perturbed(
    plan: GaitPlan,
    mode: ControlMode | int = ControlMode.CPT,
    *,
    plant: LipPlantParameters | None = None,
    perturbation: PlantPerturbation | None = None,
    push: PushProfile | None = None,
    cpt_reference: CptReference | int = CptReference.NEXT_PHASE,
    dT: float | None = None,
    dT_min: float | None = None,
    extra_time: float = 0.0,
) -> SimulationResult:
    """A CP controller (CPT/CPS) on the perturbed LIP (module docstring), compiled loop.

    Parameters
    ----------
    plan : GaitPlan
        The plan the controller runs (its ``com_height``/``gravity`` are the controller's).
    mode : ControlMode
        CPT (0) or CPS (1).
    plant : LipPlantParameters, optional
        The true plant; may differ from the plan in ``com_height`` and ``gravity`` (model
        error). Default: ideal LIP at the plan's COM height.
    perturbation : PlantPerturbation, optional
        Measurement noise and computation delay (default none).
    push : PushProfile, optional
        External force on the COM.
    cpt_reference, dT, dT_min, extra_time
        As :func:`cpmodel.simulation.simulate_cp`.

    Returns
    -------
    SimulationResult
        The columns of :func:`~cpmodel.simulation.simulate_cp` (COM as measured).
    """
    mode = control_mode(mode)
    run = perturbed_run(plan, mode, plant=plant, perturbation=perturbation, push=push,
                        cpt_reference=cpt_reference, dT=dT, dT_min=dT_min,
                        extra_time=extra_time)  # fmt: skip
    pp, pert, t, forces = run.plant, run.perturbation, run.time, run.forces
    loop = perturbed_event_loop(pert.control_delay)
    final_state, records = loop(len(t), run.state0, *run.inputs, table=run.table)
    rec = records.T.copy()
    if not np.all(np.isfinite(rec)):
        raise SimulationError("the closed loop produced non-finite values")
    return SimulationResult(
        controller=mode.name, columns=closed_loop_columns(t, rec, forces), plan=plan, Ts=pp.Ts,
        meta={"evaluator": "compiled", "final_state": final_state[:6].reshape(3, 2, order="F"),
              "plant": pp, "perturbation": pert},
    )  # fmt: skip
