"""Tests of :mod:`fmu.build`: building, post-processing and validating the FMUs.

Two independent readers check every FMU: fmpy (``validate_fmu`` and
``read_model_description``, FMI 2.0 schema and structure rules) and the interface table of
:mod:`fmu.interface` (names, causalities, units, descriptions) the post-processing was generated
from. The validators themselves are shown to catch broken files.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu as fmpy_validate_fmu

from cpmodel.errors import CPWalkError, InvalidParameterError
from cpmodel.gait import default_gait
from fmu.build import (
    BUILDABLE_MODELS,
    FINAL_REST_TIME,
    FMUBuildError,
    build_fmu,
    build_fmus,
    default_experiment,
    model_description_problems,
    postprocess_model_description,
    validate_fmu,
)
from fmu.interface import UNITS, variables_of
from fmu.slaves import SLAVE_SCRIPTS

pytestmark = pytest.mark.fmu

BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@pytest.fixture(scope="session")
def fmus(fmu_dir: Path) -> dict[str, Path]:
    """All FMUs (the session's ``fmu_dir``, tests/conftest.py)."""
    return {m: fmu_dir / f"{m}.fmu" for m in BUILDABLE_MODELS}


def _xml(path: Path) -> bytes:
    with zipfile.ZipFile(path) as zf:
        return zf.read("modelDescription.xml")


def test_build_fmus_builds_every_model(fmus: dict[str, Path]) -> None:
    assert set(fmus) == {"CapturePointController", "PreviewController", "LipPlant",
                         "BipedPlant"}
    for model, path in fmus.items():
        assert path.name == f"{model}.fmu" and path.is_file()


@pytest.mark.parametrize("model", BUILDABLE_MODELS)
def test_fmpy_validation_is_clean(fmus: dict[str, Path], model: str) -> None:
    assert fmpy_validate_fmu(str(fmus[model])) == []
    # cpwalk's own checks (the same build would have raised FMUBuildError otherwise)
    assert validate_fmu(fmus[model], smoke_test=False) == []


@pytest.mark.parametrize("model", BUILDABLE_MODELS)
def test_model_names_and_capabilities(fmus: dict[str, Path], model: str) -> None:
    md = read_model_description(str(fmus[model]))
    assert md.fmiVersion == "2.0"
    assert md.modelName == model
    assert md.coSimulation.modelIdentifier == model
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    assert md.description and md.author == "cpwalk"


@pytest.mark.parametrize("model", BUILDABLE_MODELS)
def test_variables_follow_the_interface_table(fmus: dict[str, Path], model: str) -> None:
    md = read_model_description(str(fmus[model]))
    expected = variables_of(model)
    assert [v.name for v in md.modelVariables] == [var.name for var, _ in expected]
    units = {u.name: u for u in md.unitDefinitions}
    for v, (var, causality) in zip(md.modelVariables, expected, strict=True):
        assert v.causality == causality, v.name
        assert v.type == var.type, v.name
        assert v.description == var.description and v.description, v.name
        if causality == "parameter":
            assert v.variability == "fixed", v.name
        if v.type == "Real":
            # every Real carries its table unit, defined with the table's SI exponents
            assert v.unit == var.unit, v.name
            base = units[v.unit].baseUnit
            got = {k: getattr(base, k) for k in BASE_UNITS if getattr(base, k)}
            assert got == {k: e for k, e in UNITS[v.unit].items() if e}, v.unit
        else:
            assert v.variability == "discrete" or causality == "parameter", v.name
    # all unit definitions of the table are declared, dimensionless "1" included
    assert set(units) == set(UNITS)
    one = units["1"].baseUnit
    assert one is not None and all(getattr(one, k) == 0 for k in BASE_UNITS)


@pytest.mark.parametrize("model", BUILDABLE_MODELS)
def test_default_experiment_covers_walk_and_rest(fmus: dict[str, Path], model: str) -> None:
    md = read_model_description(str(fmus[model]))
    ex = md.defaultExperiment
    assert float(ex.startTime) == 0.0
    # the default plan (5 steps of 0.8 s + 0.8 s + 2.0 s double support = 6.8 s) + 1.2 s
    assert float(ex.stopTime) == pytest.approx(default_gait().duration + FINAL_REST_TIME,
                                               abs=1e-12)  # fmt: skip
    assert float(ex.stopTime) == pytest.approx(8.0, abs=1e-12)
    assert float(ex.stepSize) == 0.001
    assert default_experiment() == (0.0, 8.0, 0.001)


@pytest.mark.parametrize("model", BUILDABLE_MODELS)
def test_model_structure(fmus: dict[str, Path], model: str) -> None:
    md = read_model_description(str(fmus[model]))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    # outputs are computed when initialization ends ...
    assert all(v.initial == "calculated" and v.start is None for v in outputs)
    assert [u.variable for u in md.initialUnknowns] == outputs
    # ... and change only in doStep: no direct feed-through from the inputs
    assert all(u.dependencies == [] and u.dependenciesKind == [] for u in md.outputs)


@pytest.mark.parametrize("model", BUILDABLE_MODELS)
def test_archive_contents(fmus: dict[str, Path], model: str) -> None:
    with zipfile.ZipFile(fmus[model]) as zf:
        names = set(zf.namelist())
    assert f"resources/{SLAVE_SCRIPTS[model]}" in names
    assert f"binaries/linux64/{model}.so" in names  # the status shim
    assert f"binaries/linux64/{model}_pythonfmu.so" in names  # pythonfmu's library
    # cpmodel and fmu come from the host environment, they are not bundled
    assert not any(n.startswith(("resources/cpmodel", "resources/fmu/")) for n in names)
    # the other models' slave scripts are not in this FMU (unique module names)
    others = {s for m, s in SLAVE_SCRIPTS.items() if m != model}
    assert not any(f"resources/{s}" in names for s in others)


def test_model_description_problems_detects_defects(fmus: dict[str, Path]) -> None:
    model = "LipPlant"
    good = _xml(fmus[model])
    assert model_description_problems(good, model) == []
    broken = {
        'unit="m/s"': ("", "has no unit"),
        'description="robot mass"': ("", "'mass' has no description"),
        'stopTime="8.0"': ('stopTime="1.0"', "stopTime"),
        'modelName="LipPlant"': ('modelName="Other"', "modelName"),
        '<BaseUnit kg="1" />': ('<BaseUnit m="1" />', "unit 'kg'"),
    }
    for old, (new, message) in broken.items():
        text = good.decode()
        assert old in text, old
        problems = model_description_problems(text.replace(old, new, 1).encode(), model)
        assert any(message in p for p in problems), (old, problems)


def test_postprocessing_is_idempotent(fmus: dict[str, Path]) -> None:
    for model, path in fmus.items():
        xml = _xml(path)
        again = postprocess_model_description(xml, model)
        # second pass changes nothing but the generationTool suffix
        assert again.replace(b" + cpwalk fmu.build + cpwalk fmu.build", b" + cpwalk fmu.build") \
            == xml  # fmt: skip


def test_validate_fmu_reports_fmpy_problems(fmus: dict[str, Path], tmp_path: Path) -> None:
    """An FMU whose unit definitions were dropped is rejected with fmpy's message."""
    src = fmus["LipPlant"]
    bad = tmp_path / "LipPlant.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(bad, "w") as zout:
        for name in zin.namelist():
            data = zin.read(name)
            if name == "modelDescription.xml":
                text = data.decode()
                start, end = text.index("<UnitDefinitions>"), text.index("</UnitDefinitions>")
                data = (text[:start] + text[end + len("</UnitDefinitions>"):]).encode()
            zout.writestr(name, data)
    problems = validate_fmu(bad, smoke_test=False)
    assert any(p.startswith("fmpy: ") and 'unit "m"' in p for p in problems), problems
    err = FMUBuildError("LipPlant", problems)
    assert isinstance(err, CPWalkError) and isinstance(err, RuntimeError)
    assert err.problems == problems and "LipPlant" in str(err)


@pytest.mark.parametrize("model", ["Nope", "bipedplant"])
def test_build_rejects_unknown_models(model: str, tmp_path: Path) -> None:
    with pytest.raises(InvalidParameterError, match="`model` must be one of"):
        build_fmu(model, tmp_path)
    with pytest.raises(InvalidParameterError, match="`model`"):
        build_fmus(tmp_path, [model])


def test_build_without_status_shim(tmp_path: Path) -> None:
    """pythonfmu's own binary: the smoke test then expects fmi2OK + the logged error."""
    import pythonfmu

    path = build_fmu("LipPlant", tmp_path, status_shim=False)
    lib = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        assert zf.read("binaries/linux64/LipPlant.so") == lib.read_bytes()
    assert "binaries/linux64/LipPlant_pythonfmu.so" not in names
    assert validate_fmu(path, status_shim=False) == []
