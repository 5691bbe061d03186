"""The perturbed closed loop (cpmodel.perturbed): noise, delay and model error.

Two independent computations each: the compiled loop against simulate_cp (no perturbation:
bit for bit) and against a step-by-step Python loop built from CapturePointController and
LipPlant with the FIFO and the noise applied by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from cpmodel import ControlMode, LipPlantParameters, default_gait, simulate_cp
from cpmodel.controllers import CapturePointController
from cpmodel.errors import InvalidParameterError
from cpmodel.perturbed import PlantPerturbation, measurement_noise, simulate_cp_perturbed
from cpmodel.plant import LipPlant
from cpmodel.simulation import PushProfile


@pytest.mark.parametrize("mode", [ControlMode.CPT, ControlMode.CPS], ids=["cpt", "cps"])
def test_unperturbed_equals_simulate_cp_bitwise(mode: ControlMode) -> None:
    plan = default_gait()
    pp = LipPlantParameters(zmp_lag=0.05, com_bias=(0.01, -0.005))
    push = PushProfile((40.0, -20.0), 2.0, 0.1)
    a = simulate_cp(plan, mode, plant=pp, push=push, extra_time=0.5)
    b = simulate_cp_perturbed(plan, mode, plant=pp, push=push, extra_time=0.5)
    assert set(a.columns) == set(b.columns)
    for name, col in a.columns.items():
        assert np.array_equal(col, b.columns[name]), name  # exact: no arithmetic changed


def _stepwise(plan, mode, pp: LipPlantParameters, pert: PlantPerturbation) -> np.ndarray:
    """The perturbed loop in Python: controller on the noisy measurement, FIFO of commands."""
    ctrl = CapturePointController(plan, mode)
    lip = LipPlant(pp, plan.com_start, np.zeros(2))
    t = plan.time_grid(pp.Ts)
    noise = measurement_noise(len(t), pert)
    fifo = [lip.state[2].copy() for _ in range(pert.control_delay)]
    cp = np.zeros((len(t), 2))
    for k, tk in enumerate(t):
        y = lip.outputs()
        o = ctrl.step(float(tk), y["com"] + noise[k, :2], y["com_vel"] + noise[k, 2:])
        cp[k] = o.cp
        fifo.append(np.asarray(o.zmp_cmd, dtype=float).copy())
        lip.step(fifo.pop(0))
    return cp


@pytest.mark.parametrize(
    ("pp", "pert"),
    [
        (LipPlantParameters(zmp_lag=0.03), PlantPerturbation(control_delay=3)),
        (LipPlantParameters(), PlantPerturbation(com_noise_std=0.002, com_vel_noise_std=0.01,
                                                 noise_seed=5, control_delay=1)),
        (LipPlantParameters(com_height=0.86), PlantPerturbation()),  # model error
    ],
    ids=["delay3", "noise+delay1", "model_error"],
)
def test_perturbed_loop_matches_stepwise(pp: LipPlantParameters, pert: PlantPerturbation) -> None:
    plan = default_gait(n_steps=2)
    res = simulate_cp_perturbed(plan, ControlMode.CPT, plant=pp, perturbation=pert)
    ref = _stepwise(plan, ControlMode.CPT, pp, pert)
    # the same Functions evaluated as buffers vs generated C in one loop: round-off only
    # (measured <= 3e-15 m); 1e-12 m leaves room for other compilers
    assert np.max(np.abs(res.xy("cp") - ref)) < 1e-12
    nominal = simulate_cp(plan, ControlMode.CPT)
    assert np.max(np.abs(res.xy("cp") - nominal.xy("cp"))) > 1e-5  # the perturbation acts


def test_noise_is_seeded_and_zero_without_std() -> None:
    p = PlantPerturbation(com_noise_std=0.01, com_vel_noise_std=0.1, noise_seed=3)
    a, b = measurement_noise(100, p), measurement_noise(100, p)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, measurement_noise(100, PlantPerturbation(
        com_noise_std=0.01, com_vel_noise_std=0.1, noise_seed=4)))  # fmt: skip
    # sample stds near the given ones (4000 draws each: 3 % relative error is > 4 sigma)
    big = measurement_noise(4000, p)
    assert abs(big[:, :2].std() / 0.01 - 1) < 0.03 and abs(big[:, 2:].std() / 0.1 - 1) < 0.03
    assert not np.any(measurement_noise(10, PlantPerturbation(control_delay=2)))


@pytest.mark.parametrize(
    ("kw", "match"),
    [({"com_noise_std": -0.1}, "com_noise_std"), ({"control_delay": -1}, "control_delay"),
     ({"control_delay": 1.5}, "control_delay"), ({"noise_seed": 2**40}, "noise_seed"),
     ({"com_vel_noise_std": float("nan")}, "com_vel_noise_std")],
    ids=["neg_std", "neg_delay", "float_delay", "big_seed", "nan_std"],
)
def test_bad_perturbation_is_named(kw: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        PlantPerturbation(**kw)
