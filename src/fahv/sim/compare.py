"""The comparison bench: controllers side by side on the same flights (``fahv compare``).

Every controller flies

- the **paper scenario** in its three cases (``nominal``, ``plus30``, ``minus30``), with full time
  histories (for the overlay figure);
- the **manoeuvre library** (:func:`fahv.sim.scenario.load_scenario` names, each as shipped);
- the same ``N`` **random30 draws** of the paper scenario, as a Monte Carlo study of
  :mod:`fahv.sim.montecarlo` with the same study seed for every controller. Run ``i`` of every
  controller therefore flies the same truth model (coefficient errors from
  ``run_seed(seed, i)``), the same sensor-noise and turbulence sequences (keyed by
  ``(seed, i)``) and, with the same fuzzy layout and settings, the same initial adaptive weights
  (drawn from the scenario's seed): the draws are **paired**, and controller k and controller j can
  be compared run by run.

Success is judged against the requirements (:mod:`fahv.sim.requirements`); a controller without
observer estimates (``state-feedback``, ``lqr-scheduled``) is not judged on the estimation
requirements, which do not apply to it. A run that leaves the envelope or goes non-finite is
**lost**: it fails every requirement and counts as worst (+inf) in every measure's percentiles.

Outputs (:func:`write_comparison`): one table of measures per controller (median, 95th
percentile, worst; success rate with a seeded bootstrap confidence interval; control effort,
elevator rate, time at a limit, runs lost), paired comparisons (differences with bootstrap
confidence intervals and a Wilcoxon signed-rank test), figures and ``report.md``
(:mod:`fahv.compare_report`). Resumable: the single runs are kept as small files in
``<out>/runs/`` and the draws in the Monte Carlo folders ``<out>/draws/<controller>/``; running
the same comparison again continues from what was finished. ``scheduler`` runs the draws'
batches on a Dask cluster.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import re
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from fahv.config import ConfigError, check_int, to_mapping
from fahv.sim.requirements import Requirements, check_requirements, default_requirements, \
    failed_names

__all__ = ["DEFAULT_CONTROLLERS", "DEFAULT_SCENARIOS", "PAPER_CASES", "MEASURES", "PAIRED_MEASURES",
           "ComparisonResult", "run_comparison", "check_controllers", "write_comparison",
           "controller_requirements",
           "summary_table", "paired_table", "bootstrap_ci", "REPORT_FILES"]

#: The controllers of the default comparison (each a shipped preset).
DEFAULT_CONTROLLERS = ("default", "type1", "nominal-backstepping", "state-feedback",
                       "lqr-scheduled", "robust")
#: The single-run scenarios of the default comparison: the paper scenario (three cases) and the
#: manoeuvre library.
DEFAULT_SCENARIOS = ("paper", "descent", "climb", "climb-decelerating", "descent-accelerating",
                     "paper-prefilters-0.06", "paper-prefilters-0.1")
#: The cases the paper scenario is flown in.
PAPER_CASES = ("nominal", "plus30", "minus30")
#: Requirements on the observer estimates (not applicable to a controller without estimates).
ESTIMATE_MEASURES = ("max_abs_alpha_error_settled_deg", "max_abs_gamma_error_settled_deg")

#: The measures of the table: (column, label, unit, how it is computed from a run's measures).
#: Lower is better for every one; a lost run counts +inf.
MEASURES = (
    ("max_abs_e_h_settled", "max |e_h| after settle", "ft", "max_abs_e_h_settled"),
    ("max_abs_e_V_settled", "max |e_V| after settle", "ft/s", "max_abs_e_V_settled"),
    ("max_abs_e_h", "max |e_h|", "ft", "max_abs_e_h"),
    ("max_abs_e_V", "max |e_V|", "ft/s", "max_abs_e_V"),
    ("rms_e_h", "RMS e_h", "ft", "rms_e_h"),
    ("rms_e_V", "RMS e_V", "ft/s", "rms_e_V"),
    ("delta_e_travel_deg", "elevator travel (max - min)", "deg", None),
    ("phi_travel", "fuel-ratio travel (max - min)", "1", None),
    ("max_abs_delta_e_rate_deg", "max elevator rate", "deg/s", "max_abs_delta_e_rate_deg"),
    ("rms_delta_e_rate_final_deg", "RMS elevator rate, final window", "deg/s",
     "rms_delta_e_rate_final_deg"),
    ("time_at_position_limit", "time at a position limit (phi or elevator)", "s", None),
    ("time_rate_limit_delta_e", "time at the elevator rate limit", "s", "time_rate_limit_delta_e"),
    ("rms_q_hp_final_deg", "pitch-rate oscillation (RMS, high-pass, final window)", "deg/s",
     "rms_q_hp_final_deg"),
)
#: The measures of the paired comparisons.
PAIRED_MEASURES = ("max_abs_e_h_settled", "max_abs_e_V_settled", "rms_e_h", "rms_e_V",
                   "delta_e_travel_deg", "max_abs_delta_e_rate_deg")
#: The files :func:`write_comparison` writes at the top of the output folder.
REPORT_FILES = ("report.md", "summary.json", "measures.csv", "measures.parquet", "runs.csv",
                "runs.parquet", "paired.csv", "paired.parquet", "overlay_paper.png",
                "distributions.png", "pass_fail.png")
_ROW_KEYS = ("controller", "set", "scenario", "case", "run", "run_seed", "net_direct_lift",
             "status", "message", "success", "failed_requirements")


#: Draws added per controller per round when the comparison has an output folder.
ROUND_SIZE = 100


def _done_draws(res) -> int:
    """Draws a controller's previous round holds (0 before its first)."""
    return 0 if res is None else len(res.runs)


def _slug(name: str) -> str:
    """A file-name-safe form of a controller or scenario name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("._") or "controller"


def controller_requirements(block, requirements: Requirements | None = None) -> Requirements:
    """The requirements a controller is judged against: without the estimation requirements when
    it has no observer estimates (they measure an observer it does not have).

    Parameters
    ----------
    block : ControllerBlock
        The controller.
    requirements : Requirements, optional
        The full set (default: the shipped requirements).

    Returns
    -------
    Requirements
    """
    reqs = requirements or default_requirements()
    if "alpha_hat" in block.estimates and "gamma_hat" in block.estimates:
        return reqs
    items = tuple(r for r in reqs.items if r.measure not in ESTIMATE_MEASURES)
    return replace(reqs, items=items, name=f"{reqs.name} (no estimation requirements)")


def _derived(m: dict) -> dict:
    """The table's derived measures from a run's measures (metrics_from_raw)."""
    out = dict(m)
    out["delta_e_travel_deg"] = math.degrees(m["delta_e_max"] - m["delta_e_min"]) \
        if math.isfinite(m.get("delta_e_max", math.nan) - m.get("delta_e_min", math.nan)) \
        else math.nan
    out["phi_travel"] = m["phi_max"] - m["phi_min"] \
        if math.isfinite(m.get("phi_max", math.nan) - m.get("phi_min", math.nan)) else math.nan
    out["time_at_position_limit"] = m["time_sat_phi"] + m["time_sat_delta_e"]
    return out


def _row(controller, set_name, scenario, case, run, m: dict, checked: list[dict], **extra) -> dict:
    row = {"controller": controller, "set": set_name, "scenario": scenario, "case": case,
           "run": run, "run_seed": extra.get("run_seed", -1),
           "net_direct_lift": extra.get("net_direct_lift", math.nan),
           "status": m["status"], "message": extra.get("message", ""),
           "failed_requirements": failed_names(checked)}
    row["success"] = not row["failed_requirements"]
    d = _derived(m)
    for col, _, _, _ in MEASURES:
        row[col] = float(d.get(col, math.nan))
    return row


# ---------------------------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------------------------

def bootstrap_ci(values: np.ndarray, stat: Callable[[np.ndarray], float], *, n_boot: int = 2000,
                 level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``stat`` over the rows of ``values``.

    Parameters
    ----------
    values : ndarray (n,) or (n, k)
        The sample (rows are resampled together: paired data stay paired).
    stat : callable
        Statistic of a resample (an array of the same kind).
    n_boot : int
        Resamples.
    level : float
        Confidence level.
    seed : int
        Seed of the resampling (the interval is reproducible).

    Returns
    -------
    (lo, hi) : tuple of float
        NaN when the sample is empty.
    """
    values = np.asarray(values)
    n = values.shape[0]
    if n == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_boot, n))
    stats = np.array([stat(values[i]) for i in idx], dtype=float)
    a = (1.0 - level) / 2.0
    return float(np.quantile(stats, a)), float(np.quantile(stats, 1.0 - a))


def _quantile(v: np.ndarray, q: float) -> float:
    """Quantile without interpolation (a lost run's +inf stays +inf instead of becoming NaN)."""
    return float(np.quantile(v, q, method="inverted_cdf")) if v.size else math.nan


def summary_table(rows: list[dict], controllers: Sequence[str], *, n_boot: int = 2000,
                  seed: int = 0):
    """The table of measures per controller over its random30 draws.

    Parameters
    ----------
    rows : list of dict
        Every run's row (:attr:`ComparisonResult.rows`); only ``set == "draws"`` rows count.
    controllers : sequence of str
        Controllers, in table order.
    n_boot : int
        Bootstrap resamples of the success-rate interval.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    pandas.DataFrame
        One row per controller: ``n_draws``, ``runs_lost``, ``success_rate`` and its
        ``success_ci_lo``/``success_ci_hi``, ``single_runs_passed``/``single_runs`` (paper cases
        and library), and ``<measure>_median``, ``_p95``, ``_worst`` for every
        :data:`MEASURES` column (lost runs count +inf).
    """
    import pandas as pd

    out = []
    for k, c in enumerate(controllers):
        d = [r for r in rows if r["controller"] == c and r["set"] == "draws"]
        s = [r for r in rows if r["controller"] == c and r["set"] != "draws"]
        ok = np.array([r["success"] for r in d], dtype=float)
        lost = np.array([r["status"] != "completed" for r in d])
        lo, hi = bootstrap_ci(ok, np.mean, n_boot=n_boot, seed=seed + 1000 * k + 1)
        rec = {"controller": c, "n_draws": len(d), "runs_lost": int(lost.sum()),
               "success_rate": float(ok.mean()) if ok.size else math.nan,
               "success_ci_lo": lo, "success_ci_hi": hi,
               "single_runs": len(s), "single_runs_passed": int(sum(r["success"] for r in s)),
               "single_runs_lost": int(sum(r["status"] != "completed" for r in s))}
        for col, _, _, _ in MEASURES:
            v = np.array([r[col] for r in d], dtype=float)
            v[lost] = np.inf
            v = v[~np.isnan(v)]
            rec[f"{col}_median"] = _quantile(v, 0.5)
            rec[f"{col}_p95"] = _quantile(v, 0.95)
            rec[f"{col}_worst"] = float(v.max()) if v.size else math.nan
        out.append(rec)
    return pd.DataFrame(out)


def paired_table(rows: list[dict], controllers: Sequence[str], *,
                 pairs: Sequence[tuple[str, str]] | None = None, n_boot: int = 2000,
                 seed: int = 0):
    """Paired comparisons over the draws: controller a minus controller b, run by run.

    For each pair and each :data:`PAIRED_MEASURES` measure, over the draws both completed: the
    median of the differences with a bootstrap interval, the median ratio a/b with a bootstrap
    interval, the share of draws where a is better, and the Wilcoxon signed-rank test
    (:func:`scipy.stats.wilcoxon`, two-sided). For success (every requirement met, lost runs
    included): the difference of the success rates with a paired bootstrap interval and the
    counts of draws only a or only b passed.

    Parameters
    ----------
    rows : list of dict
        Every run's row.
    controllers : sequence of str
        Controllers; the pairs default to every pair (a before b in this order).
    pairs : sequence of (a, b), optional
        The pairs to compare.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Seed of the bootstrap.

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd
    from scipy.stats import wilcoxon

    draws = {c: {r["run"]: r for r in rows if r["controller"] == c and r["set"] == "draws"}
             for c in controllers}
    if pairs is None:
        pairs = [(a, b) for i, a in enumerate(controllers) for b in controllers[i + 1:]]
    out = []
    for p, (a, b) in enumerate(pairs):
        common = sorted(set(draws[a]) & set(draws[b]))
        ra = [draws[a][i] for i in common]
        rb = [draws[b][i] for i in common]
        sa = np.array([r["success"] for r in ra], dtype=float)
        sb = np.array([r["success"] for r in rb], dtype=float)
        both = np.column_stack([sa, sb]) if common else np.zeros((0, 2))
        lo, hi = bootstrap_ci(both, lambda x: x[:, 0].mean() - x[:, 1].mean(), n_boot=n_boot,
                              seed=seed + 7919 * p + 3)
        out.append({"a": a, "b": b, "measure": "success", "n_pairs": len(common),
                    "a_value": float(sa.mean()) if common else math.nan,
                    "b_value": float(sb.mean()) if common else math.nan,
                    "difference": float(sa.mean() - sb.mean()) if common else math.nan,
                    "diff_ci_lo": lo, "diff_ci_hi": hi,
                    "only_a_passed": int(((sa == 1) & (sb == 0)).sum()),
                    "only_b_passed": int(((sa == 0) & (sb == 1)).sum())})
        done = [(x, y) for x, y in zip(ra, rb)
                if x["status"] == "completed" and y["status"] == "completed"]
        for q, col in enumerate(PAIRED_MEASURES):
            va = np.array([x[col] for x, _ in done], dtype=float)
            vb = np.array([y[col] for _, y in done], dtype=float)
            keep = np.isfinite(va) & np.isfinite(vb)
            va, vb = va[keep], vb[keep]
            d = va - vb
            rec = {"a": a, "b": b, "measure": col, "n_pairs": int(d.size),
                   "a_value": float(np.median(va)) if d.size else math.nan,
                   "b_value": float(np.median(vb)) if d.size else math.nan,
                   "difference": float(np.median(d)) if d.size else math.nan}
            s = seed + 7919 * p + 31 * q + 5
            rec["diff_ci_lo"], rec["diff_ci_hi"] = bootstrap_ci(d, np.median, n_boot=n_boot,
                                                                seed=s)
            pos = (va > 0) & (vb > 0)
            ratio = va[pos] / vb[pos]
            rec["median_ratio"] = float(np.median(ratio)) if ratio.size else math.nan
            rec["ratio_ci_lo"], rec["ratio_ci_hi"] = bootstrap_ci(ratio, np.median,
                                                                  n_boot=n_boot, seed=s + 1)
            rec["a_better_share"] = float(np.mean(d < 0)) if d.size else math.nan
            if d.size and np.any(d != 0):
                w = wilcoxon(va, vb, alternative="two-sided")
                rec["wilcoxon_statistic"] = float(w.statistic)
                rec["wilcoxon_p"] = float(w.pvalue)
            else:
                rec["wilcoxon_statistic"] = math.nan
                rec["wilcoxon_p"] = math.nan
            out.append(rec)
    return pd.DataFrame(out)


# ---------------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------------

@dataclass
class ComparisonResult:
    """Everything a comparison produced.

    Attributes
    ----------
    controllers : tuple of str
        The controllers, in the order given.
    rows : list of dict
        One row per run: ``controller``, ``set`` (``paper``, ``library`` or ``draws``),
        ``scenario``, ``case``, ``run`` (draw index, -1 for a single run), ``run_seed``,
        ``net_direct_lift``, ``status``, ``message``, ``success``, ``failed_requirements`` and
        every :data:`MEASURES` column.
    traces : dict
        ``(controller, case) -> {signal: array}`` of the paper scenario's runs (t, e_h, e_V, h, V,
        alpha, delta_e, phi).
    draws : dict
        ``controller -> MonteCarloResult`` of the random30 draws.
    requirements : dict
        ``controller -> Requirements`` it is judged against.
    settings : dict
        The comparison's inputs (seed, runs, profile, scenarios, duration).
    wall_time : float
        Wall time of the call, s.
    """

    controllers: tuple
    rows: list
    traces: dict
    draws: dict
    requirements: dict
    settings: dict
    wall_time: float = math.nan
    timings: dict = field(default_factory=dict)

    def to_dataframe(self):
        """Every run as a pandas DataFrame (``failed_requirements`` joined by ``"; "``)."""
        import pandas as pd

        df = pd.DataFrame(self.rows)
        if len(df):
            df["failed_requirements"] = df["failed_requirements"].map(lambda v: "; ".join(v))
        return df

    def summary(self, n_boot: int = 2000):
        """:func:`summary_table` of this comparison (bootstrap seeded by the comparison's seed).

        Parameters
        ----------
        n_boot : int
            Bootstrap resamples of the success-rate intervals.
        """
        return summary_table(self.rows, self.controllers, n_boot=n_boot,
                             seed=self.settings["seed"])

    def paired(self, pairs=None, n_boot: int = 2000):
        """:func:`paired_table` of this comparison.

        Parameters
        ----------
        pairs : sequence of (a, b), optional
            The pairs (default: every pair of controllers).
        n_boot : int
            Bootstrap resamples.
        """
        return paired_table(self.rows, self.controllers, pairs=pairs, n_boot=n_boot,
                            seed=self.settings["seed"])


TRACE_SIGNALS = ("e_h", "e_V", "h", "V", "alpha", "delta_e", "phi")


def _single_tasks(scenarios, duration) -> list[tuple[str, str, Any]]:
    """(set, label, Scenario) of the single runs."""
    from fahv.sim.scenario import load_scenario

    tasks = []
    for name in scenarios:
        sc = load_scenario(name)
        if duration is not None:
            sc = sc.replace(duration=float(duration))
        if name == "paper":
            tasks += [("paper", case, sc.replace(uncertainty=case)) for case in PAPER_CASES]
        else:
            tasks.append(("library", sc.uncertainty, sc))
    return tasks


def _hash(*parts) -> str:
    from fahv import __version__
    from fahv.sim.results import jsonable

    blob = json.dumps(jsonable([__version__, *parts]), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def check_controllers(controllers: Sequence[str]) -> list[str]:
    """Check a list of controllers to compare (known presets or settings files, each once).

    Parameters
    ----------
    controllers : sequence of str
        Preset names or settings files.

    Returns
    -------
    list of str
        The names.

    Raises
    ------
    ConfigError
        For an empty list, a repeated name or an unknown controller (the message lists the
        shipped presets).
    """
    return _resolve_controllers(controllers)[0]


def _resolve_controllers(controllers):
    from fahv.sim.run import as_controller_block, resolve_inputs

    if isinstance(controllers, str):
        controllers = [controllers]
    names = [str(c) for c in controllers]
    if not names:
        raise ConfigError("--controllers: give at least one controller")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"--controllers: {dup} given more than once; give each controller once")
    specs = {}
    for n in names:
        try:
            _, spec, _ = resolve_inputs(None, n, None)
        except ConfigError as exc:
            from fahv.control.presets import block_preset_names
            from fahv.control.settings import PRESETS

            raise ConfigError(f"--controllers: {exc}; shipped presets: "
                              f"{sorted(set(PRESETS) | set(block_preset_names()))}") from None
        specs[n] = spec
    blocks = {n: as_controller_block(s) for n, s in specs.items()}
    return names, specs, blocks


class _Progress:
    """A rich progress bar of finished runs over the whole comparison (or a callback)."""

    def __init__(self, total: int, progress) -> None:
        self.total = total
        self.done = 0
        self.cb = progress if callable(progress) else None
        self.bar = None
        if progress is True:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self.bar = Progress(TextColumn("Compare: {task.description}"), BarColumn(),
                                MofNCompleteColumn(), TextColumn("runs"), TimeElapsedColumn(),
                                TimeRemainingColumn(), console=Console(stderr=True))
            self.task = self.bar.add_task("", total=total)
            self.bar.start()

    def advance(self, n: int, what: str = "") -> None:
        """Count ``n`` more finished runs (``what``: the controller being run)."""
        if n <= 0:
            return
        self.done += n
        if self.bar is not None:
            self.bar.update(self.task, advance=n, description=what)
        if self.cb is not None:
            self.cb(self.done, self.total)

    def close(self) -> None:
        """Stop drawing."""
        if self.bar is not None:
            self.bar.stop()


def _run_single(name, block_spec, set_name, case, sc, prof, reqs, vehicle, cache: Path | None):
    """One single run (or its cached result): (row, traces or None)."""
    from fahv.sim.run import prepare, run_prepared

    key = None
    if cache is not None:
        from fahv.sim.run import as_controller_block

        key = _hash(as_controller_block(block_spec).describe(), to_mapping(sc), to_mapping(prof),
                    to_mapping(reqs), vehicle.as_dict() if vehicle is not None else "default")
        f = cache / _slug(name) / f"{_slug(sc.name)}-{case}-{key}.json"
        if f.exists():
            try:
                data = json.loads(f.read_text())
                tr = {k: np.array([np.nan if v is None else v for v in vals], dtype=float)
                      for k, vals in data["traces"].items()} if data.get("traces") else None
                row = data["row"]
                for col in [c for c, _, _, _ in MEASURES] + ["net_direct_lift"]:
                    if row.get(col) is None:     # JSON has no NaN
                        row[col] = math.nan
                return row, tr
            except (OSError, ValueError, KeyError):
                pass     # damaged: run it again
    run = prepare(vehicle, block_spec, sc, profile=prof, requirements=reqs)
    r = run_prepared(run)
    checked = check_requirements(r.metrics, sc.uncertainty, reqs)
    row = _row(name, set_name, sc.name, case, -1, r.metrics, checked, message=r.message)
    traces = None
    if set_name == "paper":
        traces = {"t": r.t}
        for s in TRACE_SIGNALS:
            traces[s] = r[s]
    if cache is not None:
        from fahv.sim.results import atomic_write, jsonable

        f.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(f, "w") as fh:
            json.dump(jsonable({"row": row, "traces": traces}), fh)
    return row, traces


def run_comparison(controllers: Sequence[str] = DEFAULT_CONTROLLERS,
                   scenarios: Sequence[str] = DEFAULT_SCENARIOS, *, n_runs: int = 500,
                   seed: int = 0, profile: str | None = "ideal", out_dir: str | Path | None = None,
                   scheduler: str | Any | None = None, progress: bool | Callable = True,
                   duration: float | None = None, vehicle=None, batch_size: int = 20,
                   requirements: Requirements | None = None,
                   threads: int | None = None) -> ComparisonResult:
    """Fly every controller on the paper cases, the manoeuvre library and N paired random30 draws.

    Parameters
    ----------
    controllers : sequence of str
        Controller presets (or settings files), e.g. :data:`DEFAULT_CONTROLLERS`.
    scenarios : sequence of str
        Single-run scenarios: ``"paper"`` (flown nominal, plus30 and minus30) and shipped scenario
        names or files (flown as given).
    n_runs : int
        Paired random30 draws of the paper scenario per controller (0: none).
    seed : int
        Study seed of the draws (and of the bootstrap).
    profile : str, optional
        Realism profile of every run (``ideal``, ``realistic`` or a file).
    out_dir : path, optional
        Where finished runs are kept (resume); without it nothing is saved or resumed.
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler for the draws' batches.
    progress : bool or callable
        A progress bar on stderr (``True``), none, or ``callback(done, total)``.
    duration : float, optional
        Override every scenario's duration, s (short comparisons, tests).
    vehicle : VehicleParameters or path, optional
        Nominal parameter set.
    batch_size : int
        Draws per compiled batch.
    requirements : Requirements, optional
        What success means (default: the shipped requirements).
    threads : int, optional
        Threads for the single runs (default: the number of cores).

    Returns
    -------
    ComparisonResult

    Raises
    ------
    ConfigError
        For an unknown controller or scenario, a repeated controller, a bad number of runs or
        seed, and the errors of the Monte Carlo studies (a folder holding another study ...).
    """
    from fahv.sim.montecarlo import MAX_RUNS
    from fahv.sim.profiles import load_profile
    from fahv.sim.scenario import SEED_MAX, load_scenario
    from fahv.sim.results import folder_lock
    from fahv.vehicle.parameters import VehicleParameters, load_parameters

    t_start = time.perf_counter()
    if isinstance(n_runs, bool) or not isinstance(n_runs, int) or not 0 <= n_runs <= MAX_RUNS:
        raise ConfigError(f"--runs {n_runs!r} must be a whole number in [0, {MAX_RUNS}]")
    check_int("seed", seed, 0, SEED_MAX)
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    scenarios = list(scenarios)
    if len(set(scenarios)) != len(scenarios):
        raise ConfigError(f"--scenarios: {scenarios} repeats a scenario; give each once")
    names, specs, blocks = _resolve_controllers(controllers)
    if vehicle is not None and not isinstance(vehicle, VehicleParameters):
        vehicle = load_parameters(vehicle)
    tasks = _single_tasks(scenarios, duration)
    prof = load_profile(profile if profile is not None else "ideal")
    reqs = {n: controller_requirements(blocks[n], requirements) for n in names}
    draw_scenario = load_scenario("paper")
    if duration is not None:
        draw_scenario = draw_scenario.replace(duration=float(duration))
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    cache = out / "runs" if out is not None else None
    lock = folder_lock(out, "fahv compare") if out is not None else contextlib.nullcontext()
    with lock:
        return _run(names, specs, tasks, prof, reqs, vehicle, cache, n_runs, seed, draw_scenario,
                    batch_size, out, scheduler, progress, threads, scenarios, duration, t_start)


def _run(names, specs, tasks, prof, reqs, vehicle, cache, n_runs, seed, draw_scenario, batch_size,
         out, scheduler, progress, threads, scenarios, duration, t_start) -> ComparisonResult:
    import os

    from fahv.sim.montecarlo import run_monte_carlo

    bar = _Progress(len(names) * (len(tasks) + n_runs), progress)
    rows: list[dict] = []
    traces: dict = {}
    draws: dict = {}
    timings: dict = {}
    try:
        # the single runs: integrate in threads (the compiled loop releases the GIL)
        jobs = [(n, s, c, sc) for n in names for s, c, sc in tasks]
        t0 = time.perf_counter()

        def one(job):
            n, s, c, sc = job
            return job, _run_single(n, specs[n], s, c, sc, prof, reqs[n], vehicle, cache)

        with ThreadPoolExecutor(max_workers=threads or os.cpu_count() or 1) as pool:
            for (n, s, c, sc), (row, tr) in pool.map(one, jobs):
                rows.append(row)
                if tr is not None:
                    traces[(n, c)] = tr
                bar.advance(1, n)
        timings["single_runs"] = time.perf_counter() - t0
        # the paired draws: one Monte Carlo study per controller, the same seed. With an output
        # folder they grow in rounds of ROUND_SIZE draws for every controller, so an interrupted
        # comparison holds the same first draws for every controller (resume, or a smaller N)
        if n_runs:
            step = ROUND_SIZE if out is not None else n_runs
            for upto in range(min(step, n_runs), n_runs + step, step):
                upto = min(upto, n_runs)
                for n in names:
                    t0 = time.perf_counter()

                    def cb(done, total, start=bar.done, base=_done_draws(draws.get(n)), n=n):
                        bar.advance(start + max(done - base, 0) - bar.done, n)

                    first = bar.done
                    res = run_monte_carlo(
                        upto, uncertainty="random30", seed=seed, vehicle=vehicle,
                        controller=specs[n], scenario=draw_scenario, profile=prof,
                        requirements=reqs[n], batch_size=batch_size,
                        out_dir=(out / "draws" / _slug(n)) if out else None,
                        scheduler=scheduler, progress=cb)
                    # also when every batch was resumed
                    bar.advance(first + upto - _done_draws(draws.get(n)) - bar.done, n)
                    draws[n] = res
                    timings[f"draws:{n}"] = timings.get(f"draws:{n}", 0.0) + \
                        time.perf_counter() - t0
                if upto == n_runs:
                    break
        for n, res in draws.items():
            for rec in res.runs:
                m = {k: rec[k] for k in rec}
                row = _row(n, "draws", draw_scenario.name, "random30", int(rec["run"]), m, [],
                           run_seed=int(rec["run_seed"]),
                           net_direct_lift=float(rec["net_direct_lift"]),
                           message=rec.get("message", ""))
                row["failed_requirements"] = list(rec["failed_requirements"])
                row["success"] = bool(rec["success"])
                rows.append(row)
    finally:
        bar.close()
    settings = {"controllers": names, "scenarios": scenarios, "n_runs": n_runs, "seed": seed,
                "profile": prof.name, "duration": duration, "batch_size": batch_size,
                "draw_scenario": draw_scenario.name,
                "requirements": {n: r.name for n, r in reqs.items()}}
    return ComparisonResult(controllers=tuple(names), rows=rows, traces=traces, draws=draws,
                            requirements=reqs, settings=settings,
                            wall_time=time.perf_counter() - t_start, timings=timings)


def write_comparison(result: ComparisonResult, out_dir: str | Path, *, n_boot: int = 2000,
                     figures: bool = True) -> list[Path]:
    """Tables (CSV, Parquet), summary JSON, figures, ``report.md`` and the manifest.

    Parameters
    ----------
    result : ComparisonResult
        The comparison.
    out_dir : path
        Output folder (its previous report files are replaced).
    n_boot : int
        Bootstrap resamples of the intervals.
    figures : bool
        Draw the figures.

    Returns
    -------
    list of Path
        The files written.
    """
    from fahv.compare_report import write_figures, write_report_md
    from fahv.sim.results import (atomic_write, atomic_write_via, folder_lock, jsonable,
                                  write_manifest)

    out = Path(out_dir)
    files: list[Path] = []
    with folder_lock(out, "fahv compare report"):
        summary = result.summary(n_boot=n_boot)
        paired = result.paired(n_boot=n_boot)
        runs = result.to_dataframe()
        for stem, df in (("measures", summary), ("runs", runs), ("paired", paired)):
            atomic_write_via(out / f"{stem}.csv", lambda tmp, df=df: df.to_csv(tmp, index=False))
            atomic_write_via(out / f"{stem}.parquet",
                             lambda tmp, df=df: df.to_parquet(tmp, index=False))
            files += [out / f"{stem}.csv", out / f"{stem}.parquet"]
        if figures:
            files += write_figures(result, out)
        files.append(write_report_md(result, summary, paired, out))
        info = {"settings": result.settings, "wall_time": result.wall_time,
                "timings": result.timings, "measures": summary.to_dict(orient="records"),
                "units": {c: u for c, _, u, _ in MEASURES}}
        with atomic_write(out / "summary.json", "w") as fh:
            json.dump(jsonable(info), fh, indent=2)
        files.append(out / "summary.json")
        write_manifest(out, files, written_by="fahv compare", **{"seed": result.settings["seed"],
                                                                "n_runs": result.settings["n_runs"]})
    return files
