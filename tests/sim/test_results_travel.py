"""Results that travel: units of every signal in every file, versions and the parameter hash in
run.json, one struct in the .mat file, repr, DataFrame indexed by time, plot, TimeResponseData."""

import json

import control
import numpy as np
import pyarrow.parquet as pq
import pytest
import scipy.io

from fahv.sim.results import (MAT_STRUCT, SIGNAL_UNITS, signal_unit, vehicle_values_sha256)
from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario


@pytest.fixture(scope="module")
def result():
    return simulate(scenario=paper_scenario(duration=12.0))


def test_every_signal_has_a_unit(result):
    units = result.units
    assert list(units) == ["t", *result.columns]
    assert not [k for k, v in units.items() if not v]
    assert units["q"] == "rad/s" and units["y_q"] == "rad/s" and units["h_d"] == "ft"
    assert units["sat_phi"] == "1" and units["eta2"] == "modal"
    assert units["F_hat_q"] == "rad/s^2" and units["fuzzy_V"] == "ft/s^2"
    assert units["Vdot_d"] == "ft/s^2" and units["eta1_qs"] == "modal"


def test_signal_unit_patterns():
    assert signal_unit("e_gamma") == "rad" and signal_unit("alpha_d") == "rad"
    assert signal_unit("qdot_c") == "rad/s^2" and signal_unit("theta_norm_q") == "1"
    assert signal_unit("hdot_est") == "ft/s" and signal_unit("no_such_signal") == ""
    assert SIGNAL_UNITS["t"] == "s"


def test_files_carry_units_versions_and_parameter_hash(result, tmp_path):
    files = result.save(tmp_path, formats=("parquet", "csv", "mat"))
    schema = pq.read_schema(files["parquet"])
    assert schema.names[0] == "t"
    assert schema.field("q").metadata[b"unit"] == b"rad/s"
    assert json.loads(schema.metadata[b"fahv"])["units"]["h"] == "ft"

    summary = json.loads(files["json"].read_text())
    assert summary["units"]["gamma"] == "rad"
    assert set(summary["versions"]) >= {"fahv", "numpy", "numba", "python", "platform"}
    assert summary["versions"]["numpy"] == np.__version__
    digest = summary["vehicle_values_sha256"]
    assert len(digest) == 64 and digest == vehicle_values_sha256(result.config["vehicle"]["values"])

    mat = scipy.io.loadmat(files["mat"])
    assert [k for k in mat if not k.startswith("__")] == [MAT_STRUCT]   # no loose alpha, gamma
    run = scipy.io.loadmat(files["mat"], simplify_cells=True)[MAT_STRUCT]
    raw = mat[MAT_STRUCT]["V"][0, 0]
    assert raw.shape == (len(result.t), 1)                               # column vectors
    np.testing.assert_array_equal(run["t"], result.t)
    np.testing.assert_array_equal(run["alpha"], result["alpha"])
    assert run["units"]["q"] == "rad/s"
    assert json.loads(run["config_json"])["controller"]["name"] == "default"
    assert run["vehicle_values_sha256"] == digest


def test_parameter_hash_follows_the_values(result):
    values = dict(result.config["vehicle"]["values"])
    base = vehicle_values_sha256(values)
    values["m"] = values["m"] * (1 + 1e-15)
    assert vehicle_values_sha256(values) != base


def test_short_repr_and_html(result):
    text = repr(result)
    assert len(text) < 200 and "\n" not in text
    assert "completed" in text and "241 samples" in text and "'default'" in text
    assert "'ideal'" in text and "12 s" in text
    html = result._repr_html_()
    assert html.startswith("<div>") and "max_abs_e_h_settled" in html


def test_dataframe_indexed_by_time(result):
    df = result.to_dataframe()
    assert df.index.name == "t" and "t" not in df.columns
    np.testing.assert_array_equal(df.index.to_numpy(), result.t)
    assert df.loc[result.t[10], "h"] == result["h"][10]


def test_plot_one_axis_per_signal_with_units(result):
    fig = result.plot(["V", "q", "sat_phi"])
    assert [a.get_ylabel() for a in fig.axes] == ["V (ft/s)", "q (rad/s)", "sat_phi (1)"]
    assert fig.axes[-1].get_xlabel() == "t (s)"
    with pytest.raises(KeyError, match="unknown signal"):
        result.plot(["nope"])


def test_timeresponse(result):
    tr = result.to_timeresponse()
    assert isinstance(tr, control.TimeResponseData)
    assert tr.output_labels == ["y_V", "y_h", "y_q"] and tr.input_labels == ["phi", "delta_e"]
    assert tr.state_labels[:2] == ["V", "h"] and tr.states.shape == (11, len(result.t))
    np.testing.assert_array_equal(tr.time, result.t)
    np.testing.assert_array_equal(tr.outputs[1], result["y_h"])
    assert tr.success
