"""The simulate, reproduce and montecarlo commands (short versions)."""

import json

from typer.testing import CliRunner

from fahv.cli import app

runner = CliRunner()


def test_simulate_prints_measures_and_saves(tmp_path):
    res = runner.invoke(app, ["simulate", "--duration", "12", "--uncertainty", "plus30",
                              "--out", str(tmp_path), "--format", "csv", "--format", "mat"])
    assert res.exit_code == 0, res.output
    assert "max_abs_e_h" in res.output and "completed" in res.output
    assert (tmp_path / "run.csv").exists() and (tmp_path / "run.mat").exists()
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["config"]["scenario"]["uncertainty"] == "plus30"


def test_simulate_stopped_run_exits_1_with_diagnostic():
    res = runner.invoke(app, ["simulate", "--controller", "paper", "--duration", "12"])
    assert res.exit_code == 1
    assert "run stopped: left the envelope at t =" in res.output


def test_simulate_bad_input_one_line_error():
    res = runner.invoke(app, ["simulate", "--uncertainty", "plus40"])
    assert res.exit_code == 2
    assert "error: --uncertainty: key 'uncertainty' = 'plus40'; allowed" in res.output
    res = runner.invoke(app, ["simulate", "--controller", "nosuch"])
    assert res.exit_code == 2 and "neither a preset" in res.output
    res = runner.invoke(app, ["simulate", "--duration", "5", "--format", "xlsx"])
    assert res.exit_code == 2 and "unknown result format" in res.output


def test_reproduce_short(tmp_path):
    res = runner.invoke(app, ["reproduce", "--out", str(tmp_path), "--duration", "12"])
    assert res.exit_code == 0, res.output
    for name in ("fig3.png", "fig3.pdf", "fig4.png", "fig4.pdf", "fig3_paper.png",
                 "metrics.csv", "metrics.md", "report.md", "summary.json"):
        assert (tmp_path / name).exists(), name
    report = (tmp_path / "report.md").read_text()
    assert "SUBSTITUTES" in report
    assert "paper / nominal" in report and "when: left the envelope at t =" in report
    assert "why (evidence): at t = 0 the fuzzy terms were" in report
    assert len((tmp_path / "metrics.csv").read_text().splitlines()) == 1 + 12
    _check_metrics_table(tmp_path)
    assert "Comparison with the baseline" in report


def test_montecarlo_short(tmp_path):
    args = ["montecarlo", "--runs", "3", "--seed", "2", "--out", str(tmp_path), "--duration",
            "12", "--batch-size", "2", "--offset", "V=10"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "success rate" in res.output
    for name in ("runs.parquet", "runs.csv", "summary.json", "summary.md", "error_envelope.png",
                 "histograms.png", "worst_run_tracking.png"):
        assert (tmp_path / name).exists(), name
    res = runner.invoke(app, ["montecarlo", "--runs", "2", "--offset", "V:10", "--out",
                              str(tmp_path / "x")])
    assert res.exit_code == 2 and "must be NAME=VALUE" in res.output


def _check_metrics_table(folder):
    """metrics.csv is a data table: snake_case columns, numbers, ranges as min/max columns, units
    in metrics_units.csv, values equal to the runs' own measures."""
    import re

    import pandas as pd

    df = pd.read_csv(folder / "metrics.csv")
    assert all(re.fullmatch(r"[a-z][a-z0-9_]*", c, flags=re.I) and " " not in c
               for c in df.columns)
    assert {"phi_min", "phi_max", "q_min", "q_max", "delta_e_min"} <= set(df.columns)
    assert not any("range" in c for c in df.columns)
    for c in ("phi_min", "phi_max", "q_max", "max_abs_e_h_settled", "requirements_met"):
        assert pd.api.types.is_numeric_dtype(df[c]), c
    assert (df["phi_min"] <= df["phi_max"]).all()
    units = pd.read_csv(folder / "metrics_units.csv", keep_default_na=False)
    assert list(units["column"]) == list(df.columns)
    u = dict(zip(units["column"], units["unit"]))
    assert u["q_min"] == "rad/s" and u["max_abs_e_h"] == "ft" and u["phi_max"] == "1"
    assert u["time_at_limit_settled"] == "s" and u["preset"] == ""
    row = df[(df["preset"] == "default") & (df["case"] == "nominal")].iloc[0]
    run = json.loads((folder / "runs" / "default_nominal.json").read_text())
    assert row["q_min"] == run["metrics"]["q_min"]
    assert row["max_abs_e_h_settled"] == run["metrics"]["max_abs_e_h_settled"]
