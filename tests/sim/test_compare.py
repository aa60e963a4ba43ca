"""The comparison bench (fahv.sim.compare, ``fahv compare``), short version.

- the controller contract for every shipped preset of the comparison;
- paired draws: run i of every controller flies the same truth model, noise key and initial
  weights (and different runs differ);
- resume: a second call with the same folder recomputes nothing and gives the same rows;
- the statistics against independent computations (bootstrap against the normal interval,
  lost runs as +inf, pairing by run index, Wilcoxon from scipy on the paired values);
- the report files and the command line.
"""

from __future__ import annotations

import json
import math
import random

import numpy as np
import pytest

from fahv.cli import run as cli_run
from fahv.config import ConfigError
from fahv.sim import loop as lp
from fahv.sim import prepare, simulate
from fahv.sim.compare import (DEFAULT_CONTROLLERS, REPORT_FILES, bootstrap_ci, paired_table,
                              run_comparison, summary_table, write_comparison)
from fahv.sim.scenario import paper_scenario

CONTRACT_PRESETS = DEFAULT_CONTROLLERS + ("full-scaled", "paper")
SHORT = 12.0     # s: just past the 10 s settle time


@pytest.mark.parametrize("name", CONTRACT_PRESETS)
def test_controller_contract(name):
    run = prepare(controller=name, scenario=paper_scenario(duration=SHORT, uncertainty="plus30"))
    block = run.controller
    pc, data = run.ctrl
    xc = run.z0[lp.Z_CTRL:].copy()
    n_work = int(run.blocks[4][lp.LP_N_WORK])
    from fahv.vehicle.sensors import N_SENSORS, true_signals

    y = np.zeros(N_SENSORS)
    true_signals(run.z0[:lp.N_PLANT], y)
    r = np.array([y[0], 0.0, 0.0, y[1], 0.0, 0.0])
    u, dxc = np.full(2, np.nan), np.full(xc.size, np.nan)
    diag = np.full(len(block.diag_names), np.nan)
    type(block).kernel(0.0, xc, y, r, pc, data, np.zeros(n_work), u, dxc, diag)
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(dxc)) and np.all(np.isfinite(diag))
    # the kernel reads xc only
    np.testing.assert_array_equal(xc, run.z0[lp.Z_CTRL:])
    n_stored = block.stored_states if block.stored_states is not None else xc.size
    assert len(block.state_names) == n_stored <= xc.size
    assert set(block.estimates) <= {"alpha_hat", "gamma_hat"}
    assert all(0 <= i < xc.size for i in block.estimates.values())
    assert all(complex(e).real < 0 for e in block.eigenvalues())
    json.dumps(block.describe(), default=str)
    res = simulate(controller=name, scenario=paper_scenario(duration=SHORT))
    assert res.t.size > 1
    if name in DEFAULT_CONTROLLERS:   # the paper's design as written ("paper") loses the vehicle
        assert res.completed, res.message


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    kw = dict(controllers=("default", "type1", "state-feedback", "lqr-scheduled"),
              scenarios=("paper", "climb"), n_runs=3, seed=4, duration=SHORT, out_dir=out,
              progress=False, batch_size=2, profile="ideal")
    import fahv.sim.compare as cmp

    old, cmp.ROUND_SIZE = cmp.ROUND_SIZE, 2      # the draws grow in rounds of 2, then 3
    try:
        calls = []
        res = run_comparison(**{**kw, "progress": lambda d, t: calls.append((d, t))})
    finally:
        cmp.ROUND_SIZE = old
    total = 4 * (4 + 3)
    done = [0] + [d for d, _ in calls]
    steps = np.diff(done)
    assert done[-1] == total and np.all(steps >= 1) and np.all(steps <= kw["batch_size"])
    assert all(t == total for _, t in calls)
    return res, kw, out


def test_draws_are_paired(short):
    res, kw, _ = short
    by = {}
    for c in kw["controllers"]:
        rows = sorted((r for r in res.rows if r["controller"] == c and r["set"] == "draws"),
                      key=lambda r: r["run"])
        assert [r["run"] for r in rows] == [0, 1, 2]
        by[c] = rows
    for c in kw["controllers"][1:]:
        assert [r["run_seed"] for r in by[c]] == [r["run_seed"] for r in by["default"]]
        assert [r["net_direct_lift"] for r in by[c]] == [r["net_direct_lift"]
                                                          for r in by["default"]]
    configs = {c: [res.draws[c].rerun(i, duration=1.0, settle_time=0.5).config for i in range(3)]
               for c in kw["controllers"]}
    for i in range(3):
        ref = configs["default"][i]
        for c in kw["controllers"][1:]:
            cfg = configs[c][i]
            assert cfg["noise_key"] == ref["noise_key"] == [4, i]
            assert cfg["truth"]["values_sha256"] == ref["truth"]["values_sha256"]
            assert cfg["profile"] == ref["profile"]
        # same fuzzy layout and settings: the same initial adaptive weights
        assert configs["type1"][i]["theta0"] == ref["theta0"]
        assert configs["state-feedback"][i]["theta0"] == ref["theta0"]
    shas = {configs["default"][i]["truth"]["values_sha256"] for i in range(3)}
    assert len(shas) == 3
    # the paired controllers really differ (otherwise pairing would be trivial)
    a = [r["max_abs_e_h"] for r in by["default"]]
    b = [r["max_abs_e_h"] for r in by["lqr-scheduled"]]
    assert a != b


def test_estimation_requirements_only_for_observers(short):
    res, _, _ = short
    names = lambda c: {q.name for q in res.requirements[c].items}  # noqa: E731
    assert "flight_path_estimate" in names("default")
    assert "flight_path_estimate" not in names("lqr-scheduled")
    assert "flight_path_estimate" not in names("state-feedback")
    assert names("lqr-scheduled") < names("default")


def test_resume_recomputes_nothing(short):
    res, kw, out = short
    batches = sorted((out / "draws").rglob("batch_*.npz"))
    singles = sorted((out / "runs").rglob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in batches + singles]
    assert len(batches) == 4 * 2 and len(singles) == 4 * 4
    calls = []
    again = run_comparison(**{**kw, "progress": lambda d, t: calls.append((d, t))})
    assert [p.stat().st_mtime_ns for p in batches + singles] == stamps
    assert calls[-1] == (4 * (4 + 3), 4 * (4 + 3))
    key = lambda r: (r["controller"], r["set"], r["scenario"], r["case"], r["run"])  # noqa: E731
    a = sorted(res.rows, key=key)
    b = sorted(again.rows, key=key)
    assert [key(r) for r in a] == [key(r) for r in b]
    for x, y in zip(a, b):
        for k, v in x.items():
            assert (v == y[k]) or (isinstance(v, float) and math.isnan(v) and math.isnan(y[k])), k


def test_report_files(short):
    res, kw, out = short
    files = write_comparison(res, out, n_boot=200)
    names = {p.name for p in files}
    assert set(REPORT_FILES) <= names
    import pandas as pd

    m = pd.read_csv(out / "measures.csv")
    assert list(m["controller"]) == list(kw["controllers"])
    assert (m["n_draws"] == 3).all()
    p = pd.read_csv(out / "paired.csv")
    assert {"a", "b", "measure", "difference", "diff_ci_lo", "diff_ci_hi", "wilcoxon_p"} <= set(
        p.columns)
    assert len(p) == 6 * 7      # 6 pairs x (success + 6 measures)
    report = (out / "report.md").read_text()
    assert "## Ranking" in report and "## Where each fails" in report
    for c in kw["controllers"]:
        assert f"`{c}`" in report
    assert "SPEC" not in report


def test_bootstrap_against_normal_interval():
    rng = np.random.default_rng(1)
    x = rng.normal(3.0, 2.0, 400)
    lo, hi = bootstrap_ci(x, np.mean, n_boot=3000, seed=2)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert lo < x.mean() < hi
    assert (hi - lo) / (2 * half) == pytest.approx(1.0, abs=0.12)
    assert bootstrap_ci(np.full(10, 0.25), np.mean, seed=0) == (0.25, 0.25)
    assert bootstrap_ci(x, np.mean, n_boot=500, seed=9) == bootstrap_ci(x, np.mean, n_boot=500,
                                                                        seed=9)


def _rows(controller, values, lost=(), success=None):
    out = []
    for i, v in enumerate(values):
        row = {"controller": controller, "set": "draws", "scenario": "paper", "case": "random30",
               "run": i, "status": "left envelope" if i in lost else "completed",
               "success": bool(success[i]) if success is not None else i not in lost,
               "failed_requirements": []}
        from fahv.sim.compare import MEASURES

        for col, _, _, _ in MEASURES:
            row[col] = float(v)
        out.append(row)
    return out


def test_summary_counts_lost_runs_as_worst():
    rows = _rows("a", np.arange(1.0, 21.0), lost=(3,))
    s = summary_table(rows, ["a"], n_boot=200).iloc[0]
    assert s["runs_lost"] == 1
    assert s["max_abs_e_h_settled_worst"] == math.inf
    assert s["max_abs_e_h_settled_p95"] == 20.0        # 19 finite values + inf: rank 19 of 20
    assert s["max_abs_e_h_settled_median"] == 11.0     # 1, 2, 3, 5, ..., 20, inf: 10th value
    assert s["success_rate"] == pytest.approx(0.95)
    lost2 = summary_table(_rows("a", np.arange(1.0, 21.0), lost=(3, 7)), ["a"], n_boot=200)
    assert lost2.iloc[0]["max_abs_e_h_settled_p95"] == math.inf


def test_paired_table_pairs_by_run_and_matches_scipy():
    from scipy.stats import wilcoxon

    rng = np.random.default_rng(3)
    va = rng.lognormal(0.0, 0.5, 60)
    vb = va * rng.lognormal(0.2, 0.1, 60)          # b is worse by about 22 %
    rows = _rows("a", va) + _rows("b", vb)
    random.Random(0).shuffle(rows)                  # the table pairs by run index, not order
    p = paired_table(rows, ["a", "b"], n_boot=500)
    r = p[p["measure"] == "max_abs_e_h_settled"].iloc[0]
    assert r["n_pairs"] == 60
    assert r["difference"] == pytest.approx(np.median(va - vb))
    assert r["diff_ci_lo"] < r["difference"] < r["diff_ci_hi"] < 0
    assert r["median_ratio"] == pytest.approx(np.median(va / vb))
    assert r["ratio_ci_hi"] < 1.0
    assert r["a_better_share"] == pytest.approx(np.mean(va < vb))
    assert r["a_better_share"] > 0.8
    assert r["wilcoxon_p"] == pytest.approx(wilcoxon(va, vb).pvalue)
    s = p[p["measure"] == "success"].iloc[0]
    assert s["difference"] == 0.0


def test_bad_inputs():
    with pytest.raises(ConfigError, match="shipped presets"):
        run_comparison(["default", "no-such-controller"], n_runs=0, progress=False)
    with pytest.raises(ConfigError, match="more than once"):
        run_comparison(["default", "default"], n_runs=0, progress=False)
    with pytest.raises(ConfigError, match="--runs"):
        run_comparison(["default"], n_runs=-1, progress=False)
    with pytest.raises(ConfigError, match="scenario"):
        run_comparison(["default"], ["no-such-scenario"], n_runs=0, progress=False)


def test_cli_compare(tmp_path, capsys):
    out = tmp_path / "c"
    code = cli_run(["compare", "--controllers", "default,lqr-scheduled", "--scenarios", "climb",
                    "--runs", "2", "--duration", str(SHORT), "--out", str(out)])
    assert code == 0
    assert (out / "report.md").exists() and (out / "measures.parquet").exists()
    assert "ranking" in capsys.readouterr().out
    code = cli_run(["compare", "--controllers", "nope", "--runs", "1", "--out", str(out)])
    assert code == 2
    assert "shipped presets" in capsys.readouterr().err
