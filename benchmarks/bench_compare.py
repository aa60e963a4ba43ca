"""The default comparison (`fahv compare`): wall time, machine load, and the table of measures.

Runs every controller of the default comparison on the paper cases, the manoeuvre library and N
paired random30 draws (ideal profile), writes the report, and prints the wall time per part, the
1-minute load average sampled every 30 s while it ran (the machine may be shared), the table and
the type-2 vs type-1 paired comparison. A folder given with --out is resumed (a second call only
rewrites the report; delete the folder to time from scratch).

Usage: nice -n 10 python benchmarks/bench_compare.py [--runs 500] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

from fahv.sim.compare import DEFAULT_CONTROLLERS, run_comparison, write_comparison  # noqa: E402


def _sample_load(samples: list, stop: threading.Event, every: float = 30.0) -> None:
    while True:
        samples.append(os.getloadavg()[0])
        if stop.wait(every):
            return


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profile", default="ideal")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    print_machine()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fahv-compare-"))
    load: list[float] = []
    stop = threading.Event()
    sampler = threading.Thread(target=_sample_load, args=(load, stop), daemon=True)
    sampler.start()
    t0 = time.perf_counter()
    res = run_comparison(DEFAULT_CONTROLLERS, n_runs=args.runs, seed=args.seed,
                         profile=args.profile, out_dir=out, progress=True)
    t_run = time.perf_counter() - t0
    write_comparison(res, out)
    wall = time.perf_counter() - t0
    stop.set()
    print(f"\n{len(res.controllers)} controllers, {args.runs} paired draws, profile "
          f"{args.profile}: wall time {wall:.0f} s (runs {t_run:.0f} s, report "
          f"{wall - t_run:.0f} s); output {out}")
    for k, v in res.timings.items():
        print(f"  {k}: {v:.0f} s")
    print(f"1-minute load average while running ({os.cpu_count()} CPUs): min {min(load):.2f}, "
          f"mean {sum(load) / len(load):.2f}, max {max(load):.2f} over {len(load)} samples")
    s = res.summary()
    cols = ["controller", "success_rate", "success_ci_lo", "success_ci_hi", "runs_lost",
            "single_runs_passed", "max_abs_e_h_settled_median", "max_abs_e_h_settled_p95",
            "max_abs_e_V_settled_median", "max_abs_e_V_settled_p95"]
    print(s[cols].to_string(index=False))
    if {"default", "type1"} <= set(res.controllers):
        p = res.paired(pairs=[("default", "type1")])
        print("\ndefault (type-2) - type1, paired over the draws:")
        print(p[["measure", "n_pairs", "difference", "diff_ci_lo", "diff_ci_hi", "median_ratio",
                 "ratio_ci_lo", "ratio_ci_hi", "wilcoxon_p"]].to_string(index=False))


if __name__ == "__main__":
    main()
