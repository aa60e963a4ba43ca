"""Faults of the output folder: full disk, read-only folder, concurrent studies, Ctrl-C.

A small tmpfs is mounted for the full and read-only folders when the machine allows it (root in a
container); the same faults are also injected by a patched writer, which always runs. Every
case must end in one ``error:`` line with exit code 2 (130 for Ctrl-C), leave no temporary
``.part`` file, no result file without its summary, and keep what was finished.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from fahv import cli

SHORT = ["--duration", "12"]


def _invoke(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.run(argv)
    return code, out.getvalue(), err.getvalue()


def _one_error(err: str) -> str:
    lines = [ln for ln in err.replace("\r", "\n").splitlines()
             if ln.strip() and not ln.startswith(("warning: ", "Monte Carlo:"))
             and ln.strip() != cli.COMPILE_MESSAGE]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def _parts(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if ".part" in p.name]


# ---------------------------------------------------------------------------------------------
# small tmpfs mounts


@contextlib.contextmanager
def _tmpfs(size: str, readonly: bool = False):
    root = Path(tempfile.mkdtemp(prefix="fahv-tmpfs-"))
    opts = f"size={size}" + (",ro" if readonly else "")
    try:
        res = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(root)],
                             capture_output=True, text=True)
    except OSError:
        res = None
    if res is None or res.returncode != 0:
        root.rmdir()
        pytest.skip("cannot mount a tmpfs here (needs root); the patched-writer tests cover it")
    try:
        yield root
    finally:
        subprocess.run(["umount", "-l", str(root)], capture_output=True)
        with contextlib.suppress(OSError):
            root.rmdir()


def _fill(root: Path, leave: int) -> Path:
    """Fill a tmpfs, then free about ``leave`` bytes."""
    filler = root / "filler.bin"
    with open(filler, "wb") as fh:
        block = b"\0" * 65536
        try:
            while True:
                fh.write(block)
                fh.flush()
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
    size = filler.stat().st_size
    os.truncate(filler, max(0, size - leave))
    return filler


def test_simulate_on_a_full_disk_writes_nothing():
    with _tmpfs("512k") as root:
        _fill(root, 64 * 1024)
        out = root / "out"
        code, stdout, err = _invoke(["simulate", *SHORT, "--out", str(out), "--format", "csv",
                                     "--format", "mat"])
        assert code == 2, stdout + err
        line = _one_error(err)
        assert "No space left on device" in line and f"cannot write {out}" in line
        assert not list(out.glob("run.*")) and not _parts(root)


def test_simulate_into_a_read_only_folder_fails_before_the_run():
    with _tmpfs("1m", readonly=True) as root:
        t0 = time.perf_counter()
        code, stdout, err = _invoke(["simulate", "--out", str(root / "out")])
        assert code == 2
        assert "Read-only file system" in _one_error(err)
        assert "max_abs_e_h" not in stdout             # refused before the 300 s run
        assert time.perf_counter() - t0 < 60


def test_trim_json_on_a_full_disk_leaves_no_empty_file():
    with _tmpfs("256k") as root:
        _fill(root, 0)
        target = root / "trim.json"
        code, stdout, err = _invoke(["trim", "--json", str(target)])
        assert code == 2 and "No space left on device" in _one_error(err)
        assert not target.exists() and not _parts(root)


def test_montecarlo_on_a_full_disk_keeps_the_finished_batches_and_resumes(tmp_path):
    from fahv.sim.montecarlo import load_batch, run_monte_carlo
    from fahv.sim.scenario import paper_scenario

    args = ["montecarlo", "--runs", "4", "--batch-size", "1", "--seed", "3", *SHORT,
            "--no-worst"]
    with _tmpfs("2m") as root:
        out = root / "mc"
        filler = _fill(root, 160 * 1024)
        code, stdout, err = _invoke([*args, "--out", str(out)])
        assert code == 2 and "No space left on device" in _one_error(err)
        assert not _parts(root) and not (out / "manifest.json").exists()
        study = json.loads((out / "study.json").read_text())
        for f in (out / "batches").glob("*.npz"):   # what was saved is whole and stamped
            load_batch(f, study["hash"])
        filler.unlink()                                # space again: the study resumes
        code, stdout, err = _invoke([*args, "--out", str(out)])
        assert code == 0, err
        assert (out / "manifest.json").exists()
        resumed = json.loads((out / "summary.json").read_text())
    fresh = run_monte_carlo(4, batch_size=4, seed=3, scenario=paper_scenario(duration=12.0),
                            progress=False)
    assert resumed["percentiles"]["max_abs_e_h"] == fresh.summary()["percentiles"]["max_abs_e_h"]


# ---------------------------------------------------------------------------------------------
# the same faults by a patched writer (always available)


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_patched_full_disk_simulate_leaves_no_table_without_summary(tmp_path, monkeypatch):
    import fahv.sim.results as results

    calls = {"n": 0}
    real = results._fsync_file

    def second_fails(path):
        calls["n"] += 1
        if calls["n"] == 2:                           # the second file of the run (csv)
            _enospc()
        return real(path)

    monkeypatch.setattr(results, "_fsync_file", second_fails)
    out = tmp_path / "out"
    code, stdout, err = _invoke(["simulate", *SHORT, "--out", str(out), "--format", "parquet",
                                 "--format", "csv"])
    line = _one_error(err)
    assert code == 2 and f"cannot write {out / 'run.csv'}: No space left on device" in line
    assert sorted(p.name for p in out.iterdir()) == []  # neither run.parquet nor run.json


def test_patched_read_only_folder_is_refused_before_any_compute(tmp_path, monkeypatch):
    import fahv.sim.results as results

    def erofs(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(results.tempfile, "mkstemp", erofs)
    for argv in (["simulate"], ["montecarlo", "--runs", "2", *SHORT],
                 ["reproduce", "--preset", "default", *SHORT]):
        out = tmp_path / argv[0]
        t0 = time.perf_counter()
        code, stdout, err = _invoke([*argv, "--out", str(out)])
        assert code == 2, err
        assert "Read-only file system" in _one_error(err) and str(out) in err
        assert time.perf_counter() - t0 < 60
        assert not out.exists()


def test_patched_full_disk_reproduce_writes_no_manifest(tmp_path, monkeypatch):
    import fahv.plots as plots

    def savefig_fails(fig, path_stem, formats=("png", "pdf")):
        _enospc()

    monkeypatch.setattr(plots, "save_figure", savefig_fails)
    out = tmp_path / "paper"
    code, stdout, err = _invoke(["reproduce", "--preset", "default", *SHORT, "--out", str(out)])
    assert code == 2 and "No space left on device" in _one_error(err)
    assert not (out / "manifest.json").exists() and not _parts(out)
    assert len(list((out / "runs").glob("*.json"))) == 3      # the finished runs are kept


def test_ctrl_c_keeps_the_finished_batches(tmp_path, monkeypatch):
    import fahv.sim.montecarlo as mc

    real = mc._run_batch
    calls = {"n": 0}

    def interrupted(*a, **k):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(mc, "_run_batch", interrupted)
    out = tmp_path / "mc"
    code, stdout, err = _invoke(["montecarlo", "--runs", "3", "--batch-size", "1", *SHORT,
                                 "--out", str(out)])
    assert code == 130
    assert "interrupted: the finished batches are kept in" in err and "Traceback" not in err
    assert len(list((out / "batches").glob("*.npz"))) == 1 and not _parts(out)


# ---------------------------------------------------------------------------------------------
# concurrent studies in one folder


def _mc_process(out: Path, seed: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "fahv.cli", "montecarlo", "--runs", "6", "--batch-size", "1",
           "--seed", str(seed), *SHORT, "--no-worst", "--out", str(out)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})


@pytest.mark.parametrize("attempt", [0, 1])
def test_two_studies_started_together_in_one_folder_never_mix(tmp_path, attempt):
    from fahv.sim.montecarlo import load_batch

    out = tmp_path / "shared"
    procs = [_mc_process(out, 10 + attempt), _mc_process(out, 20 + attempt)]
    results = [(p.wait(timeout=900), *p.communicate()) for p in procs]
    codes = sorted(r[0] for r in results)
    assert codes == [0, 2], results
    loser = next(r for r in results if r[0] == 2)
    line = _one_error(loser[2])
    assert "in use by another fahv process" in line or "holds a different study" in line
    study = json.loads((out / "study.json").read_text())
    batches = sorted((out / "batches").glob("*.npz"))
    assert len(batches) == 6
    runs = set()
    for f in batches:
        runs |= set(load_batch(f, study["hash"])["index"].tolist())   # all the winner's
    assert runs == set(range(6))


def test_the_folder_lock_refuses_a_second_process_and_is_freed_when_it_ends(tmp_path):
    from fahv.config import ConfigError
    from fahv.sim.results import folder_lock

    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from fahv.sim.results import folder_lock\n"
         f"with folder_lock({str(tmp_path)!r}, 'test holder'):\n"
         "    print('locked', flush=True); time.sleep(30)"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ConfigError, match=r"in use by another fahv process \(test holder, "
                                              r"pid \d+"):
            with folder_lock(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    with folder_lock(tmp_path, "after"):           # a killed holder leaves no stale lock
        with folder_lock(tmp_path):                # re-entrant in one process
            pass


def test_memory_error_is_one_line(tmp_path, monkeypatch):
    import fahv.sim.run as run

    def no_memory(prepared):
        raise MemoryError

    monkeypatch.setattr(run, "run_prepared", no_memory)
    code, stdout, err = _invoke(["simulate", *SHORT, "--out", str(tmp_path / "out")])
    assert code == 2 and "not enough memory" in _one_error(err)
    assert not list((tmp_path / "out").glob("*"))


def test_an_empty_section_is_run_with_a_one_line_warning(tmp_path):
    sc = tmp_path / "sc.toml"
    sc.write_text("duration = 12.0\n[initial_state]\n")
    code, stdout, err = _invoke(["simulate", "--scenario", str(sc)])
    assert code == 0, err
    warned = [ln for ln in err.splitlines() if ln.startswith("warning: ")]
    assert warned == [f"warning: {sc}: section [initial_state] is empty; its defaults are used"]
