"""Monte Carlo throughput: N paper-scenario runs (random30) on this machine, with peak memory.

Usage: python benchmarks/bench_montecarlo.py [--runs 1000] [--batch-size 20] [--out DIR]
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

from fahv.sim.montecarlo import run_monte_carlo, write_report  # noqa: E402
from fahv.sim.scenario import paper_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--batch-size", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    print_machine()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fahv-mc-"))
    # warm-up (compilation / cache load) outside the timing
    t0 = time.perf_counter()
    run_monte_carlo(2, seed=10**6, batch_size=2, scenario=paper_scenario(duration=1.0, settle_time=0.5),
                    progress=False)
    print(f"warm-up (load/compile): {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    res = run_monte_carlo(args.runs, seed=args.seed, batch_size=args.batch_size, out_dir=out)
    wall = time.perf_counter() - t0
    write_report(res, out)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    s = res.summary()
    print(f"{args.runs} runs x 300 s: {wall:.1f} s wall ({wall / args.runs:.3f} s/run, "
          f"{args.runs * 300.0 / wall:.0f} x real time in aggregate); peak RSS {peak:.0f} MiB")
    print(f"success rate {100 * s['success_rate']:.1f} %, completed {100 * s['completed_rate']:.1f} %, "
          f"net direct lift > 0 in {100 * s['net_direct_lift_positive_rate']:.1f} % of draws; "
          f"requirements missed: {s['failed_requirements']}")
    print(f"results in {out}")


if __name__ == "__main__":
    main()
