"""Dask is an optional extra with a one-line message when missing; progress is one rich bar."""

import sys

import pytest
from typer.testing import CliRunner

from fahv.cli import app
from fahv.config import ConfigError
from fahv.sim import montecarlo as mc
from fahv.sim.scenario import paper_scenario


def test_pyproject_dask_extra_and_no_tqdm():
    import tomllib
    from pathlib import Path

    meta = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    deps = meta["project"]["dependencies"]
    assert not [d for d in deps if d.startswith(("tqdm", "dask"))]
    extras = meta["project"]["optional-dependencies"]
    assert extras["dask"] == ["dask[distributed]>=2024.1"]
    assert any(d.startswith("dask[distributed]") for d in extras["test"])   # Dask tests in CI


def test_scheduler_without_dask_is_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)   # import fails as if missing
    with pytest.raises(ConfigError, match=r"fahv\[dask\]"):
        mc.check_scheduler("tcp://127.0.0.1:8786")
    res = CliRunner().invoke(app, ["montecarlo", "--runs", "2", "--duration", "12",
                                   "--scheduler", "tcp://127.0.0.1:8786"])
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert lines == [f"error: {mc.NO_DASK}"]


def test_progress_is_a_rich_bar(capsys):
    assert "tqdm" not in open(mc.__file__).read()
    res = mc.run_monte_carlo(2, batch_size=1, seed=1, scenario=paper_scenario(duration=12.0),
                             progress=True)
    err = capsys.readouterr().err
    assert "Monte Carlo:" in err and "2/2" in err
    assert len(res.to_dataframe()) == 2
