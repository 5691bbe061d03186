r"""Closed loop of a step-wise controller and the multibody biped, in process."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Literal

import numpy as np

from cpmodel._validation import check_nonnegative
from cpmodel.biped.model import BIPED_INPUT_NAMES, BipedParameters
from cpmodel.biped.plant import BipedPlant
from cpmodel.biped.soles import sole_yaw
from cpmodel.controllers import CapturePointController, PreviewController
from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError, SimulationError
from cpmodel.gait import GaitPlan
from cpmodel.simulation import PushProfile, SimulationResult, schema_columns

__all__ = ["ControllerName", "simulate_biped"]

ControllerName = Literal["cpt", "cps", "preview"]


def _make_controller(
    plan: GaitPlan, controller: str
) -> CapturePointController | PreviewController:
    name = controller.lower() if isinstance(controller, str) else ""
    if name == "cpt":
        return CapturePointController(plan, ControlMode.CPT)
    if name == "cps":
        return CapturePointController(plan, ControlMode.CPS)
    if name == "preview":
        return PreviewController(plan)
    raise InvalidParameterError("controller", controller, "'cpt', 'cps' or 'preview'")


def simulate_biped(
    plan: GaitPlan,
    controller: ControllerName = "cpt",
    *,
    params: BipedParameters | None = None,
    push: PushProfile | None = None,
    extra_time: float = 0.0,
    stop_on_fall: bool = True,
    record_qpos: bool = True,
) -> SimulationResult:
    """Closed loop of a step-wise controller and :class:`BipedPlant`, in process.

    Per 1 ms macro step (DESIGN.md order): read the plant outputs, ``controller.step``, plant
    step with the commands (and the push) held. The feet, ``support`` and ``step_index``
    columns are the plan's (bit for bit the controller's with fixed footholds) or, with
    ``step_adjustment`` or ``contact_timing`` (the CP controller gets the plant's touchdown
    flags), the controller's adjusted commands. Columns: the DESIGN.md schema of
    :mod:`cpmodel.simulation` (built by its ``schema_columns``), plus ``projection_case``,
    ``push_force_x/y``, ``walking_done``, ``fallen``, the true COM ``com_true_x/y/z``, the
    true torso tilt ``torso_tilt`` [rad], the true sole centres
    ``sole_left_x/y/z``, ``sole_right_x/y/z`` and yaws ``sole_left_yaw``, ``sole_right_yaw``
    [rad] (:func:`~cpmodel.biped.soles.sole_yaw`), the commanded sole yaws
    ``foot_left_yaw``, ``foot_right_yaw`` [rad] (the controller's outputs, plant inputs),
    the CP controller's adjusted step ``next_foot_x/y`` [m] and ``step_duration`` [s] (NaN
    for the preview controller) and the plant's touchdown flags ``contact_left``,
    ``contact_right`` (0/1, from its FT sensors).

    Parameters
    ----------
    plan : GaitPlan
    controller : {"cpt", "cps", "preview"}
    params : BipedParameters, optional
        Default :meth:`BipedParameters.for_plan`.
    push : PushProfile, optional
        Force on the torso.
    extra_time : float
        Simulate this long past the plan's end [s].
    stop_on_fall : bool
        End the run 0.5 s after a fall (the remaining rows are cut).
    record_qpos : bool
        Keep the MuJoCo ``qpos`` of every row in ``meta["qpos"]`` (for rendering).

    Returns
    -------
    SimulationResult
        ``controller`` is ``"CPT"``, ``"CPS"`` or ``"PREVIEW"``; ``meta`` holds ``plant``
        (the parameters), ``fallen``, ``fall_time``, ``qpos``, ``wall_time`` [s] and
        ``real_time_factor`` (simulated / wall time).
    """
    ctrl = _make_controller(plan, controller)
    pp = params if params is not None else BipedParameters.for_plan(plan)
    if abs(pp.com_height - plan.params.com_height) > 1e-12:
        raise InvalidParameterError(
            "params.com_height", pp.com_height, f"equal to the plan's {plan.params.com_height} m"
        )
    check_nonnegative(extra_time, "extra_time", "s")
    plant = BipedPlant(pp)
    ts = pp.control_period
    t = plan.time_grid(ts, extra_time)
    n = len(t)
    forces = push.sample(t) if push is not None else np.zeros((n, 2))
    rec = np.zeros((n, 12))  # com, vel, zmp, cp, zmp_des, zmp_cmd
    cpd, cpr = np.zeros((n, 2)), np.zeros((n, 2))
    dts = np.zeros(n)
    case = np.zeros(n, dtype=int)
    # fallen, com_true (3), tilt, sole_left (3), sole_right (3), sole yaws (2), foot yaws (2),
    # next foot (2), step duration, contacts (2)
    extra = np.zeros((n, 20))
    # the controller's feet (x, y, z, yaw each) and support, step index, walking_done
    feet, phase = np.zeros((n, 8)), np.zeros((n, 3), dtype=int)
    qpos = np.zeros((n, plant.model.nq)) if record_qpos else None
    d = plant.data
    torso, (sole_left, sole_right) = plant.torso_body, plant.sole_sites
    u = np.zeros(len(BIPED_INPUT_NAMES))
    fall_row = None
    last = n
    wall = time.perf_counter()
    for k in range(n):
        y = plant.outputs()
        if isinstance(ctrl, CapturePointController):  # touchdown: the plan's contact_timing
            o = ctrl.step(float(t[k]), y.com, y.com_vel, (y.contact_left, y.contact_right))
        else:
            o = ctrl.step(float(t[k]), y.com, y.com_vel)
        rec[k, 0:2], rec[k, 2:4], rec[k, 4:6], rec[k, 6:8] = y.com, y.com_vel, y.zmp, o.cp
        rec[k, 8:10], rec[k, 10:12] = o.zmp_des, o.zmp_cmd
        cpd[k], cpr[k], dts[k], case[k] = o.cp_des, o.cp_ref, o.dT_now, o.projection_case
        extra[k, 0] = y.fallen
        extra[k, 1:4] = d.subtree_com[torso]
        extra[k, 4] = plant.torso_tilt()
        extra[k, 5:8] = d.site_xpos[sole_left]
        extra[k, 8:11] = d.site_xpos[sole_right]
        extra[k, 11] = sole_yaw(d.site_xmat[sole_left])
        extra[k, 12] = sole_yaw(d.site_xmat[sole_right])
        extra[k, 13], extra[k, 14] = o.foot_left_yaw, o.foot_right_yaw
        if o.next_foot is not None:
            extra[k, 15:17], extra[k, 17] = o.next_foot, o.step_duration
        else:
            extra[k, 15:18] = np.nan
        extra[k, 18], extra[k, 19] = y.contact_left, y.contact_right
        feet[k, 0:3], feet[k, 3], feet[k, 4:7], feet[k, 7] = (o.foot_left, o.foot_left_yaw,
                                                              o.foot_right, o.foot_right_yaw)
        phase[k] = o.support, o.step_index, o.walking_done
        if qpos is not None:
            qpos[k] = d.qpos
        if y.fallen and fall_row is None:
            fall_row = k
        if stop_on_fall and fall_row is not None and k - fall_row >= round(0.5 / ts):
            last = k + 1
            break
        u[0:2], u[2:5], u[5:8] = o.zmp_cmd, o.foot_left, o.foot_right
        u[8] = o.support
        u[9:11] = forces[k]
        u[11], u[12] = o.foot_left_yaw, o.foot_right_yaw
        if not np.all(np.isfinite(u)):
            raise SimulationError(f"the controller produced non-finite commands at t = {t[k]:g}")
        plant.step_array(1, u)
    wall = time.perf_counter() - wall
    sl = slice(0, last)
    t, rec, forces = t[sl], rec[sl], forces[sl]
    samples = plan.sample(t)
    if plan.params.step_adjustment != "fixed" or plan.params.contact_timing != "plan":
        # the adjusted feet and support (or their timing by touchdown), as commanded
        f, ph = feet[sl], phase[sl]
        samples = replace(samples, foot_left=f[:, 0:3], foot_left_yaw=f[:, 3],
                          foot_right=f[:, 4:7], foot_right_yaw=f[:, 7], support=ph[:, 0],
                          step_index=ph[:, 1], walking_done=ph[:, 2].astype(bool))  # fmt: skip
    cols = schema_columns(t, rec[:, 0:2].T, rec[:, 2:4].T, rec[:, 4:6].T, rec[:, 6:8].T,
                    rec[:, 8:10].T, rec[:, 10:12].T, cpd[sl], cpr[sl], dts[sl], samples,
                    forces)  # fmt: skip
    cols["projection_case"] = case[sl]
    ex = extra[sl]
    cols["fallen"] = ex[:, 0].astype(int)
    for i, ax in enumerate("xyz"):
        cols[f"com_true_{ax}"] = ex[:, 1 + i].copy()
        cols[f"sole_left_{ax}"] = ex[:, 5 + i].copy()
        cols[f"sole_right_{ax}"] = ex[:, 8 + i].copy()
    cols["torso_tilt"] = ex[:, 4].copy()
    for i, name in enumerate(("sole_left_yaw", "sole_right_yaw", "foot_left_yaw",
                              "foot_right_yaw")):  # fmt: skip
        cols[name] = ex[:, 11 + i].copy()
    for i, name in enumerate(("next_foot_x", "next_foot_y", "step_duration")):
        cols[name] = ex[:, 15 + i].copy()
    cols["contact_left"] = ex[:, 18].astype(int)
    cols["contact_right"] = ex[:, 19].astype(int)
    name = {"cpt": "CPT", "cps": "CPS", "preview": "PREVIEW"}[controller.lower()]
    return SimulationResult(
        controller=name, columns=cols, plan=plan, Ts=ts,
        meta={"evaluator": "biped", "plant": pp, "fallen": fall_row is not None,
              "fall_time": None if fall_row is None else float(t[fall_row]),
              "qpos": None if qpos is None else qpos[sl], "wall_time": wall,
              "real_time_factor": float(t[-1]) / wall if wall > 0 else float("inf")},
    )  # fmt: skip
