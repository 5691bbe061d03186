"""The generated reference docs are up to date with the code, and the README's commands are
the ones CI runs."""

from __future__ import annotations

from pathlib import Path

from verification.docs import api_markdown, fmu_interface_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_api_doc_is_current() -> None:
    # regenerate with `python -m verification.docs` after changing a public API
    assert (ROOT / "docs" / "api.md").read_text() == api_markdown()


def test_fmu_interface_doc_is_current() -> None:
    assert (ROOT / "docs" / "fmu_interface.md").read_text() == fmu_interface_markdown()


def test_ci_runs_the_readme_test_command() -> None:
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    blocks = [b.split("```", 1)[0].strip() for b in readme.split("```bash")[1:]]
    test_cmd = next(b for b in blocks if "pytest" in b)
    assert test_cmd in ci.splitlines()


def test_readme_images_exist() -> None:
    readme = (ROOT / "README.md").read_text()
    images = [part.split(")", 1)[0] for part in readme.split("](")[1:] if ".png" in
              part.split(")", 1)[0]]  # fmt: skip
    assert images, "the README shows result pictures"
    for rel in images:
        assert (ROOT / rel).is_file(), rel


def test_readme_has_the_exact_compile_line_of_every_native_fmu() -> None:
    from fmu.native_build import NATIVE_MODELS, compile_command

    readme = (ROOT / "README.md").read_text()
    for model in NATIVE_MODELS:
        for version in (2, 3):
            assert compile_command(model, fmi_version=version) in readme.splitlines(), model


def test_readme_has_the_exact_win64_line_of_every_native_fmu() -> None:
    from fmu.native_build import LIBC_MODELS, win64_compile_command

    readme = (ROOT / "README.md").read_text()
    for model in LIBC_MODELS:  # the BipedPlant has no Windows binary (links MuJoCo)
        assert win64_compile_command(model) in readme.splitlines(), model


def test_readme_states_the_controller_state_size() -> None:
    # the README gives the size of the CP controller's state twice; both follow the code
    import re

    from cpmodel.cp_system import STATE_SIZE

    readme = (ROOT / "README.md").read_text().replace("\n", " ")
    sizes = [int(n) for n in re.findall(r"(\d+)[- ]number state", readme)]
    sizes += [int(n) for n in re.findall(r"`STATE_SIZE` = (\d+) numbers", readme)]
    assert len(sizes) == 2 and set(sizes) == {STATE_SIZE}, sizes
