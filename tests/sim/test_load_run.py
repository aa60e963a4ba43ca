"""``fahv.load_run`` and ``fahv simulate --from``: a saved run re-run bit for bit from run.json."""

import json
import shutil
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import fahv
from fahv.cli import app
from fahv.config import ConfigError
from fahv.sim import paper_scenario, simulate
from fahv.sim.results import environment_versions
from fahv.sim.run import RunRecordWarning, load_run
from fahv.vehicle import default_parameters

SHORT = dict(duration=1.0, settle_time=0.5)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A short run with a changed vehicle, a trim start, an offset and random30 truth."""
    out = tmp_path_factory.mktemp("saved")
    p = default_parameters()
    vehicle = p.replace(m=1.05 * p["m"])
    sc = paper_scenario(uncertainty="random30", seed=7, initial_state="trim", **SHORT)
    r = simulate(vehicle, "default", sc, initial_offset={"q": 1e-3}, record_weights=True)
    r.save(out, formats=("parquet", "csv", "mat"))
    return out, r


def _bitwise_equal(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all((a.view(np.int64) == b.view(np.int64))
                                              | (np.isnan(a) & np.isnan(b))))


def test_load_run_reruns_every_saved_signal_bitwise(saved):
    out, r = saved
    s = fahv.load_run(out / "run.json")
    r2 = s.rerun()
    df = s.time_histories()
    assert len(df.columns) == len(r.columns) + 1        # t and every signal, weights included
    new = r2.to_dataframe().reset_index()
    for c in df.columns:
        assert _bitwise_equal(df[c], new[c]), c
    assert s.differences(r2) == []
    for k, v in r.metrics.items():
        if k != "wall_time":
            assert r2.metrics[k] == v or (v != v and r2.metrics[k] != r2.metrics[k]), k
    # the record's inputs came back: the changed mass, the random30 truth, the offset
    assert s.vehicle["m"] == 1.05 * default_parameters()["m"]
    assert s.truth.as_dict() == r.config["truth"]["values"]
    assert s.initial_offset == {"q": 1e-3}


@pytest.mark.parametrize("keep", ["run.mat", "run.csv"])
def test_every_format_compares_bitwise(saved, tmp_path, keep):
    out, _ = saved
    shutil.copy(out / "run.json", tmp_path)
    shutil.copy(out / keep, tmp_path)
    s = load_run(tmp_path)
    assert s.time_histories() is not None
    assert s.differences(s.rerun()) == []


def test_a_changed_run_is_reported(saved, tmp_path):
    out, _ = saved
    shutil.copy(out / "run.json", tmp_path)
    shutil.copy(out / "run.parquet", tmp_path)
    s = load_run(tmp_path)
    other = simulate(s.vehicle, s.controller, s.scenario.replace(seed=8),
                     initial_offset={"q": 1e-3}, record_weights=True)
    diffs = s.differences(other)
    assert diffs and any(d.startswith("signal ") for d in diffs)


def test_parameter_hash_mismatch_is_an_error(saved, tmp_path):
    out, _ = saved
    rec = json.loads((out / "run.json").read_text())
    rec["config"]["vehicle"]["values"]["m"] *= 1.0 + 1e-12
    (tmp_path / "run.json").write_text(json.dumps(rec))
    with pytest.raises(ConfigError, match="vehicle_values_sha256"):
        load_run(tmp_path / "run.json")
    rec = json.loads((out / "run.json").read_text())
    rec["config"]["truth"]["values"]["CL_a"] *= 1.01
    (tmp_path / "run.json").write_text(json.dumps(rec))
    with pytest.raises(ConfigError, match="truth"):
        load_run(tmp_path / "run.json")


def test_version_difference_warns_and_strict_refuses(saved, tmp_path):
    out, _ = saved
    rec = json.loads((out / "run.json").read_text())
    rec["versions"]["numba"] = "0.1.0"
    (tmp_path / "run.json").write_text(json.dumps(rec))
    with pytest.warns(RunRecordWarning, match=r"numba 0\.1\.0 -> "):
        load_run(tmp_path / "run.json")
    with pytest.raises(ConfigError, match="other versions"):
        load_run(tmp_path / "run.json", strict=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_run(out / "run.json")       # same environment: no warning
    assert json.loads((out / "run.json").read_text())["versions"] == environment_versions()


def test_not_a_record_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_run(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text('{"a": 1}')
    with pytest.raises(ConfigError, match="not a run record"):
        load_run(tmp_path / "x.json")


def test_cli_from_reruns_and_says_bit_identical(saved, tmp_path):
    out, _ = saved
    res = CliRunner().invoke(app, ["simulate", "--from", str(out / "run.json"),
                                   "--out", str(tmp_path), "--format", "csv"])
    assert res.exit_code == 0, res.output
    assert "bit-identical" in res.output
    again = load_run(tmp_path / "run.json")
    assert again.differences(load_run(out).rerun()) == []
    res = CliRunner().invoke(app, ["simulate", "--from", str(out), "--seed", "3"])
    assert res.exit_code == 2 and "--from" in res.output


def test_cli_weights_flag(tmp_path):
    res = CliRunner().invoke(app, ["simulate", "--duration", "1", "--out", str(tmp_path),
                                   "--weights"])
    # the default settle time (10 s) exceeds 1 s: the option error names --duration
    assert res.exit_code == 2
    f = tmp_path / "s.toml"
    f.write_text(paper_scenario(**SHORT).to_toml())
    res = CliRunner().invoke(app, ["simulate", "--scenario", str(f), "--out", str(tmp_path),
                                   "--weights"])
    assert res.exit_code == 0, res.output
    cols = json.loads((tmp_path / "run.json").read_text())["units"]
    assert "theta_V[0]" in cols and json.loads((tmp_path / "run.json").read_text())[
        "config"]["record_weights"] is True


def test_a_record_from_before_the_full_configuration_still_reruns(tmp_path):
    """Records written before run.json held the requirements, truth values and class in full."""
    r = simulate(None, "default", paper_scenario(uncertainty="minus30", **SHORT))
    r.save(tmp_path, formats=("parquet",))
    rec = json.loads((tmp_path / "run.json").read_text())
    cfg = rec["config"]
    for k in ("controller_class", "initial_offset", "initial_plant_state", "record_weights"):
        del cfg[k]
    cfg["requirements"] = {"name": cfg["requirements"]["name"], "source": "requirements.toml"}
    cfg["truth"] = {"perturbation": cfg["truth"]["perturbation"]}
    (tmp_path / "run.json").write_text(json.dumps(rec))
    s = load_run(tmp_path)
    assert s.differences(s.rerun()) == []
