"""The robust controller's study (issue 13): paper cases, manoeuvre library and random30 Monte Carlo.

For the ``ideal`` and the ``realistic`` profile it flies (1) the paper scenario nominal/plus30/minus30
with ``robust`` and, side by side, the paper's presets; (2) the manoeuvre library of
``data/scenarios`` in the three cases; (3) random30 Monte Carlo studies (``--runs`` draws for each
``--seed``), split by the sign of the net direct lift. It writes Markdown tables and JSON to
``--out`` (finished Monte Carlo batches are kept there: a second call resumes).

Run: ``python examples/robust_study.py --runs 1000`` (about 40 minutes on 2 cores);
``--runs 50 --skip-library`` for a quick look; ``--controller robust-ins`` for the preset that
also reads the inertial vertical velocity. Settings are tuned on development seeds
(``--seed 11 --seed 12 --runs 200``), never on the reported seeds 1 and 2.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from fahv.control.robust_settings import ROBUST_PRESETS
from fahv.sim.montecarlo import run_monte_carlo
from fahv.sim.requirements import check_requirements, failed_names
from fahv.sim.run import simulate
from fahv.sim.scenario import load_scenario, paper_scenario

CASES = ("nominal", "plus30", "minus30")
PROFILES = ("ideal", "realistic")
LIBRARY = ("descent", "climb", "climb-decelerating", "descent-accelerating",
           "paper-prefilters-0.06", "paper-prefilters-0.1")
TRACKING = {"altitude_tracking_settled", "altitude_tracking_run", "velocity_tracking_settled",
            "velocity_tracking_run"}


def _row(name, case, prof, r) -> dict:
    m = r.metrics
    return {"scenario": name, "case": case, "profile": prof, "status": r.status,
            "max_e_h": m["max_abs_e_h"], "max_e_V": m["max_abs_e_V"],
            "alpha_err_deg": m["max_abs_alpha_error_settled_deg"],
            "osc_deg_s": m["rms_q_hp_final_deg"],
            "failed": failed_names(check_requirements(m, case))}


def paper_cases(presets) -> list[dict]:
    """Item 1 (and 4): the paper scenario with every preset, both profiles, three cases."""
    rows = []
    for preset in presets:
        for prof in PROFILES:
            for case in CASES:
                r = simulate(controller=preset, scenario=paper_scenario(uncertainty=case),
                             profile=prof)
                rows.append({"preset": preset, **_row("paper", case, prof, r)})
    return rows


def library(controller: str = "robust") -> list[dict]:
    """Item 2: the manoeuvre library with ``controller``."""
    rows = []
    for name in LIBRARY:
        for prof in PROFILES:
            for case in CASES:
                sc = load_scenario(name).replace(uncertainty=case)
                rows.append(_row(name, case, prof, simulate(controller=controller, scenario=sc,
                                                           profile=prof)))
    return rows


#: Bins of the truth model's level-trim elevator (deg), the larger of the start and the end.
TRIM_BINS = ((-90.0, 10.0), (10.0, 13.0), (13.0, 16.0), (16.0, 90.0))


def truth_trim_elevator(runs: int, seed: int) -> list[float]:
    """The level-trim elevator (deg) of each draw's truth model, the larger of the paper
    scenario's start (V0, h0) and end (V0 + V_step, h0 + h_step); NaN where it does not trim."""
    from fahv.sim.montecarlo import MonteCarloStudy, draw_run
    from fahv.sim.run import resolve_inputs
    from fahv.vehicle.trim import TrimError, trim_level

    vehicle, ctrl, sc = resolve_inputs(None, "robust", None)
    study = MonteCarloStudy(n_runs=runs, seed=seed)
    ends = ((sc.initial_state.V, sc.initial_state.h),
            (sc.initial_state.V + sc.commands.V_step, sc.initial_state.h + sc.commands.h_step))
    out = []
    for i in range(runs):
        truth, _, _ = draw_run(study, i, vehicle, ctrl, sc, None)
        try:
            out.append(max(math.degrees(trim_level(V, h, truth).delta_e) for V, h in ends))
        except TrimError:        # no level trim of this truth model
            out.append(math.nan)
    return out


def monte_carlo(runs: int, seeds, out: Path, controller: str = "robust") -> list[dict]:
    """Item 3: random30 with ``controller``, per profile and seed, split by the sign of the net
    direct lift and by the truth's trim elevator (:data:`TRIM_BINS`)."""
    trims = {seed: truth_trim_elevator(runs, seed) for seed in seeds}
    rows = []
    for prof in PROFILES:
        for seed in seeds:
            t0 = time.perf_counter()
            res = run_monte_carlo(runs, seed=seed, controller=controller, profile=prof,
                                  out_dir=out / f"mc_{prof}_seed{seed}", progress=False)
            recs = res.runs
            lost = [r for r in recs if r["status"] != "completed"]
            fails = collections.Counter(f for r in recs for f in r["failed_requirements"])
            split = {}
            for label, sel in (("NDL > 0", [r for r in recs if r["net_direct_lift"] > 0]),
                               ("NDL <= 0", [r for r in recs if r["net_direct_lift"] <= 0])):
                split[label] = {"draws": len(sel), "lost": sum(r["status"] != "completed"
                                                               for r in sel),
                                "success": float(np.mean([r["success"] for r in sel]))}
            by_trim = {}
            for lo, hi in TRIM_BINS:
                sel = [r for r in recs if lo <= trims[seed][r["run"]] < hi]
                by_trim[f"{lo:g} to {hi:g}"] = {
                    "draws": len(sel), "lost": sum(r["status"] != "completed" for r in sel),
                    "success": float(np.mean([r["success"] for r in sel])) if sel else math.nan}
            rows.append({"profile": prof, "seed": seed, "draws": len(recs), "lost": len(lost),
                         "lost_runs": [(r["run"], round(r["net_direct_lift"], 3), r["message"])
                                       for r in lost],
                         "success": res.success_rate, "failed": dict(fails), "split": split,
                         "trim_elevator": by_trim,
                         "wall_s": time.perf_counter() - t0})
    return rows


def _md_cases(rows, with_preset: bool) -> str:
    head = ("| preset " if with_preset else "| scenario ") + \
        "| profile | case | status | max e_h ft | max e_V ft/s | alpha err deg | osc deg/s | " \
        "failing requirements |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        first = r["preset"] if with_preset else r["scenario"]
        lines.append(f"| {first} | {r['profile']} | {r['case']} | {r['status']} | "
                     f"{r['max_e_h']:.2f} | {r['max_e_V']:.2f} | {r['alpha_err_deg']:.3f} | "
                     f"{r['osc_deg_s']:.3f} | {', '.join(r['failed']) or '-'} |")
    return "\n".join(lines) + "\n"


def _md_mc(rows) -> str:
    lines = ["| profile | seed | draws | lost | success | NDL > 0 (draws, success, lost) | "
             "NDL <= 0 (draws, success, lost) | failing requirements (runs) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        p, n = r["split"]["NDL > 0"], r["split"]["NDL <= 0"]
        fails = ", ".join(f"{k} {v}" for k, v in sorted(r["failed"].items(), key=lambda kv: -kv[1]))
        lines.append(f"| {r['profile']} | {r['seed']} | {r['draws']} | {r['lost']} | "
                     f"{100 * r['success']:.1f} % | {p['draws']}, {100 * p['success']:.1f} %, "
                     f"{p['lost']} | {n['draws']}, {100 * n['success']:.1f} %, {n['lost']} | "
                     f"{fails} |")
    bins = list(rows[0]["trim_elevator"]) if rows else []
    lines += ["", "| truth trim elevator (deg) | " + " | ".join(
        f"{r['profile']} seed {r['seed']}" for r in rows) + " |",
        "|---|" + "---|" * len(rows)]
    for b in bins:
        cells = [r["trim_elevator"][b] for r in rows]
        lines.append(f"| {b} | " + " | ".join(
            f"{c['draws']}, {100 * c['success']:.1f} %, {c['lost']} lost" for c in cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--seed", type=int, action="append", default=None)
    ap.add_argument("--out", type=Path, default=Path("results/robust_study"))
    ap.add_argument("--skip-library", action="store_true")
    ap.add_argument("--skip-mc", action="store_true")
    ap.add_argument("--controller", default="robust", choices=ROBUST_PRESETS)
    args = ap.parse_args()
    ctrl = args.controller
    seeds = args.seed or [1, 2]
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    machine = platform.processor() or platform.machine()
    report = [f"# Robust controller study ({ctrl})\n\nmachine: {machine}"
              f", {platform.system()} {platform.release()}, Python {platform.python_version()}\n"]
    ours = [ctrl] + (["robust"] if ctrl != "robust" else [])
    rows = paper_cases(ours + ["default", "full-scaled", "paper", "nominal-backstepping"])
    (out / "paper.json").write_text(json.dumps(rows, indent=1))
    report += [f"## 1. Paper scenario ({ctrl}, and the paper's presets side by side)\n",
               _md_cases(rows, True)]
    if not args.skip_library:
        rows = library(ctrl)
        (out / "library.json").write_text(json.dumps(rows, indent=1))
        report += [f"## 2. Manoeuvre library ({ctrl})\n", _md_cases(rows, False)]
    if not args.skip_mc:
        rows = monte_carlo(args.runs, seeds, out, ctrl)
        (out / "montecarlo.json").write_text(json.dumps(rows, indent=1, default=str))
        report += [f"## 3. random30 Monte Carlo ({ctrl})\n", _md_mc(rows)]
    (out / "report.md").write_text("\n".join(report))
    print("\n".join(report))
    print(f"wrote {out / 'report.md'}")


if __name__ == "__main__":
    main()
