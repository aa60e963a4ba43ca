"""Cost of the robust controller beside the paper's: one 300 s paper-scenario run per preset and
profile, after warm-up, on one core.

Run: ``python benchmarks/bench_robust.py`` (about a minute after compilation).
"""

from __future__ import annotations

import time

from fahv.sim.run import prepare, run_prepared
from fahv.sim.scenario import paper_scenario

from _machine import print_machine


def _time(controller: str, profile: str, repeats: int = 3) -> tuple[float, str]:
    run = prepare(None, controller, paper_scenario(), profile=profile)
    run_prepared(run)                                   # compile and warm up
    best = float("inf")
    status = ""
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = run_prepared(run)
        best = min(best, time.perf_counter() - t0)
        status = res.status
    return best, status


def main() -> None:
    """Print a Markdown table: preset, profile, wall time, x real time, status."""
    print_machine()
    print("| preset | profile | wall time (best of 3) | x real time | status |")
    print("|---|---|---:|---:|---|")
    for controller in ("default", "robust"):
        for profile in ("ideal", "realistic"):
            wall, status = _time(controller, profile)
            print(f"| {controller} | {profile} | {wall:.2f} s | {300.0 / wall:.0f} x | {status} |")
    print("\n(default leaves the envelope within a second in the realistic profile, so its "
          "realistic time is not a cost comparison)")


if __name__ == "__main__":
    main()
