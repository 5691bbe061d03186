"""Push-recovery maps (verification.push_map, ``cpwalk push-map``) on the LIP."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from cpmodel.cp_control import ControlMode
from cpmodel.errors import InvalidParameterError
from cpmodel.gait import default_gait
from verification.capturability import simulated_push_boundary
from verification.cli import main
from verification.push_map import (
    PushMapCase,
    PushMapSettings,
    adjusted_plan,
    push_map,
    push_map_cases,
    write_push_map,
)

SETTINGS = PushMapSettings(n_grid=4, tolerance=25.0, high=(("lip", 400.0), ("biped", 400.0),
                                                           ("biped-torque", 400.0)))


def test_map_through_a_pluggable_map_and_equal_to_the_direct_search(tmp_path: Path) -> None:
    cases = push_map_cases(("lip",), ("cpt",), (0,), angles=(0.0, 90.0), onsets=(0.5,))
    seen: list[PushMapCase] = []

    def engine(func, items):  # type: ignore[no-untyped-def]  # a campaign engine's map
        out = []
        for c in reversed(items):  # evaluate out of order, return in order
            seen.append(c)
            out.append(func(c))
        return out[::-1]

    pm = push_map(cases, SETTINGS, map_fn=engine)
    assert seen == cases[::-1]
    assert [p.case for p in pm.points] == cases
    # the same search run directly (second computation): forward push at mid step 2
    plan = default_gait()
    ph = plan.phases[2]
    t0 = ph.t_start + 0.5 * ph.duration
    for p, direction in zip(pm.points, [(1.0, 0.0), (0.0, 1.0)], strict=True):
        assert p.t_start == pytest.approx(t0, abs=1e-12)
        b = simulated_push_boundary(plan, ControlMode.CPT, direction, t0, high=400.0, n_grid=4,
                                    tolerance=25.0)  # fmt: skip
        assert (p.force, p.failed) == (b.survived, b.failed)
        assert p.failed is not None and p.failed - p.force <= 25.0
        assert p.impulse == pytest.approx(0.1 * p.force, rel=1e-12)
    # sideways (towards the swing foot) is weaker than forward on the LIP: measured 100 N
    # against 125 N with this coarse grid (grid step 100 N, bisection to 25 N)
    assert pm.points[1].force < pm.points[0].force
    md = write_push_map(pm, tmp_path, figures=True)
    text = md.read_text()
    assert f"weakest {pm.points[1].force:.0f} N" in text and "90°" in text
    assert (tmp_path / "push_map_polar.png").stat().st_size > 0
    data = json.loads((tmp_path / "push_map.json").read_text())
    assert len(data["points"]) == 2


def test_map_on_dask_workers_equals_the_map_in_process() -> None:
    """The cases through two Dask workers (verification.campaign.dask_map, what
    ``cpwalk push-map`` runs) give the points of the builtin map, in case order."""
    from functools import partial

    from verification.campaign.dask_map import dask_map

    cases = push_map_cases(("lip",), ("cps",), (0,), angles=(0.0, 180.0, 270.0), onsets=(0.5,))
    here = push_map(cases, SETTINGS)
    there = push_map(cases, SETTINGS, map_fn=partial(dask_map, workers=2))
    assert [replace(p, wall_time=0.0) for p in there.points] == [
        replace(p, wall_time=0.0) for p in here.points]  # every field but the wall time
    assert [p.case for p in there.points] == cases


def test_dask_map_keeps_the_order_and_raises_a_jobs_error() -> None:
    from verification.campaign.dask_map import dask_map

    assert dask_map(abs, [-3, 2, -1], workers=2) == [3, 2, 1]
    assert dask_map(abs, [-3], workers=1) == [3]  # in this process
    assert dask_map(abs, []) == []
    with pytest.raises(TypeError):
        dask_map(abs, [1, "x"], workers=2)
    with pytest.raises(InvalidParameterError, match="workers"):
        dask_map(abs, [1], workers=0)


def test_report_sentence_follows_the_numbers(tmp_path: Path) -> None:
    # a map whose limits are swapped reports the other direction as the weakest
    cases = push_map_cases(("lip",), ("cpt",), (0,), angles=(0.0, 90.0), onsets=(0.5,))
    pm = push_map(cases, SETTINGS)
    swapped = replace(pm, points=(replace(pm.points[0], force=pm.points[1].force - 10.0),
                                  pm.points[1]))  # fmt: skip
    text = write_push_map(swapped, tmp_path, figures=False).read_text()
    assert "weakest" in text and "at 0°" in text.split("weakest")[1].split(";")[0]


def test_bad_cases() -> None:
    with pytest.raises(InvalidParameterError, match="plant"):
        PushMapCase("moon", "cpt", 0, 0.0, 0.5)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="onset"):
        PushMapCase("lip", "cpt", 0, 0.0, 1.0)
    with pytest.raises(InvalidParameterError, match="step_adjustment"):
        adjusted_plan(default_gait(), 3)
    with pytest.raises(InvalidParameterError, match="tolerance"):
        PushMapSettings(tolerance=0.0)
    with pytest.raises(InvalidParameterError, match="upper force for 'biped-torque'"):
        PushMapSettings(high=(("lip", 400.0),)).high_for("biped-torque")


def test_cli_refuses_bad_arguments_before_running(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["push-map", "--onsets", "1.5", "--quiet"]) == 2
    assert "onset" in capsys.readouterr().err
    assert main(["push-map", "--adjustment", "7", "--quiet"]) == 2
    assert "step_adjustment" in capsys.readouterr().err


@pytest.mark.parametrize(("plant", "torque"), [("biped", False), ("biped-torque", True)])
def test_biped_plants_run_with_their_whole_body_layer(
    monkeypatch: pytest.MonkeyPatch, plant: str, torque: bool
) -> None:
    """``biped`` is the position-controlled plant, ``biped-torque`` the one with torque
    control; both walk the biped's gait (its adjuster settings) with the case's adjustment.
    The survival rule is replaced by a stub that records what it is given and survives
    below 100 N, so the search's bracket is checked as well."""
    import verification.push_map as pmod
    from cpmodel.biped import BIPED_ADJUST_PARAMETERS

    seen = []

    def survives(plan, controller, force, direction, t0, duration, *, params):  # type: ignore[no-untyped-def]
        seen.append((plan, controller, params))
        return force < 100.0

    monkeypatch.setattr(pmod, "biped_push_survives", survives)
    p = pmod.evaluate_push_case(PushMapCase(plant, "cps", 2, 0.0, 0.5), SETTINGS)  # type: ignore[arg-type]
    assert p.force < 100.0 <= p.failed  # type: ignore[operator]
    for plan, controller, params in seen:
        assert controller == "cps" and params.torque_control is torque
        assert plan.params.step_adjustment == "timing"
        assert plan.params.adjust_zmp_margin == BIPED_ADJUST_PARAMETERS["adjust_zmp_margin"]
