"""Result folders stay consistent: study stamps, resume across batch sizes, stale files, manifest,
leftover temporaries and file permissions."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from fahv.config import ConfigError
from fahv.sim.montecarlo import load_batch, run_monte_carlo, write_report
from fahv.sim.scenario import paper_scenario

SC = paper_scenario(duration=12.0)
KW = dict(seed=5, scenario=SC, progress=False)


def _metrics(res):
    df = res.to_dataframe()
    return df[[c for c in df.columns if df[c].dtype.kind == "f"]].to_numpy()


@pytest.fixture(scope="module")
def reference():
    return run_monte_carlo(4, batch_size=4, **KW)


def test_resume_after_changing_only_the_batch_size(tmp_path, reference, monkeypatch):
    run_monte_carlo(4, batch_size=2, out_dir=tmp_path, **KW)
    import fahv.sim.montecarlo as mc

    def no_compute(*a, **k):
        raise AssertionError("resumed runs were computed again")

    monkeypatch.setattr(mc, "_run_batch", no_compute)
    again = run_monte_carlo(4, batch_size=3, out_dir=tmp_path, **KW)
    np.testing.assert_array_equal(_metrics(reference), _metrics(again))
    monkeypatch.undo()
    more = run_monte_carlo(6, batch_size=3, out_dir=tmp_path, **KW)   # extends the study
    np.testing.assert_array_equal(_metrics(reference), _metrics(more)[:4])
    assert json.loads((tmp_path / "study.json").read_text())["n_runs"] == 6


def test_an_edited_batch_is_refused(tmp_path):
    run_monte_carlo(2, batch_size=2, out_dir=tmp_path, **KW)
    f = next((tmp_path / "batches").glob("*.npz"))
    with np.load(f) as data:
        arrays = {n: data[n] for n in data.files}
    arrays["metrics"][0, 0] *= 0.5                      # someone "fixes" a result
    with open(f, "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.raises(ConfigError, match=r"was changed after it was written \(checksum"):
        run_monte_carlo(2, batch_size=2, out_dir=tmp_path, **KW)
    f.write_bytes(b"not a zip file")
    with pytest.raises(ConfigError, match=r"not a readable batch file"):
        run_monte_carlo(2, batch_size=2, out_dir=tmp_path, **KW)


def test_without_study_json_another_seed_does_not_resume_the_batches(tmp_path):
    run_monte_carlo(2, batch_size=1, out_dir=tmp_path, **KW)
    (tmp_path / "study.json").unlink()
    with pytest.raises(ConfigError, match=r"belongs to another study \(hash"):
        run_monte_carlo(2, batch_size=1, out_dir=tmp_path, **{**KW, "seed": 6})


def test_a_batch_of_another_version_is_refused(tmp_path, monkeypatch):
    run_monte_carlo(1, batch_size=1, out_dir=tmp_path, **KW)
    import fahv

    monkeypatch.setattr(fahv, "__version__", "99.0")
    f = next((tmp_path / "batches").glob("*.npz"))
    with pytest.raises(ConfigError, match=r"written by fahv 0\.1\.0, this is fahv 99\.0"):
        load_batch(f, json.loads((tmp_path / "study.json").read_text())["hash"])


def test_a_corrupt_study_json_is_refused(tmp_path):
    run_monte_carlo(1, batch_size=1, out_dir=tmp_path, **KW)
    (tmp_path / "study.json").write_text("{ half")
    with pytest.raises(ConfigError, match=r"study\.json: unreadable study description"):
        run_monte_carlo(1, batch_size=1, out_dir=tmp_path, **KW)


def test_a_larger_rerun_killed_midway_leaves_no_stale_report(tmp_path):
    res = run_monte_carlo(2, batch_size=1, out_dir=tmp_path, **KW)
    write_report(res, tmp_path, worst_history=False)
    assert (tmp_path / "summary.md").exists() and (tmp_path / "manifest.json").exists()

    def stop_after_one(done, total):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_monte_carlo(4, batch_size=1, out_dir=tmp_path, **{**KW, "progress": stop_after_one})
    assert json.loads((tmp_path / "study.json").read_text())["n_runs"] == 4
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == [".fahv.lock", "batches", "study.json"], left   # the 2-run report is gone
    assert len(list((tmp_path / "batches").glob("*.npz"))) == 3     # finished runs kept
    res = run_monte_carlo(4, batch_size=1, out_dir=tmp_path, **KW)
    write_report(res, tmp_path, worst_history=False)
    assert json.loads((tmp_path / "summary.json").read_text())["n_runs"] == 4


def test_manifest_is_written_last_and_lists_every_file(tmp_path, reference):
    res = run_monte_carlo(4, batch_size=2, out_dir=tmp_path, **KW)
    files = write_report(res, tmp_path, worst_history=False)
    man = json.loads((tmp_path / "manifest.json").read_text())
    listed = {e["path"] for e in man["files"]}
    assert {p.name for p in files} | {"study.json"} <= listed
    assert {f"batches/{p.name}" for p in (tmp_path / "batches").glob("*.npz")} <= listed
    import hashlib

    for e in man["files"]:
        p = tmp_path / e["path"]
        assert hashlib.sha256(p.read_bytes()).hexdigest() == e["sha256"]
        assert p.stat().st_mtime_ns <= (tmp_path / "manifest.json").stat().st_mtime_ns
    assert man["written_by"] == "fahv montecarlo" and man["n_runs"] == 4


def test_part_leftovers_are_swept(tmp_path):
    (tmp_path / "batches").mkdir(parents=True)
    left = [tmp_path / "batches" / ".batch_000000_0001.npz.k3j2.part.npz",
            tmp_path / ".summary.json.x9.part", tmp_path / ".fahv-probe.abc.part"]
    for p in left:
        p.write_bytes(b"half a file")
    keep = tmp_path / "notes.txt"
    keep.write_text("mine")
    run_monte_carlo(1, batch_size=1, out_dir=tmp_path, **KW)
    assert not any(p.exists() for p in left) and keep.read_text() == "mine"


@pytest.mark.parametrize("checker", ["folder", "file"])
def test_a_probe_swept_by_the_folder_lock_holder_is_no_write_error(tmp_path, monkeypatch,
                                                                    checker):
    # A second study checks a shared folder before it asks for the lock; the study that holds
    # the lock sweeps stale temporaries, the checker's probe among them (a CI failure).
    import fahv.cli as cli
    import fahv.sim.results as results
    from fahv.sim.results import sweep_partial

    real = os.close

    def close_then_sweep(fd):
        real(fd)
        sweep_partial(tmp_path)

    monkeypatch.setattr(os, "close", close_then_sweep)
    if checker == "folder":
        assert results.check_output_folder(tmp_path / "shared") == tmp_path / "shared"
        assert (tmp_path / "shared").is_dir()
    else:
        cli._check_file_target(tmp_path / "summary.json", "--json")
    monkeypatch.setattr(os, "close", real)
    assert not list(tmp_path.rglob(".fahv-probe.*"))


def test_a_study_is_refused_in_a_folder_of_another_command(tmp_path):
    from fahv.sim.results import write_manifest

    (tmp_path / "report.md").write_text("paper study")
    write_manifest(tmp_path, [tmp_path / "report.md"], written_by="fahv reproduce")
    with pytest.raises(ConfigError, match=r"holds the results of 'fahv reproduce'"):
        run_monte_carlo(1, batch_size=1, out_dir=tmp_path, **KW)
    assert (tmp_path / "report.md").exists()


def test_reproduce_over_an_older_folder_removes_its_stale_files(tmp_path):
    from fahv.reproduce import reproduce_paper
    from fahv.sim.results import write_manifest

    out = tmp_path / "paper"
    (out / "runs").mkdir(parents=True)
    (out / "extra").mkdir()
    stale = [out / "fig3.png", out / "fig3_full-scaled.png", out / "fig4_paper.pdf",
             out / "metrics.md", out / "report.md", out / "runs" / "paper_plus30.parquet",
             out / "runs" / "full-scaled_minus30.json", out / "extra" / "old_table.csv",
             out / ".report.md.x1.part"]
    for p in stale:
        p.write_text("old")
    write_manifest(out, [out / "extra" / "old_table.csv", out / "report.md"],
                   written_by="fahv reproduce")
    mine = out / "notes.txt"
    mine.write_text("my notes")
    res = reproduce_paper(out, presets=["default"], scenario=paper_scenario(duration=12.0))
    now = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert "notes.txt" in now and mine.read_text() == "my notes"
    for p in stale:
        if p.exists():
            assert p.read_bytes() != b"old", p      # rewritten by the new study, or gone
    assert not (out / "fig3_full-scaled.png").exists()
    assert not (out / "runs" / "paper_plus30.parquet").exists()
    assert not (out / "extra" / "old_table.csv").exists()
    man = json.loads((out / "manifest.json").read_text())
    listed = {e["path"] for e in man["files"]}
    assert listed == now - {"notes.txt", "manifest.json", ".fahv.lock"}
    assert {p.name for p in res["files"]} >= {"fig3.png", "report.md"}


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_saved_files_honour_the_umask(tmp_path, mask, mode):
    from fahv.sim.run import simulate

    old = os.umask(mask)
    try:
        r = simulate(scenario=paper_scenario(duration=12.0))
        files = list(r.save(tmp_path / "run", formats=("parquet", "csv", "mat")).values())
        res = run_monte_carlo(1, batch_size=1, out_dir=tmp_path / "mc", **KW)
        files += write_report(res, tmp_path / "mc", worst_history=False)
        files += list((tmp_path / "mc" / "batches").glob("*.npz"))
        files += [tmp_path / "mc" / "study.json", tmp_path / "mc" / "manifest.json"]
        from fahv.vehicle.report import trim_report, write_json

        files.append(write_json(trim_report(), tmp_path / "trim.json"))
    finally:
        os.umask(old)
    for p in files:
        assert stat.S_IMODE(p.stat().st_mode) == mode, (p, oct(p.stat().st_mode))


def test_simulate_save_renames_the_summary_last(tmp_path, monkeypatch):
    import fahv.sim.results as results
    from fahv.sim.run import simulate

    r = simulate(scenario=paper_scenario(duration=12.0))
    order = []
    real = os.replace

    def record(src, dst):
        order.append(Path(dst).name)
        return real(src, dst)

    monkeypatch.setattr(results.os, "replace", record)
    r.save(tmp_path, formats=("csv", "parquet"))
    assert order[-1] == "run.json" and set(order) == {"run.csv", "run.parquet", "run.json"}
