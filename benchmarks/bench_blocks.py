"""Cost of the block loop: today's ideal and realistic loops against the pre-block loop.

Usage: python benchmarks/bench_blocks.py [--repeat 5] [--baseline-rev ead8bb3]

The pre-block loop (one monolithic right-hand side) is the package at ``--baseline-rev``, checked out
into a temporary git worktree and timed in a subprocess; the block loop is timed in this process,
once with the ``ideal`` profile (the paper's loop) and once with ``realistic`` (100 Hz sampled flight
computer with a one-sample delay, sensor noise and bias, elevator servo with rate limit, fuel lag).
Each is one paper-scenario run (plus30, 300 s), best of ``--repeat`` after warm-up, interleaved so
that the shared machine's load falls on all three alike. Prints seconds per simulated second and
the ratios the realism issue sets: ideal <= 1.0 x the pre-block loop, realistic <= 1.5 x ideal.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

_TIMER = r"""
import json, sys
from fahv.sim.run import prepare, run_prepared
from fahv.sim.scenario import paper_scenario
kw = json.loads(sys.argv[1])
run = prepare(None, "default", paper_scenario(uncertainty="plus30"), **kw)
run_prepared(run)
walls = [run_prepared(run).wall_time for _ in range(int(sys.argv[2]))]
print(json.dumps(walls))
"""


def _time(src: Path, kwargs: dict, repeat: int) -> list[float]:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", _TIMER, json.dumps(kwargs), str(repeat)],
                         env=env, capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--baseline-rev", default="ead8bb3")
    args = ap.parse_args()
    print_machine()
    with tempfile.TemporaryDirectory(prefix="fahv-baseline-") as tmp:
        wt = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        args.baseline_rev], check=True, capture_output=True)
        try:
            best = {"pre-block loop": [], "blocks, ideal": [], "blocks, realistic": []}
            for _ in range(args.rounds):   # interleaved rounds
                best["pre-block loop"] += _time(wt / "src", {}, args.repeat)
                best["blocks, ideal"] += _time(ROOT / "src", {"profile": "ideal"}, args.repeat)
                best["blocks, realistic"] += _time(ROOT / "src", {"profile": "realistic"},
                                                   args.repeat)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)],
                           capture_output=True)
    print(f"paper scenario, plus30, 300 s simulated, RK4 dt 5 ms; best of "
          f"{args.rounds} x {args.repeat} runs each (baseline {args.baseline_rev})")
    b = {k: min(v) for k, v in best.items()}
    for k, v in b.items():
        print(f"  {k:20s} {v:.3f} s per run  {v / 300.0 * 1e3:.2f} ms per simulated s  "
              f"(median {sorted(best[k])[len(best[k]) // 2]:.3f} s)")
    print(f"ideal / pre-block     = {b['blocks, ideal'] / b['pre-block loop']:.3f}  (target <= 1.0)")
    print(f"realistic / ideal     = {b['blocks, realistic'] / b['blocks, ideal']:.3f}  "
          "(target <= 1.5)")


if __name__ == "__main__":
    main()
