"""Cost of the block loop: today's ideal and realistic loops against the pre-block loop.

Usage: python benchmarks/bench_blocks.py [--repeat 5] [--rounds 3] [--baseline-rev ead8bb3]
                                          [--realistic-controller robust]

The pre-block loop (one monolithic right-hand side) is the package at ``--baseline-rev``, checked out
into a temporary git worktree; both it and today's block loop are timed in subprocesses, one
paper-scenario run each (plus30, 300 s), best of ``--rounds`` x ``--repeat`` after warm-up,
interleaved so that the shared machine's load falls on all alike:

- the ``default`` controller with the ``ideal`` profile, against the pre-block loop (target: at
  least as fast per simulated second);
- ``--realistic-controller`` with the ``ideal`` and the ``realistic`` profile (100 Hz sampled flight
  computer with a one-sample delay, sensor noise and bias, elevator servo with rate limit, fuel lag)
  (target: realistic at most 1.5 x ideal). It must be a controller that flies the realistic profile
  to the end: the cost is per simulated second of a whole run.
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
controller = kw.pop("controller", "default")
run = prepare(None, controller, paper_scenario(uncertainty="plus30"), **kw)
first = run_prepared(run)
if not first.completed:
    raise SystemExit(f"{controller} / {kw}: {first.message}: the run must fly to its end")
walls = [run_prepared(run).wall_time for _ in range(int(sys.argv[2]))]
print(json.dumps(walls))
"""


def _time(src: Path, kwargs: dict, repeat: int) -> list[float]:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", _TIMER, json.dumps(kwargs), str(repeat)],
                         env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if out.returncode != 0:
        raise SystemExit(f"timing {kwargs} failed: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--baseline-rev", default="ead8bb3")
    ap.add_argument("--realistic-controller", default="robust",
                    help="controller for the realistic/ideal ratio ('none' to skip)")
    args = ap.parse_args()
    print_machine()
    with tempfile.TemporaryDirectory(prefix="fahv-baseline-") as tmp:
        wt = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        args.baseline_rev], check=True, capture_output=True)
        try:
            rc = args.realistic_controller
            runs = {"pre-block loop, default": (wt / "src", {}),
                    "blocks, default, ideal": (ROOT / "src", {"profile": "ideal"})}
            if rc != "none":
                runs[f"blocks, {rc}, ideal"] = (ROOT / "src", {"profile": "ideal",
                                                               "controller": rc})
                runs[f"blocks, {rc}, realistic"] = (ROOT / "src", {"profile": "realistic",
                                                                   "controller": rc})
            best = {k: [] for k in runs}
            for _ in range(args.rounds):   # interleaved rounds
                for k, (src, kw) in runs.items():
                    best[k] += _time(src, kw, args.repeat)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)],
                           capture_output=True)
    print(f"paper scenario, plus30, 300 s simulated, RK4 dt 5 ms; best of "
          f"{args.rounds} x {args.repeat} runs each (baseline {args.baseline_rev})")
    b = {k: min(v) for k, v in best.items()}
    for k, v in b.items():
        print(f"  {k:30s} {v:.3f} s per run  {v / 300.0 * 1e3:.2f} ms per simulated s  "
              f"(median {sorted(best[k])[len(best[k]) // 2]:.3f} s)")
    rc = args.realistic_controller
    print(f"default, ideal / pre-block loop = "
          f"{b['blocks, default, ideal'] / b['pre-block loop, default']:.3f}  (target <= 1.0)")
    if rc != "none":
        print(f"{rc}, realistic / ideal = "
              f"{b[f'blocks, {rc}, realistic'] / b[f'blocks, {rc}, ideal']:.3f}  (target <= 1.5)")


if __name__ == "__main__":
    main()
