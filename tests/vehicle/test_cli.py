"""``fahv trim``: tables, JSON, provenance line, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import math
import re

import pytest
import typer
from typer.testing import CliRunner

from fahv.cli import EXIT_USER_ERROR, app, main
from fahv.vehicle.report import label_poles, provenance_line, trim_report

runner = CliRunner()


def _flat(text: str) -> str:
    """Collapse whitespace (rich wraps long lines at the terminal width)."""
    return " ".join(text.split())


def _assert_one_line_error(result, pattern):
    assert result.exit_code == EXIT_USER_ERROR == 2, result.output
    assert "Traceback" not in result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, result.stderr
    assert re.search(pattern, lines[0]), lines[0]


def test_app_shape():
    assert isinstance(app, typer.Typer)
    assert callable(main)


def test_default_trim_table():
    result = runner.invoke(app, ["trim"])
    assert result.exit_code == 0, result.output
    out = _flat(result.stdout)
    for text in ("0.0219000", "1.2548 deg", "0.235621", "0.140465", "8.0480 deg", "-0.140465",
                 "0.594", "-0.0976", "-0.0335", "uncertainty case: nominal"):
        assert text in out, text
    for label in ("short period", "bending 1", "bending 2", "bending 3", "phugoid", "altitude"):
        assert label in out, label
    assert "+4.9081" in out and "-5.1283" in out
    assert "canard and flexible-coupling coefficients are substitutes" in out


def test_json_output(tmp_path):
    path = tmp_path / "trim.json"
    result = runner.invoke(app, ["trim", "--V", "7846.4", "--h", "85000", "--json", str(path)])
    assert result.exit_code == 0, result.output
    data = json.loads(path.read_text())
    assert data["trim"]["alpha"] == pytest.approx(0.0219, abs=5e-8)
    assert data["trim"]["delta_e_deg"] == pytest.approx(math.degrees(0.140465), abs=1e-4)
    assert len(data["poles"]) == 11
    assert {p["label"] for p in data["poles"]} == {"short period", "altitude", "phugoid",
                                                    "bending 1", "bending 2", "bending 3"}
    assert max(p["real"] for p in data["poles"]) == pytest.approx(4.908, rel=0.01)
    assert data["uncertainty"]["case"] == "nominal"
    assert "substitutes" in data["parameter_set"]["statement"]
    assert "SUBSTITUTE" in data["parameter_set"]["provenance"]["canard"]


def test_uncertainty_case_random30(tmp_path):
    path = tmp_path / "r.json"
    args = ["trim", "--uncertainty", "random30", "--seed", "3", "--json", str(path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "random30 (seed 3)" in _flat(result.stdout)
    assert "net direct lift" in _flat(result.stdout)
    data = json.loads(path.read_text())
    assert data["uncertainty"]["seed"] == 3
    assert data["uncertainty"]["net_direct_lift_CL_de_plus_k_ec_CL_dc"] != 0.0
    again = tmp_path / "r2.json"
    runner.invoke(app, args[:-1] + [str(again)])
    assert json.loads(again.read_text()) == data          # seeded: identical


def test_plus30_differs_from_nominal():
    nominal = trim_report(uncertainty="nominal")
    plus = trim_report(uncertainty="plus30")
    assert plus.trim.alpha != nominal.trim.alpha
    assert plus.params.k_ec == nominal.params.k_ec


def test_user_parameter_file(tmp_path, toml_text):
    text = re.sub(r"^m = .*$", "m = 160.0", toml_text, flags=re.M)
    text = re.sub(r"(?s)\[provenance\].*?(?=\n\[vehicle\])", "", text)   # no provenance table
    path = tmp_path / "mine.toml"
    path.write_text(text)
    result = runner.invoke(app, ["trim", "--params", str(path)])
    assert result.exit_code == 0, result.output
    out = _flat(result.stdout)
    assert "0.0219000" not in out                          # heavier vehicle, other trim
    assert "no provenance given in the file" in out


def test_envelope_warning():
    result = runner.invoke(app, ["trim", "--V", "11000", "--h", "135000"])
    assert result.exit_code == 0
    assert "outside the envelope of the curve fit: phi = 1.21367 above 1.2" in _flat(result.stdout)


# ---------------------------------------------------------------------------------------------
# errors: one line, exit code 2, no traceback


def test_unknown_uncertainty_case():
    _assert_one_line_error(runner.invoke(app, ["trim", "--uncertainty", "plus50"]),
                           r"^error: unknown uncertainty case 'plus50'; allowed:")


def test_random30_without_seed():
    _assert_one_line_error(runner.invoke(app, ["trim", "--uncertainty", "random30"]),
                           r"^error: uncertainty case 'random30' needs an explicit integer seed")


def test_missing_parameter_file(tmp_path):
    _assert_one_line_error(runner.invoke(app, ["trim", "--params", str(tmp_path / "no.toml")]),
                           r"^error: parameter file not found: ")


def test_bad_parameter_file(tmp_path, toml_text):
    path = tmp_path / "bad.toml"
    path.write_text(re.sub(r"^m = .*$", "m = -1.0", toml_text, flags=re.M))
    _assert_one_line_error(runner.invoke(app, ["trim", "--params", str(path)]),
                           r"^error: .*bad\.toml: key 'vehicle\.m' must be > 0 \(physical\)")


def test_trim_failure():
    _assert_one_line_error(runner.invoke(app, ["trim", "--V", "3000", "--h", "200000"]),
                           r"^error: no trim found at V = 3000\.0 ft/s, h = 200000\.0 ft")


def test_unwritable_json(tmp_path):
    target = tmp_path / "missing_dir" / "t.json"
    _assert_one_line_error(runner.invoke(app, ["trim", "--json", str(target)]),
                           r"^error: cannot write .*t\.json")


# ---------------------------------------------------------------------------------------------
# the report helpers


def test_pole_labels(params):
    labels = label_poles([4.9, 0.0, -0.4 + 21.3j, -1.1 - 53.9j, -2.2 + 109j, 0.0392j, 1 + 1j],
                         params)
    assert labels == ["short period", "altitude", "bending 1", "bending 2", "bending 3",
                      "phugoid", "other"]


def test_provenance_line(params):
    assert "substitutes" in provenance_line(params)
    assert "public curve-fit" in provenance_line(params)
