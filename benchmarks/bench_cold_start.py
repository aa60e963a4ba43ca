"""`fahv reproduce` from a cold start, with and without numba's on-disk cache.

Runs the command in fresh processes with NUMBA_CACHE_DIR pointing at an empty folder (no cache:
everything compiles, and the cache is written), then again with the same folder (cache loaded).
Usage: python benchmarks/bench_cold_start.py [--duration 300]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402


def _run(cmd, env) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=300.0)
    args = ap.parse_args()
    print_machine()
    cache = tempfile.mkdtemp(prefix="fahv-numba-cache-")
    out = tempfile.mkdtemp(prefix="fahv-repro-")
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    cmd = [sys.executable, "-m", "fahv.cli", "reproduce", "--out", out, "--duration",
           str(args.duration)]
    cold = _run(cmd, env)
    warm = _run(cmd, env)
    print(f"fahv reproduce (4 presets x 3 cases x {args.duration:g} s, figures, report):")
    print(f"  without on-disk cache (compiles everything): {cold:.1f} s")
    print(f"  with the on-disk cache (second process):     {warm:.1f} s")
    print(f"  cache saves {cold - warm:.1f} s per process start")


if __name__ == "__main__":
    main()
