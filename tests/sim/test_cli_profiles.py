"""--profile on simulate, reproduce and montecarlo, and the realism study (short versions)."""

import json

from typer.testing import CliRunner

from fahv.cli import app

runner = CliRunner()


def test_simulate_with_the_realistic_profile_names_it(tmp_path):
    res = runner.invoke(app, ["simulate", "--duration", "12", "--profile", "realistic",
                              "--controller", "nominal-backstepping", "--out", str(tmp_path)])
    assert res.exit_code in (0, 1), res.output
    assert "profile realistic" in res.output
    assert "no_sustained_oscillation" in res.output          # the requirement table, by name
    cfg = json.loads((tmp_path / "run.json").read_text())["config"]
    assert cfg["profile"]["name"] == "realistic"
    assert cfg["profile"]["flight_computer"]["rate"] == 100.0


def test_profile_from_a_file_and_a_bad_profile(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text('name = "mine"\n[sensors.V]\nsigma = 0.01\n')
    res = runner.invoke(app, ["simulate", "--duration", "12", "--profile", str(p)])
    assert res.exit_code == 0, res.output
    assert "profile mine" in res.output
    res = runner.invoke(app, ["simulate", "--duration", "12", "--profile", "bogus"])
    assert res.exit_code == 2
    assert "bogus" in res.output and "realistic" in res.output


def test_reproduce_and_montecarlo_take_a_profile(tmp_path):
    res = runner.invoke(app, ["reproduce", "--out", str(tmp_path / "rep"), "--duration", "12",
                              "--preset", "nominal-backstepping", "--profile", "realistic"])
    assert res.exit_code == 0, res.output
    report = (tmp_path / "rep" / "report.md").read_text()
    assert "Realism profile `realistic`" in report
    res = runner.invoke(app, ["montecarlo", "--runs", "2", "--duration", "12", "--batch-size",
                              "2", "--out", str(tmp_path / "mc"), "--profile", "realistic",
                              "--no-worst"])
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "mc" / "summary.json").read_text())
    assert summary["profile"] == "realistic"


def test_realism_study_short(tmp_path):
    res = runner.invoke(app, ["realism", "--out", str(tmp_path), "--duration", "12",
                              "--preset", "nominal-backstepping"])
    assert res.exit_code == 0, res.output
    table = (tmp_path / "realism.md").read_text()
    for element in ("altitude noise", "sampled 50 Hz", "actuators", "gust", "realistic"):
        assert f"| {element} |" in table
    rows = (tmp_path / "realism.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 8 * 3


def test_montecarlo_and_realism_take_a_block_preset(tmp_path):
    """The presets of other controller blocks (here ``robust``) work by name where a preset goes;
    an unknown name lists them all."""
    res = runner.invoke(app, ["montecarlo", "--controller", "robust", "--runs", "1",
                              "--duration", "12", "--out", str(tmp_path / "mc")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "mc" / "runs.csv").exists()
    assert json.loads((tmp_path / "mc" / "study.json").read_text())  # the study record
    res = runner.invoke(app, ["realism", "--preset", "robust", "--preset", "nope",
                              "--out", str(tmp_path / "rl")])
    assert res.exit_code == 2
    assert "'nope'" in res.output and "'robust'" in res.output and "'lqr-scheduled'" in res.output
