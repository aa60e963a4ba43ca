"""Cold-cache compile time of the public fuzzy kernels, the current tree against a git revision.

Each version runs in a fresh process with ``NUMBA_CACHE_DIR`` pointing at an empty folder, so every
kernel compiles; the baseline's ``src/`` is exported from git into a temporary folder. It times the
first call of each entry point in the order a user meets them (the later ones reuse what the
earlier compiled), and prints the load average, since compile time is CPU time.

    python benchmarks/bench_compile.py                  # against the kernels before 9ca48b6
    python benchmarks/bench_compile.py --baseline REV
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import time, numpy as np
from fahv.fuzzy import kernels as K
from fahv.fuzzy.shared import it2_output_shared3
from fahv.fuzzy.system import grid_system
kinds, mf, rules = grid_system([(-1.0, 1.0), (0.0, 2.0), (-3.0, 3.0)], n_sets=3,
                               sigma_ratio=0.6).packed()
M = rules.shape[0]
x = np.array([0.1, 0.5, 1.0]); theta = np.linspace(-1.0, 1.0, M); phi = np.zeros(M)
flat = np.zeros(K.it2_work_size(kinds, rules)); rows = K.it2_work(kinds, rules)
calls = [
    ("it2_full, flat work", lambda: K.it2_full(x, kinds, mf, rules, theta, 0, phi, flat)),
    ("it2_full, 2-D work", lambda: K.it2_full(x, kinds, mf, rules, theta, 0, phi, rows)),
    ("it2_output, flat work", lambda: K.it2_output(x, kinds, mf, rules, theta, 0, phi, flat)),
    ("it2_fire, 2-D work", lambda: K.it2_fire(x, kinds, mf, rules, rows)),
    ("it2_reduce_fired, 2-D work", lambda: K.it2_reduce_fired(kinds, rules, theta, 0, phi, rows)),
    ("it2_output_shared3", lambda: it2_output_shared3(x, kinds, mf, rules, theta, theta, theta, 0,
                                                      phi, phi.copy(), phi.copy(), flat)),
]
for label, call in calls:
    t0 = time.perf_counter(); call(); print(f"{label}\t{time.perf_counter() - t0:.1f}")
"""


def _times(src: Path) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", PROBE], env=env, check=True,
                             capture_output=True, text=True).stdout
    return {k: float(v) for k, v in (line.split("\t") for line in out.strip().splitlines())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", default="9ca48b6^", help="git revision of the earlier kernels")
    args = ap.parse_args()
    print_machine()
    with tempfile.TemporaryDirectory() as tmp:
        archive = Path(tmp) / "src.tar"
        subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), args.baseline,
                        "src"], check=True)
        with tarfile.open(archive) as tar:
            tar.extractall(tmp, filter="data")
        load0 = os.getloadavg()[0]
        before = _times(Path(tmp) / "src")
        after = _times(ROOT / "src")
    print(f"load average (1 min) at the start: {load0:.2f}, at the end: {os.getloadavg()[0]:.2f}")
    print(f"\n| first call (cold cache) | {args.baseline} | current | current/before |")
    print("|---|---:|---:|---:|")
    for label, t in before.items():
        print(f"| {label} | {t:.1f} s | {after[label]:.1f} s | {after[label] / t:.2f} |")
    print(f"| total | {sum(before.values()):.1f} s | {sum(after.values()):.1f} s | "
          f"{sum(after.values()) / sum(before.values()):.2f} |")


if __name__ == "__main__":
    main()
