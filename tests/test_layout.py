"""The package layout: moved modules keep a deprecated alias for one release, and the biped's
analyses left the model package for :mod:`verification.biped`."""

from __future__ import annotations

import importlib
import sys

import pytest

pytestmark = pytest.mark.mujoco

ALIASES = [
    ("cpmodel.biped_ik", "cpmodel.biped.ik", "WholeBodyIK"),
    ("cpmodel.biped_zmp", "cpmodel.biped.zmp", "ZmpController"),
    ("cpmodel.render", "cpmodel.biped.render", "render_frames"),
    ("verification.biped_figures", "verification.biped.figures", "write_biped_figures"),
    ("verification.biped_bench", "verification.biped.bench", "run_biped_bench"),
]


@pytest.mark.parametrize(("old", "new", "name"), ALIASES, ids=[a[0] for a in ALIASES])
def test_deprecated_alias_warns_and_reexports(old: str, new: str, name: str) -> None:
    sys.modules.pop(old, None)  # a fresh import, so that the warning is emitted
    with pytest.warns(DeprecationWarning, match=new.rsplit(".", 1)[0]):
        module = importlib.import_module(old)
    assert getattr(module, name) is getattr(importlib.import_module(new), name)


@pytest.mark.parametrize(
    ("name", "home"),
    [("identify_zmp_lag", "verification.biped.identification"),
     ("landing_errors", "verification.biped.landing"),
     ("find_max_push", "verification.biped.push"),
     ("ZmpLagFit", "verification.biped.identification")],
)  # fmt: skip
def test_analyses_left_the_model(name: str, home: str) -> None:
    import cpmodel.biped

    with pytest.raises(AttributeError, match=home):
        getattr(cpmodel.biped, name)
    assert hasattr(importlib.import_module(home), name)


def test_mjcf_is_package_data_of_the_biped() -> None:
    from cpmodel.biped import biped_xml, load_biped_model

    assert "cpwalk_biped" in biped_xml()
    assert load_biped_model().nu == 12
