"""Optional time histories of the adaptive weights (``record_weights`` / ``--weights``)."""

import numpy as np
import pandas as pd
import pytest
from scipy.io import loadmat

from fahv.control.fuzzy_backstepping import C_THETA
from fahv.sim import paper_scenario, simulate
from fahv.sim import loop as lp
from fahv.sim.results import signal_unit

SHORT = paper_scenario(duration=1.0, settle_time=0.5)


@pytest.fixture(scope="module")
def runs():
    return simulate(scenario=SHORT), simulate(scenario=SHORT, record_weights=True)


def test_recorded_final_weights_are_the_final_controller_state(runs):
    plain, rec = runs
    w = rec.weights()
    assert list(w) == ["V", "gamma", "alpha", "q"]
    sizes = [w[g].shape[1] for g in w]
    theta_final = rec.final_state[lp.Z_CTRL + C_THETA:]
    assert sum(sizes) == theta_final.size
    np.testing.assert_array_equal(np.concatenate([w[g][-1] for g in w]), theta_final)
    # and the first row is theta(0) of the run record
    np.testing.assert_array_equal(np.concatenate([w[g][0] for g in w]),
                                  np.concatenate([np.asarray(a) for a in rec.config["theta0"]]))
    assert rec["theta_q[3]"][-1] == w["q"][-1, 3]
    # the weights change the loop's result in no bit
    for c in plain.columns:
        np.testing.assert_array_equal(plain[c], rec[c])


def test_off_by_default_no_extra_memory(runs):
    plain, rec = runs
    assert not any(c.startswith("theta_") and "[" in c for c in plain.columns)
    assert plain.weights() == {}
    n_w = sum(v.shape[1] for v in rec.weights().values())
    assert rec.states.shape[1] == plain.states.shape[1] + n_w
    assert rec.states.nbytes > plain.states.nbytes


def test_weight_units_follow_the_fuzzy_outputs():
    assert signal_unit("theta_V[0]") == signal_unit("fuzzy_V") == "ft/s^2"
    assert signal_unit("theta_gamma[8]") == "rad/s"
    assert signal_unit("theta_q[26]") == "rad/s^2"


def test_weights_in_every_export(runs, tmp_path):
    _, rec = runs
    files = rec.save(tmp_path, formats=("parquet", "csv", "mat"))
    w = rec.weights()
    pq = pd.read_parquet(files["parquet"])
    csv = pd.read_csv(files["csv"])
    for df in (pq, csv):
        np.testing.assert_array_equal(df[[f"theta_q[{i}]" for i in range(w["q"].shape[1])]]
                                      .to_numpy(), w["q"])
    m = loadmat(files["mat"], simplify_cells=True)["fahv_run"]
    for g, arr in w.items():
        np.testing.assert_array_equal(m[f"theta_{g}"], arr)    # one matrix per group
        assert m["units"][f"theta_{g}"] == signal_unit(f"theta_{g}[0]")
    assert not any("[" in k for k in m)
