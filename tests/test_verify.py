"""Tests of the ``cpwalk verify`` logic: claims can pass and fail, the quick run writes a
complete, strict-JSON report whose claims all pass."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from verification import verify as verify_mod
from verification.claims import VerificationClaim, VerifyResult, json_safe
from verification.verify import main, run_verify

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _strict_json(text: str) -> object:
    def no_constant(name: str) -> object:
        raise ValueError(f"non-strict JSON constant {name}")

    return json.loads(text, parse_constant=no_constant)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, VerifyResult]:
    out = tmp_path_factory.mktemp("verify_quick")
    return out, run_verify(out, quick=True)


def test_quick_run_passes_and_writes_files(quick_run: tuple[Path, VerifyResult]) -> None:
    out, result = quick_run
    failed = [(c.claim_id, c.max_error, c.tolerance) for c in result.failed]
    assert result.passed, failed
    assert len(result.claims) >= 30
    for name in ("report.md", "report.json", "fig11_eigenvalues.png", "fig12_dTcrit.png",
                 "fig_discrete_limits.png"):
        assert (out / name).is_file(), name
    for fig in result.figures:
        data = Path(fig).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000


def test_report_json_is_strict_and_complete(quick_run: tuple[Path, VerifyResult]) -> None:
    out, result = quick_run
    data = _strict_json((out / "report.json").read_text())
    assert isinstance(data, dict)
    assert data["passed"] is True and data["n_failed"] == 0
    ids = [c["claim_id"] for c in data["claims"]]
    assert ids == [c.claim_id for c in result.claims]
    assert len(set(ids)) == len(ids)  # ids are unique
    for c in data["claims"]:
        assert set(c) >= {"claim_id", "reference", "description", "analytic", "computed",
                          "tolerance", "passed", "detail"}
    # every paper equation of Sec. IV and both figures are covered
    refs = " ".join(c["reference"] for c in data["claims"])
    for eq in ("15", "20", "23", "26", "27", "28", "29", "30", "31", "Fig. 11", "Fig. 12"):
        assert eq in refs, eq
    # inf margins are encoded as strings
    assert data["benchmark"]["margins"]["gain_margin_upper"] == "inf"


def test_report_md_has_table_and_label_note(quick_run: tuple[Path, VerifyResult]) -> None:
    out, result = quick_run
    md = (out / "report.md").read_text()
    assert "| id | reference |" in md
    assert md.count("✅") == len(result.claims)
    assert "swap the labels" in md
    assert "eq30_31.labels" in md


def test_key_numbers_in_quick_run(quick_run: tuple[Path, VerifyResult]) -> None:
    _, result = quick_run
    by_id = {c.claim_id: c for c in result.claims}
    # Fig. 11: dT_crit = (2/w) ln((1+wT)/(1-wT)) at w = 3.1421, T = 0.05
    ref = 2.0 / 3.1421 * math.log((1 + 3.1421 * 0.05) / (1 - 3.1421 * 0.05))
    assert float(by_id["fig11.dT_crit_eq28"].computed) == pytest.approx(ref, rel=1e-9)
    assert float(by_id["fig11.dT_crit_read"].computed) == pytest.approx(0.2017, abs=1e-4)


def test_wrong_analytic_value_makes_claim_fail() -> None:
    good = VerificationClaim.from_values("x", "eq. 0", "d", [1.0, 2.0], [1.0, 2.0 + 1e-12], 1e-9)
    assert good.passed and good.max_error == pytest.approx(1e-12, rel=1e-3)
    bad = VerificationClaim.from_values("x", "eq. 0", "d", [1.0, 2.1], [1.0, 2.0], 1e-9)
    assert not bad.passed and bad.max_error == pytest.approx(0.1)
    rel = VerificationClaim.from_values("x", "eq. 0", "d", [100.0], [100.001], 0.0, rtol=1e-4)
    assert rel.passed
    rel_bad = VerificationClaim.from_values("x", "eq. 0", "d", [100.0], [100.1], 0.0, rtol=1e-4)
    assert not rel_bad.passed


def test_claim_handles_complex_bool_nan_and_shape() -> None:
    c = VerificationClaim.from_values("c", "r", "d", [1 + 2j], [1 + 2.5j], 0.4)
    assert not c.passed and c.max_error == pytest.approx(0.5)
    b = VerificationClaim.from_values("b", "r", "d", [True, False], [True, True], 0.0)
    assert not b.passed
    n = VerificationClaim.from_values("n", "r", "d", [1.0], [math.nan], 1.0)
    assert not n.passed and math.isinf(n.max_error)
    s = VerificationClaim.from_values("s", "r", "d", [1.0, 2.0], [1.0], 1.0)
    assert not s.passed and "shape mismatch" in s.detail
    with pytest.raises(ValueError, match="tolerances"):
        VerificationClaim.from_values("t", "r", "d", 1.0, 1.0, -1.0)
    text = json.dumps([x.to_dict() for x in (c, b, n, s)], allow_nan=False)
    assert '"max_error": "inf"' in text
    assert '"re": 1.0' in text


def test_verify_result_passed_and_failed() -> None:
    ok = VerificationClaim.from_values("ok", "r", "d", 1.0, 1.0, 0.0)
    ko = VerificationClaim.from_values("ko", "r", "d", 1.0, 2.0, 0.0)
    assert VerifyResult((ok,)).passed
    r = VerifyResult((ok, ko))
    assert not r.passed and [c.claim_id for c in r.failed] == ["ko"]
    assert not VerifyResult(()).passed  # nothing verified is not a pass
    assert _strict_json(json.dumps(r.to_dict(), allow_nan=False))


def test_json_safe() -> None:
    out = json_safe({"a": np.array([1.0, np.inf, -np.inf, np.nan]), "b": np.complex128(1j),
                     "c": (np.int64(3), np.bool_(True)), "d": None})
    assert out == {"a": [1.0, "inf", "-inf", "nan"], "b": {"re": 0.0, "im": 1.0},
                   "c": [3, True], "d": None}


def test_main_exit_status(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                          capsys: pytest.CaptureFixture[str]) -> None:
    failing = VerificationClaim.from_values("deliberate", "test", "wrong on purpose",
                                            1.0, 2.0, 0.0)

    def fake_build_claims(out_dir: Path, *, quick: bool = False, grid: object = None):
        return [failing], [], verify_mod.VerifyGrid.default(True)

    monkeypatch.setattr(verify_mod, "build_claims", fake_build_claims)
    assert main(["--out", str(tmp_path / "bad"), "--quick"]) == 1
    printed = capsys.readouterr().out
    assert "FAIL deliberate" in printed
    data = _strict_json((tmp_path / "bad" / "report.json").read_text())
    assert isinstance(data, dict) and data["passed"] is False
    assert data["failed"] == ["deliberate"]
