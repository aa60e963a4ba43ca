"""Monte Carlo: seeded draws, batch = single run, resume = uninterrupted, Dask = local."""

import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.sim.montecarlo import MonteCarloStudy, run_monte_carlo, run_seed, write_report
from fahv.sim.scenario import paper_scenario

SC = paper_scenario(duration=15.0)
KW = dict(seed=5, scenario=SC, progress=False, trace_dt=0.5)


def _metric_matrix(res):
    df = res.to_dataframe()
    cols = [c for c in df.columns if df[c].dtype.kind == "f"]
    return df[cols].to_numpy()


@pytest.fixture(scope="module")
def reference():
    return run_monte_carlo(6, batch_size=3, **KW)


def test_run_seeds_are_distinct_and_stable():
    seeds = [run_seed(5, i) for i in range(100)]
    assert len(set(seeds)) == 100
    assert seeds == [run_seed(5, i) for i in range(100)]


def test_batch_size_does_not_change_results(reference):
    other = run_monte_carlo(6, batch_size=2, **KW)
    np.testing.assert_array_equal(_metric_matrix(reference), _metric_matrix(other))
    np.testing.assert_array_equal(reference.traces["e_h"], other.traces["e_h"])


def test_batch_run_equals_single_run(reference):
    i = 4
    single = reference.rerun(i)
    rec = reference.runs[i]
    assert rec["status"] == single.status
    for k in ("max_abs_e_h", "max_abs_e_V", "max_abs_alpha_error_settled", "phi_max"):
        assert rec[k] == single.metrics[k]
    assert rec["net_direct_lift"] == pytest.approx(
        single.config["truth"]["net_direct_lift_CL_de_plus_k_ec_CL_dc"], rel=1e-15)


def test_draws_differ_between_runs(reference):
    ndl = [r["net_direct_lift"] for r in reference.runs]
    assert len(set(ndl)) == len(ndl)


def test_resume_after_interruption_gives_the_same_results(tmp_path, reference):
    calls = []

    def interrupt(done, total):
        calls.append(done)
        if len(calls) == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_monte_carlo(6, batch_size=3, out_dir=tmp_path, **{**KW, "progress": interrupt})
    saved = sorted((tmp_path / "batches").glob("*.npz"))
    assert len(saved) == 1 and not list((tmp_path / "batches").glob("*.part*"))
    resumed = run_monte_carlo(6, batch_size=3, out_dir=tmp_path, **KW)
    np.testing.assert_array_equal(_metric_matrix(reference), _metric_matrix(resumed))
    # a third call finds everything done and integrates nothing
    again = run_monte_carlo(6, batch_size=3, out_dir=tmp_path, **KW)
    assert again.wall_time < 0.5
    np.testing.assert_array_equal(_metric_matrix(reference), _metric_matrix(again))


def test_a_different_study_in_the_same_folder_is_refused(tmp_path):
    run_monte_carlo(2, batch_size=2, out_dir=tmp_path, **KW)
    with pytest.raises(ConfigError, match="holds a different study"):
        run_monte_carlo(2, batch_size=2, out_dir=tmp_path, **{**KW, "seed": 6})


def test_dask_cluster_gives_the_local_results(reference):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            res = run_monte_carlo(6, batch_size=3, scheduler=client, **KW)
    np.testing.assert_array_equal(_metric_matrix(reference), _metric_matrix(res))


def test_report_files(tmp_path, reference):
    files = write_report(reference, tmp_path)
    names = {p.name for p in files}
    assert {"runs.parquet", "runs.csv", "summary.json", "summary.md", "error_envelope.png",
            "histograms.png", "worst_run_tracking.png"} <= names
    s = reference.summary()
    assert 0.0 <= s["success_rate"] <= 1.0
    assert set(s["percentiles"]["max_abs_e_h"]) == {"min", "p5", "p50", "p95", "max"}


def test_offsets_and_theta0_options_change_the_draws():
    a = run_monte_carlo(2, batch_size=2, **KW)
    b = run_monte_carlo(2, batch_size=2, initial_offsets={"V": 20.0, "alpha": 0.001},
                        random_theta0=True, **KW)
    assert a.runs[0]["max_abs_e_V"] != b.runs[0]["max_abs_e_V"]


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_runs=0), "n_runs = 0 must be >= 1"),
    (dict(uncertainty="plus50"), "uncertainty = 'plus50'; allowed"),
    (dict(initial_offsets={"Vx": 1.0}), "unknown initial-state offset 'Vx'"),
    (dict(initial_offsets={"V": -1.0}), "must be a finite number >= 0"),
])
def test_study_validation(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        MonteCarloStudy(**kwargs)


def test_dask_worker_processes_by_address_give_the_local_results(reference):
    """The `--scheduler ADDRESS` path: separate worker processes reached by the scheduler address."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = run_monte_carlo(6, batch_size=3, scheduler=cluster.scheduler_address, **KW)
    np.testing.assert_array_equal(_metric_matrix(reference), _metric_matrix(res))
