"""Monte Carlo robustness studies: seeded draws of the truth model, batch runs, resume, Dask.

Run ``i`` of a study with seed ``S`` uses its own seed ``run_seed = SeedSequence([S, i])``, from
which it draws the coefficient errors (docs/vehicle.md, uncertainty), and as options the
initial-state offsets and the initial adaptive weights; its sensor noise and turbulence are keyed
by (study seed, run index). So every run can be re-simulated on its own
(:meth:`MonteCarloResult.rerun`) and a study's results do not depend on the batch size, the resume
points or the scheduler.

The runs of a batch are integrated in parallel, one thread per core, by the same compiled loop
as a single run (:func:`fahv.sim.loop.integrate_many`). Each finished batch is saved atomically in
``<out>/batches/``; running the same study again continues from what was finished, also with a
different batch size or more runs.

A study folder is kept consistent: a lock refuses a second study in the same folder while one
runs; ``study.json`` says which study the folder holds (checked, and written atomically); every
batch file carries the study's hash, the package version and a checksum of its arrays, and a
batch that does not match (another study's, another version's, edited or damaged) is refused;
the previous study's reports are removed when a changed study starts, leftover temporaries are
swept, and ``manifest.json`` is written last by :func:`write_report`.
"""

from __future__ import annotations

import hashlib
import json
import math
import socket
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from fahv.config import ConfigError, check_int, check_range, show, to_mapping
from fahv.control.settings import ControllerSettings
from fahv.sim import loop as lp
from fahv.sim.profiles import RealismProfile, load_profile
from fahv.sim.requirements import (Requirements, check_requirements, default_requirements,
                                   failed_names)
from fahv.sim.results import (atomic_write, atomic_write_via, folder_lock, jsonable, md_code,
                              metrics_from_raw, read_manifest, remove_stale, sweep_partial,
                              write_manifest)
from fahv.sim.run import as_controller_block, resolve_inputs, prepare, run_prepared
from fahv.sim.scenario import SEED_MAX, Scenario, _gib, available_memory
from fahv.vehicle.envelope import envelope_message
from fahv.vehicle.eom import STATE_NAMES
from fahv.vehicle.parameters import VehicleParameters
from fahv.vehicle.uncertainty import (UNCERTAINTY_CASES, apply_perturbation, net_direct_lift,
                                      uncertainty_case)

__all__ = ["MonteCarloStudy", "MonteCarloResult", "run_monte_carlo", "run_seed", "write_report",
           "MAX_RUNS", "MAX_BATCH_SIZE", "REPORT_PATTERNS", "load_batch", "check_scheduler"]

#: Diagnostic channels kept for every run (for the error-envelope figure).
TRACE_CHANNELS = ("e_V", "e_h")
#: Most runs of one study, and of one batch.
MAX_RUNS = 1_000_000
MAX_BATCH_SIZE = 10_000
#: Memory one run's record, measures and table row take, bytes (measured: ~8 kB; with margin).
_RUN_RECORD_BYTES = 16 * 1024
#: The files :func:`write_report` writes (removed when a changed study starts in the folder).
REPORT_PATTERNS = ("runs.parquet", "runs.csv", "summary.json", "summary.md",
                   "error_envelope.png", "error_envelope.pdf", "histograms.png", "histograms.pdf",
                   "worst_run_tracking.png", "worst_run_tracking.pdf", "worst_run_states.png",
                   "worst_run_states.pdf")
# per-run arrays of a batch file, and the stamp entries
_RUN_ARRAYS = ("index", "trace_t", "trace", "metrics", "status", "steps", "env_code", "z_final",
               "net_direct_lift")
_STAMP = ("study_hash", "fahv_version", "checksum")
# the study's own files, never removed with its reports
_STUDY_FILES = ("study.json", "batches/")


def run_seed(study_seed: int, index: int) -> int:
    """The seed of run ``index`` of a study seeded ``study_seed`` (independent of batching)."""
    return int(np.random.SeedSequence([study_seed, index]).generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class MonteCarloStudy:
    """What a Monte Carlo study draws and how it runs.

    Attributes
    ----------
    n_runs : int
        Number of runs.
    uncertainty : str
        ``random30`` (each coefficient element its own draw in [-0.3, 0.3]) or a fixed named case.
    seed : int
        Study seed; run ``i`` uses :func:`run_seed` ``(seed, i)``.
    initial_offsets : mapping
        Plant state name -> half-width of a uniform offset added to the initial state
        (e.g. ``{"V": 20.0, "h": 100.0, "alpha": 0.002}``); empty for none.
    random_theta0 : bool
        Draw theta(0) per run (from the run seed) instead of from the scenario's seed.
    trace_dt : float
        Spacing of the stored e_V, e_h traces, s (a multiple of the scenario's dt).
    batch_size : int
        Runs per compiled batch (and per saved file / Dask task).
    """

    n_runs: int = 100
    uncertainty: str = "random30"
    seed: int = 0
    initial_offsets: Mapping[str, float] = field(default_factory=dict)
    random_theta0: bool = False
    trace_dt: float = 0.5
    batch_size: int = 20

    def __post_init__(self) -> None:
        if isinstance(self.n_runs, int) and not isinstance(self.n_runs, bool) and self.n_runs < 1:
            raise ConfigError(f"n_runs = {self.n_runs} must be >= 1")
        check_int("n_runs", self.n_runs, 1, MAX_RUNS)
        if self.uncertainty not in UNCERTAINTY_CASES:
            raise ConfigError(f"uncertainty = {show(self.uncertainty)}; allowed: "
                              f"{list(UNCERTAINTY_CASES)}")
        if isinstance(self.batch_size, int) and not isinstance(self.batch_size, bool) \
                and self.batch_size < 1:
            raise ConfigError(f"batch_size = {self.batch_size} must be >= 1")
        check_int("batch_size", self.batch_size, 1, MAX_BATCH_SIZE)
        if isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed < 0:
            raise ConfigError(f"seed = {self.seed} must be >= 0")
        check_int("seed", self.seed, 0, SEED_MAX)
        if not isinstance(self.random_theta0, bool):
            raise ConfigError(f"random_theta0 must be true or false, got "
                              f"{show(self.random_theta0)}")
        check_range("trace_dt", self.trace_dt, 0.0, 1e5, lo_open=True, unit="s")
        if not isinstance(self.initial_offsets, Mapping):
            raise ConfigError(f"initial_offsets must be a mapping of state name -> half-width, got "
                              f"{show(self.initial_offsets)}")
        for k, v in self.initial_offsets.items():
            if k not in STATE_NAMES:
                raise ConfigError(f"unknown initial-state offset {k!r}; allowed: {list(STATE_NAMES)}")
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0
                    and math.isfinite(v)):
                raise ConfigError(f"initial offset of {k!r} must be a finite number >= 0, got "
                                  f"{show(v)}")


def draw_run(study: MonteCarloStudy, index: int, vehicle: VehicleParameters,
             controller, scenario: Scenario, sizes: tuple[int, ...] | None):
    """The random inputs of one run: (truth parameters, initial offsets, theta0 or None)."""
    rs = run_seed(study.seed, index)
    truth = apply_perturbation(vehicle, uncertainty_case(study.uncertainty, rs))
    rng = np.random.default_rng([rs, 1])
    offsets = {k: float(rng.uniform(-w, w)) for k, w in sorted(study.initial_offsets.items())}
    theta0 = None
    if study.random_theta0:
        if not isinstance(controller, ControllerSettings) or sizes is None:
            raise ConfigError("random_theta0 applies only to the fuzzy backstepping controller")
        theta0 = controller.theta0(rs, sizes)
    return truth, offsets, theta0


def _prepare_run(vehicle, controller, scenario, study, profile, requirements, index, sizes):
    truth, offsets, theta0 = draw_run(study, index, vehicle, controller, scenario, sizes)
    return prepare(vehicle, controller, scenario, profile=profile, truth=truth,
                   initial_offset=offsets, theta0=theta0, requirements=requirements,
                   noise_key=(study.seed, index), check_step=False)


def _run_batch(vehicle, controller, scenario, study, indices, profile=None,
               requirements=None) -> dict[str, np.ndarray]:
    """Integrate the runs ``indices`` as one compiled batch (also the Dask task)."""
    base = prepare(vehicle, controller, scenario, profile=profile, requirements=requirements)
    sizes = getattr(base.controller, "theta_sizes", None)
    runs = [_prepare_run(vehicle, controller, scenario, study, profile, requirements, i, sizes)
            for i in indices]
    sc = scenario
    decim = int(round(study.trace_dt / sc.dt))
    n_out = sc.n_steps // decim + 2
    sel = np.array([base.diag_columns.index(n) for n in TRACE_CHANNELS], dtype=np.int64)
    t0 = time.perf_counter()
    res = lp.integrate_many(base.loop, runs, sc.dt, sc.n_steps, decim, sel, n_out)
    wall = time.perf_counter() - t0
    ndl = np.array([net_direct_lift(r.truth) for r in runs])
    return {"index": np.asarray(indices, dtype=np.int64), **res, "net_direct_lift": ndl,
            "wall": np.array(wall)}


def _checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over the names, dtypes, shapes and bytes of a batch's arrays (not the stamp)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        if name in _STAMP:
            continue
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _savez(path, arrays: dict, study_hash: str) -> None:
    from fahv import __version__

    stamped = dict(arrays)
    stamped["study_hash"] = np.array(study_hash)
    stamped["fahv_version"] = np.array(__version__)
    stamped["checksum"] = np.array(_checksum(arrays))
    with open(path, "wb") as fh:
        np.savez(fh, **stamped)


def load_batch(path: str | Path, study_hash: str) -> dict[str, np.ndarray]:
    """Read a saved batch of a study, refusing one that does not belong to it.

    Parameters
    ----------
    path : path
        The batch file (``batches/batch_<first>_<count>.npz``).
    study_hash : str
        The hash of the study being run.

    Returns
    -------
    dict
        The batch's arrays (``index``, ``metrics``, ``trace`` ...), without the stamp.

    Raises
    ------
    ConfigError
        When the file is unreadable, has no stamp, belongs to another study or another version
        of the package, or was changed after it was written (checksum).
    """
    from fahv import __version__

    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {n: data[n] for n in data.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise ConfigError(f"{path}: not a readable batch file ({exc}); delete it and run the "
                          "study again to recompute its runs") from None
    missing = [k for k in _STAMP + _RUN_ARRAYS if k not in arrays]
    if missing:
        raise ConfigError(f"{path}: not a batch of a fahv study (missing {missing}); delete it or "
                          "use another output folder")
    stamp, version = str(arrays["study_hash"]), str(arrays["fahv_version"])
    if stamp != study_hash:
        raise ConfigError(f"{path} belongs to another study (hash {stamp}, this study "
                          f"{study_hash}); use another output folder, or delete the batches")
    if version != __version__:
        raise ConfigError(f"{path} was written by fahv {version}, this is fahv {__version__}; "
                          "results are not mixed across versions: use another output folder")
    if str(arrays["checksum"]) != _checksum(arrays):
        raise ConfigError(f"{path} was changed after it was written (checksum mismatch); delete "
                          "it to recompute its runs")
    n = arrays["index"].shape
    if len(n) != 1 or any(arrays[k].shape[:1] != n for k in _RUN_ARRAYS):
        raise ConfigError(f"{path}: inconsistent batch arrays; delete it to recompute its runs")
    return {k: v for k, v in arrays.items() if k not in _STAMP}


def _study_hash(vehicle, controller, scenario, study, profile, requirements) -> str:
    """Hash of everything that decides a study's results (not the number of runs or the batch
    size: run i is the same in any study that has it)."""
    blob = json.dumps(jsonable({
        "vehicle": vehicle.as_dict(), "controller": as_controller_block(controller).describe(),
        "scenario": to_mapping(scenario), "profile": to_mapping(profile),
        "requirements": [to_mapping(r) for r in requirements.items],
        "study": {k: v for k, v in to_mapping(study).items()
                  if k not in ("n_runs", "batch_size")},
    }), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _read_study_json(meta: Path) -> dict | None:
    if not meta.exists():
        return None
    try:
        old = json.loads(meta.read_bytes())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{meta}: unreadable study description ({exc}); the folder's study is "
                          "unknown: use another output folder or delete this one") from None
    if not isinstance(old, dict) or not isinstance(old.get("hash"), str):
        raise ConfigError(f"{meta}: not a study description (no 'hash'); use another output "
                          "folder or delete this one")
    return old


def _check_memory(study: MonteCarloStudy, scenario: Scenario) -> None:
    """Refuse a study whose traces and per-run records would not fit in memory."""
    decim = max(1, int(round(study.trace_dt / scenario.dt)))
    samples = scenario.n_steps // decim + 2
    need = study.n_runs * (samples * (1 + len(TRACE_CHANNELS)) * 8 * 2 + _RUN_RECORD_BYTES)
    avail = available_memory()
    if need > 0.5 * avail:
        raise ConfigError(
            f"n_runs = {study.n_runs} runs of {scenario.duration:g} s (traces every "
            f"{study.trace_dt:g} s) need about {_gib(need)} of memory for their records and "
            f"traces, more than half of the {_gib(avail)} available; run fewer runs per study")


def check_scheduler(address: str, timeout: float = 3.0) -> str:
    """Check that a Dask scheduler address is well formed and answers within ``timeout`` s.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (or ``host:port``); other schemes (``inproc://``, ``ucx://``) are
        passed through unchecked.
    timeout : float
        Seconds to wait for the connection.

    Returns
    -------
    str
        The address.

    Raises
    ------
    ConfigError
        For a malformed address or a scheduler that cannot be reached (refused, unknown host,
        timed out), the message naming the address; or when Dask is not installed.
    """
    _dask_client_class()
    if not isinstance(address, str) or not address.strip():
        raise ConfigError(f"scheduler must be an address like tcp://host:8786, got {show(address)}")
    address = address.strip()
    scheme, _, rest = address.rpartition("://")
    if scheme in ("", "tcp", "tls"):
        host, _, port = rest.rpartition(":")
        host = host.strip("[]")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ConfigError(f"scheduler address {address!r} must be host:port, e.g. "
                              "tcp://127.0.0.1:8786")
        try:
            with socket.create_connection((host, int(port)), timeout=timeout):
                pass
        except OSError as exc:
            reason = getattr(exc, "strerror", None) or str(exc) or "timed out"
            raise ConfigError(f"cannot reach the Dask scheduler at {address}: {reason}") from None
    return address


#: The error of a Dask scheduler asked for without Dask installed.
NO_DASK = ("--scheduler needs Dask, an optional extra of fahv: pip install 'fahv[dask]' "
           "(or leave --scheduler out to run on this machine)")


def _dask_client_class():
    """``dask.distributed.Client``, or a one-line :class:`ConfigError` when Dask is missing."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError(NO_DASK) from None
    return Client


def _connect(scheduler, timeout: float = 3.0):
    """A Dask client for an address (checked to be reachable within ``timeout`` s) or as given."""
    Client = _dask_client_class()
    if isinstance(scheduler, Client):
        return scheduler, False
    address = check_scheduler(scheduler, timeout)
    try:
        return Client(address, timeout=max(timeout, 10.0)), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None


def _plan(missing: list[int], batch_size: int) -> list[list[int]]:
    """Batches of at most ``batch_size`` consecutive missing run indices."""
    batches: list[list[int]] = []
    for i in missing:
        if batches and batches[-1][-1] == i - 1 and len(batches[-1]) < batch_size:
            batches[-1].append(i)
        else:
            batches.append([i])
    return batches


def _split(batch: dict) -> dict[int, dict]:
    """Per-run rows of a batch, by run index."""
    wall = float(batch.get("wall", np.nan)) / max(len(batch["index"]), 1)
    out = {}
    for k, i in enumerate(batch["index"]):
        out[int(i)] = {**{n: batch[n][k] for n in _RUN_ARRAYS}, "wall": wall}
    return out


def _stack(rows: list[dict]) -> dict:
    """Per-run rows back into one batch-shaped dict."""
    return {n: np.stack([r[n] for r in rows]) for n in _RUN_ARRAYS}


@dataclass
class MonteCarloResult:
    """Per-run measures, traces and the study configuration.

    Attributes
    ----------
    runs : list of dict
        One record per run: ``run``, ``run_seed``, ``status``, ``message``, every measure,
        ``net_direct_lift``, ``success`` (every requirement met) and ``failed_requirements``.
    trace_t : ndarray (samples,)
        Times of the stored traces.
    traces : dict
        ``"e_V"``, ``"e_h"`` -> (runs, samples) arrays (NaN after a stopped run's end).
    wall_time : float
        Wall time of the call that returned this result (s; near 0 when everything was resumed).
    compute_time : float
        Integration wall time summed over all batches, including resumed ones (s).
    """

    runs: list
    trace_t: np.ndarray
    traces: dict
    study: MonteCarloStudy
    vehicle: VehicleParameters
    controller: Any
    scenario: Scenario
    profile: RealismProfile | None = None
    requirements: Requirements | None = None
    wall_time: float = math.nan
    compute_time: float = math.nan
    out_dir: Path | None = None

    def to_dataframe(self):
        """The per-run table as a pandas DataFrame (one row per run)."""
        import pandas as pd

        return pd.DataFrame(self.runs)

    @property
    def success_rate(self) -> float:
        return float(np.mean([r["success"] for r in self.runs]))

    def summary(self) -> dict:
        """Success rate and percentiles (min, 5, 50, 95, max) of each measure."""
        df = self.to_dataframe()
        out: dict[str, Any] = {"n_runs": len(df), "success_rate": self.success_rate,
                               "completed_rate": float(np.mean(df["status"] == "completed")),
                               "percentiles": {}}
        for col in df.columns:
            if col in ("run", "run_seed") or df[col].dtype.kind not in "fi":
                continue
            v = df[col].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                out["percentiles"][col] = dict(zip(("min", "p5", "p50", "p95", "max"),
                                                   map(float, np.percentile(v, [0, 5, 50, 95, 100]))))
        out["failed_requirements"] = {}
        for r in self.runs:
            for name in r["failed_requirements"]:
                out["failed_requirements"][name] = out["failed_requirements"].get(name, 0) + 1
        ndl = df["net_direct_lift"].to_numpy()
        out["net_direct_lift_positive_rate"] = float(np.mean(ndl > 0))
        return out

    def worst_run(self) -> int:
        """Index of the worst run: stopped runs first, then the largest ratio of a tracking
        measure to its requirement's limit."""
        return int(max(self.runs, key=lambda r: _severity(r, self.requirements))["run"])

    def rerun(self, index: int, **scenario_changes):
        """Re-simulate run ``index`` alone with full time histories (same draws, same noise)."""
        sc = self.scenario.replace(**scenario_changes) if scenario_changes else self.scenario
        base = prepare(self.vehicle, self.controller, sc, profile=self.profile,
                       requirements=self.requirements)
        run = _prepare_run(self.vehicle, self.controller, sc, self.study, self.profile,
                           self.requirements, index, getattr(base.controller, "theta_sizes", None))
        return run_prepared(run)


TRACKING_MEASURES = ("max_abs_e_h_settled", "max_abs_e_V_settled", "max_abs_e_h", "max_abs_e_V")


def _severity(r: dict, requirements: Requirements | None):
    """Sort key of a run's badness: stopped first (earliest stop worst), then the largest ratio of
    a tracking measure to its requirement's limit."""
    if r["status"] != "completed":
        return (1, -r["simulated_time"])
    reqs = requirements or default_requirements()
    ratios = [r[q.measure] / q.max for q in reqs.items
              if q.measure in TRACKING_MEASURES and q.max]
    return (0, max(ratios) if ratios else 0.0)


def _records(batch: dict, study: MonteCarloStudy, scenario: Scenario,
             requirements: Requirements) -> list[dict]:
    recs = []
    for k, i in enumerate(batch["index"]):
        st = int(batch["status"][k])
        m = metrics_from_raw(batch["metrics"][k], scenario.dt, None, st)
        trace = batch["trace"][k]
        finite = np.isfinite(batch["trace_t"][k])
        if finite.any():
            last = np.flatnonzero(finite)[-1]
            m["final_e_V"] = float(trace[last, 0])
            m["final_e_h"] = float(trace[last, 1])
        msg = ""
        if st != lp.STATUS_OK:
            t_stop = int(batch["steps"][k]) * scenario.dt
            what = envelope_message(int(batch["env_code"][k])) if st == lp.STATUS_ENVELOPE \
                else "non-finite value (MonteCarloResult.rerun names the quantity)"
            msg = f"stopped at t = {t_stop:.3f} s: {what}"
        checked = check_requirements(m, study.uncertainty, requirements)
        rec = {"run": int(i), "run_seed": run_seed(study.seed, int(i)), "message": msg,
               "net_direct_lift": float(batch["net_direct_lift"][k])}
        rec.update(m)
        rec["failed_requirements"] = failed_names(checked)
        rec["success"] = not rec["failed_requirements"]
        recs.append(rec)
    return recs


def run_monte_carlo(n_runs: int = 100, *, uncertainty: str = "random30", seed: int = 0,
                    vehicle: VehicleParameters | str | None = None,
                    controller: ControllerSettings | str | None = None,
                    scenario: Scenario | str | None = None,
                    profile: RealismProfile | str | None = None,
                    requirements: Requirements | None = None,
                    initial_offsets: Mapping[str, float] | None = None,
                    random_theta0: bool = False, batch_size: int = 20, trace_dt: float = 0.5,
                    out_dir: str | Path | None = None, scheduler: str | Any | None = None,
                    progress: bool | Callable[[int, int], None] = True,
                    dry_run: bool = False) -> MonteCarloResult | None:
    """Run a Monte Carlo robustness study of the closed loop.

    Parameters
    ----------
    n_runs : int
        Number of runs.
    uncertainty : str
        ``random30`` (default) or a fixed named case (then only the offsets/theta0 vary).
    seed : int
        Study seed.
    vehicle : VehicleParameters or path, optional
        Nominal parameter set (default: the shipped set), as for :func:`fahv.sim.simulate`.
    controller : ControllerSettings, preset name or path, optional
        Default: the ``default`` preset.
    scenario : Scenario, ``"paper"`` or path, optional
        Default: the paper scenario (its uncertainty is replaced by the study's draws).
    profile : RealismProfile, ``"ideal"``, ``"realistic"`` or path, optional
        Realism profile (default: the scenario's); noise is keyed by (seed, run index).
    requirements : Requirements, optional
        What success means (default: the shipped requirements).
    initial_offsets : mapping, optional
        State name -> half-width of a uniform initial offset.
    random_theta0 : bool
        Draw the initial adaptive weights per run.
    batch_size : int
        Runs per compiled batch / saved file / Dask task.
    trace_dt : float
        Spacing of the stored e_V, e_h traces (s).
    out_dir : path, optional
        Where finished batches are kept; a second call with the same study continues from them.
        Without it nothing is saved and nothing is resumed.
    scheduler : str or dask.distributed.Client, optional
        Address of a Dask scheduler (or a client): batches run as Dask tasks there. Default: the
        local machine.
    progress : bool or callable
        A rich progress bar with ETA on stderr (``True``), none (``False``) or
        ``callback(done, total)``.
    dry_run : bool
        Only check every input (and that the scheduler answers); compute and write nothing and
        return None.

    Returns
    -------
    MonteCarloResult or None
        The study (None for a dry run).

    Raises
    ------
    ConfigError
        For any invalid input, a study too large for the memory, an unreachable scheduler, and a
        study folder that holds another study, is in use, or holds a batch that does not match.
    """
    offsets = {} if initial_offsets is None else (
        dict(initial_offsets) if isinstance(initial_offsets, Mapping) else initial_offsets)
    study = MonteCarloStudy(n_runs=n_runs, uncertainty=uncertainty, seed=seed,
                            initial_offsets=offsets, random_theta0=random_theta0,
                            trace_dt=trace_dt, batch_size=batch_size)
    vehicle, controller, scenario = resolve_inputs(vehicle, controller, scenario)
    prof = load_profile(profile if profile is not None else scenario.profile)
    prof = prof.with_overrides(scenario.profile_overrides)
    scenario = scenario.replace(profile_overrides={})
    requirements = requirements or default_requirements()
    ratio = study.trace_dt / scenario.dt
    if abs(ratio - round(ratio)) > 1e-9 * ratio or ratio < 1:
        raise ConfigError(f"trace_dt = {trace_dt} must be a whole multiple of dt = {scenario.dt}")
    if study.trace_dt > scenario.duration:
        raise ConfigError(f"trace_dt = {trace_dt} s must be at most the duration "
                          f"{scenario.duration} s")
    _check_memory(study, scenario)
    prepare(vehicle, controller, scenario, profile=prof, requirements=requirements)  # checks
    if scheduler is not None and not (isinstance(scheduler, str) or hasattr(scheduler, "submit")):
        raise ConfigError(f"scheduler must be an address or a dask.distributed Client, got "
                          f"{type(scheduler).__name__}")
    if dry_run:
        if isinstance(scheduler, str):
            check_scheduler(scheduler)
        return None
    h = _study_hash(vehicle, controller, scenario, study, prof, requirements)
    if out_dir is None:
        return _run_study(study, vehicle, controller, scenario, prof, requirements, h, None,
                          scheduler, progress)
    out = Path(out_dir)
    with folder_lock(out, "fahv montecarlo"):
        return _run_study(study, vehicle, controller, scenario, prof, requirements, h, out,
                          scheduler, progress)


def _open_folder(out: Path, study: MonteCarloStudy, h: str, vehicle, controller, scenario,
                 prof) -> dict[int, dict]:
    """Check a study folder (under its lock) and return the runs already finished there."""
    from fahv import __version__

    bdir = out / "batches"
    bdir.mkdir(parents=True, exist_ok=True)
    sweep_partial(out)
    meta = out / "study.json"
    old = _read_study_json(meta)
    if old is not None and old.get("hash") != h:
        raise ConfigError(
            f"{out} holds a different study (hash {old.get('hash')} != {h}); use a new "
            "--out folder or delete it to start again")
    done: dict[int, dict] = {}
    for f in sorted(bdir.glob("batch_*.npz")):
        for i, row in _split(load_batch(f, h)).items():
            done.setdefault(i, row)
    if old is None or old.get("n_runs") != study.n_runs:
        remove_stale(out, REPORT_PATTERNS, owner="fahv montecarlo", keep=_STUDY_FILES)
    with atomic_write(meta, "w") as fh:
        json.dump(jsonable({"hash": h, "n_runs": study.n_runs, "fahv_version": __version__,
                            "study": to_mapping(study),
                            "controller": as_controller_block(controller).describe(),
                            "scenario": to_mapping(scenario), "profile": to_mapping(prof),
                            "vehicle": vehicle.name}), fh, indent=2)
    return done


class _ProgressBar:
    """A rich progress bar of finished runs, with rate and time left, on stderr."""

    def __init__(self, total: int, done: int) -> None:
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                   TimeElapsedColumn, TimeRemainingColumn)

        self._progress = Progress(TextColumn("Monte Carlo:"), BarColumn(), MofNCompleteColumn(),
                                  TextColumn("runs"), TimeElapsedColumn(), TimeRemainingColumn(),
                                  console=Console(stderr=True), transient=False)
        self._task = self._progress.add_task("runs", total=total, completed=done)
        self._progress.start()

    def advance(self, n: int) -> None:
        """Count ``n`` more finished runs."""
        self._progress.advance(self._task, n)

    def close(self) -> None:
        """Stop drawing the bar (it stays on the terminal)."""
        self._progress.stop()


def _run_study(study, vehicle, controller, scenario, prof, requirements, h, out, scheduler,
               progress) -> MonteCarloResult:
    n_runs = study.n_runs
    done = _open_folder(out, study, h, vehicle, controller, scenario, prof) if out else {}
    bdir = out / "batches" if out is not None else None
    missing = [i for i in range(n_runs) if i not in done]
    todo = _plan(missing, study.batch_size)
    bar = None
    n_done = n_runs - len(missing)
    if progress is True:
        bar = _ProgressBar(n_runs, n_done)
    cb = progress if callable(progress) else None

    def _finish(idx, res):
        nonlocal n_done
        if bdir is not None:
            f = bdir / f"batch_{idx[0]:06d}_{len(idx):04d}.npz"
            atomic_write_via(f, lambda tmp: _savez(tmp, res, h))
        done.update(_split(res))
        n_done += len(idx)
        if bar is not None:
            bar.advance(len(idx))
        if cb is not None:
            cb(n_done, n_runs)

    t0 = time.perf_counter()
    try:
        if not todo:
            pass
        elif scheduler is None:
            for idx in todo:
                _finish(idx, _run_batch(vehicle, controller, scenario, study, idx, prof,
                                        requirements))
        else:
            from dask.distributed import as_completed

            client, own = _connect(scheduler)
            futs = {}
            try:
                futs = {client.submit(_run_batch, vehicle, controller, scenario, study, idx,
                                      prof, requirements, pure=False,
                                      key=f"fahv-mc-{idx[0]}-{time.time_ns()}"): k
                        for k, idx in enumerate(todo)}
                for fut in as_completed(futs):
                    _finish(todo[futs[fut]], fut.result())
            finally:
                for fut in futs:
                    fut.cancel()
                if own:
                    client.close()
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0

    rows = [done[i] for i in range(n_runs)]
    res = _stack(rows)
    runs = _records(res, study, scenario, requirements)
    traces = {n: res["trace"][:, :, j] for j, n in enumerate(TRACE_CHANNELS)}
    counts = np.isfinite(res["trace_t"]).sum(axis=1)
    trace_t = res["trace_t"][int(np.argmax(counts))]
    return MonteCarloResult(runs=runs, trace_t=trace_t, traces=traces, study=study,
                            vehicle=vehicle, controller=controller, scenario=scenario,
                            profile=prof, requirements=requirements, wall_time=wall,
                            compute_time=float(sum(float(r["wall"]) for r in rows)),
                            out_dir=out)


def write_report(result: MonteCarloResult, out_dir: str | Path, *, worst_history: bool = True
                 ) -> list[Path]:
    """Per-run table (Parquet, CSV), summary (JSON, Markdown), figures and manifest of a study.

    The previous report's files are removed first (a figure the new report does not draw does
    not survive from an older one), every file is written atomically, and ``manifest.json``
    (every file of the folder's study with its size and checksum) is written last.

    Parameters
    ----------
    result : MonteCarloResult
        The study.
    out_dir : path
        The study folder (locked while the report is written).
    worst_history : bool
        Re-simulate the worst run and draw its time histories.

    Returns
    -------
    list of Path
        The report files.
    """
    out = Path(out_dir)
    with folder_lock(out, "fahv montecarlo report"):
        sweep_partial(out, recursive=False)
        remove_stale(out, REPORT_PATTERNS, owner="fahv montecarlo", keep=_STUDY_FILES)
        files = _write_report(result, out, worst_history)
        study = [out / "study.json"] if (out / "study.json").exists() else []
        batches = sorted((out / "batches").glob("batch_*.npz")) \
            if result.out_dir is not None and Path(result.out_dir).resolve() == out.resolve() \
            else []
        write_manifest(out, study + batches + files, written_by="fahv montecarlo",
                       n_runs=len(result.runs), seed=result.study.seed,
                       uncertainty=result.study.uncertainty)
    return files


def _write_report(result: MonteCarloResult, out: Path, worst_history: bool) -> list[Path]:
    from fahv.plots import (figure_error_envelope, figure_histograms, figure_states,
                            figure_tracking, save_figure)

    files: list[Path] = []
    df = result.to_dataframe()
    df_out = df.copy()
    df_out["failed_requirements"] = df_out["failed_requirements"].map(lambda v: "; ".join(v))
    atomic_write_via(out / "runs.parquet", lambda tmp: df_out.to_parquet(tmp, index=False))
    atomic_write_via(out / "runs.csv", lambda tmp: df_out.to_csv(tmp, index=False))
    files += [out / "runs.parquet", out / "runs.csv"]
    summ = result.summary()
    summ["wall_time"] = result.wall_time
    summ["compute_time"] = result.compute_time
    summ["worst_run"] = result.worst_run()
    summ["study"] = to_mapping(result.study)
    summ["controller"] = result.controller.name
    summ["scenario"] = result.scenario.name
    summ["profile"] = result.profile.name if result.profile else "ideal"
    summ["requirements"] = result.requirements.name if result.requirements else ""
    summ["model_data"] = ("public curve fit with SUBSTITUTE canard and flexible-coupling "
                          "coefficients (docs/provenance.md)")
    with atomic_write(out / "summary.json", "w") as fh:
        json.dump(jsonable(summ), fh, indent=2)
    lines = [f"# Monte Carlo study: {len(df)} runs, uncertainty {result.study.uncertainty}, "
             f"seed {result.study.seed}", "",
             f"Controller {md_code(result.controller.name)}, scenario "
             f"{md_code(result.scenario.name)}, realism profile {md_code(summ['profile'])}. "
             "Model data: public curve fit with **substitute** canard and flexible-coupling "
             "coefficients.", "",
             f"- success rate (every requirement of {md_code(summ['requirements'])} met): "
             f"{100 * summ['success_rate']:.1f} %",
             f"- completed inside the envelope: {100 * summ['completed_rate']:.1f} %",
             f"- runs with net direct lift CL_de + k_ec CL_dc > 0: "
             f"{100 * summ['net_direct_lift_positive_rate']:.1f} %",
             f"- worst run: {summ['worst_run']}",
             f"- integration time summed over batches: {result.compute_time:.1f} s "
             f"(this call: {result.wall_time:.1f} s)", "",
             "Angles in the table below are in degrees (rad in summary.json).", ""]
    if summ["failed_requirements"]:
        lines += ["Requirements missed (runs): " + ", ".join(
            f"{md_code(k)}: {v}" for k, v in summ["failed_requirements"].items()), ""]
    lines += ["| measure | min | 5 % | 50 % | 95 % | max |", "|---|---|---|---|---|---|"]
    angles = ("alpha", "gamma", "delta_e", "q_")
    for name, p in summ["percentiles"].items():
        is_angle = name.startswith(angles) or "alpha_error" in name or "gamma_error" in name
        sc, label = (180 / math.pi, f"{name} (deg)") if is_angle else (1.0, name)
        lines.append(f"| {label} | " + " | ".join(f"{p[k] * sc:.4g}" for k in
                                                ("min", "p5", "p50", "p95", "max")) + " |")
    with atomic_write(out / "summary.md", "w") as fh:
        fh.write("\n".join(lines) + "\n")
    files += [out / "summary.json", out / "summary.md"]

    worst = result.worst_run()
    completed = (df["status"] == "completed").to_numpy()
    rows = np.flatnonzero(completed)
    if rows.size:
        # the envelope of the runs that flew the whole scenario; stopped runs are counted in the title
        scores = [_severity(result.runs[i], result.requirements)[1] for i in rows]
        k = int(np.argmax(scores))
        files += save_figure(figure_error_envelope(
            result.trace_t, result.traces["e_V"][rows], result.traces["e_h"][rows], worst=k,
            worst_label=f"worst completed run ({int(rows[k])})",
            title=f"{rows.size} completed runs ({len(df) - rows.size} left the envelope, not shown)"),
            out / "error_envelope")
    reqs = (result.requirements or default_requirements()).applicable(result.study.uncertainty)
    cols, limits = {}, {}
    for q in reqs:
        if q.max is None or q.measure not in df.columns:
            continue
        label = f"{q.name} ({q.unit})" if q.unit else q.name
        cols[label] = df[q.measure]
        limits[label] = q.max
    files += save_figure(figure_histograms(cols, limits=limits), out / "histograms")
    if worst_history:
        r = result.rerun(worst)
        title = f"worst run {worst} ({r.status})"
        files += save_figure(figure_tracking({f"run {worst}": r}, title=title),
                             out / "worst_run_tracking")
        files += save_figure(figure_states({f"run {worst}": r}, title=title),
                             out / "worst_run_states")
    return files
