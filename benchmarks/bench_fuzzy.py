"""Benchmark of the interval type-2 fuzzy logic kernels (fahv.fuzzy): before/after, and peers.

Default: the current kernels against a baseline version of ``src/fahv/fuzzy/kernels.py`` loaded
from git (``--baseline REV``, default the version before the caller-owned scratch replaced the
numba internals) into a temporary module, timed in the same process, interleaved round by round,
one thread, pinned to one CPU; best and median of the rounds. Batch throughput (evaluations per
second of ``it2_output_batch``) on grids of 9, 25, 125 and 343 rules for every method, and the
single-call latency of ``it2_output`` for the controller's case (p = 3, M = 27) from compiled code.

    python benchmarks/bench_fuzzy.py                  # before/after, a few minutes
    python benchmarks/bench_fuzzy.py --quick          # smaller samples
    python benchmarks/bench_fuzzy.py --peers          # also PyIT2FLS and ferrifuzz
    python benchmarks/bench_fuzzy.py --json out.json  # also write the raw numbers

Not a test: it prints a report (machine, agreement, evals/s, ratios) meant for
benchmarks/README.md.
"""

from __future__ import annotations

import os

# One thread everywhere, set before the libraries start their pools.
for _var in ("RAYON_NUM_THREADS", "NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
             "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import importlib.metadata as md  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from fahv.fuzzy import METHOD_NAMES, grid_system, method_code  # noqa: E402
from fahv.fuzzy import kernels as K  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

# The kernels before the caller-owned scratch (they used numba internals; numba 0.68 runs them).
DEFAULT_BASELINE = "49825fd^"

GRIDS = [  # (rules, inputs, sets per input)
    (9, 2, 3),
    (25, 2, 5),
    (125, 3, 5),
    (343, 3, 7),
]
SIGMA_RATIO = 0.7
WIDTH = 0.5


def pin_one_cpu() -> str:
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    except (AttributeError, OSError):
        return "not pinned"


def machine_info(pin: str) -> dict:
    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass

    def ver(name):
        try:
            return md.version(name)
        except md.PackageNotFoundError:
            return "not installed"

    return {
        "cpu": model, "logical_cpus": os.cpu_count(), "affinity": pin,
        "platform": platform.platform(), "python": sys.version.split()[0],
        "numpy": ver("numpy"), "numba": ver("numba"), "pyit2fls": ver("pyit2fls"),
        "ferrifuzz": ver("ferrifuzz"),
    }


def best_time(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


# ------------------------------------------------------------------------------------------------
# Before/after: the baseline kernels from git, timed in the same process
# ------------------------------------------------------------------------------------------------

def load_baseline(rev: str):
    """Import ``src/fahv/fuzzy/kernels.py`` at git revision ``rev`` as a separate module."""
    root = Path(__file__).resolve().parents[1]
    src = subprocess.run(["git", "show", f"{rev}:src/fahv/fuzzy/kernels.py"], cwd=root,
                         check=True, capture_output=True, text=True).stdout
    folder = Path(tempfile.mkdtemp(prefix="fahv_kernels_baseline_"))
    path = folder / "fahv_kernels_baseline.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("fahv_kernels_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _latency_loop_for(kern, with_work: bool):
    f = kern.it2_output
    if with_work:
        @njit
        def loop(n, X, kinds, mf, rules, theta, method, phi, work):
            s = 0.0
            B = X.shape[0]
            for k in range(n):
                s += f(X[k % B], kinds, mf, rules, theta, method, phi, work)
            return s
        return loop

    @njit
    def loop0(n, X, kinds, mf, rules, theta, method, phi):
        s = 0.0
        B = X.shape[0]
        for k in range(n):
            s += f(X[k % B], kinds, mf, rules, theta, method, phi)
        return s
    return loop0


def _interleaved(pairs: dict, rounds: int) -> dict:
    """Time each case's callables (before, after, ...) alternately, ``rounds`` times each; the
    order is reversed every other round."""
    times = {key: tuple([] for _ in fns) for key, fns in pairs.items()}
    for r in range(rounds):
        for key, fns in pairs.items():
            order = list(enumerate(fns))
            if r % 2:
                order.reverse()
            for slot, fn in order:
                t0 = time.perf_counter()
                fn()
                times[key][slot].append(time.perf_counter() - t0)
    return times


def compare(base, quick: bool) -> dict:
    rounds = 3 if quick else 9
    rng = np.random.default_rng(7)
    out = {"rounds": rounds, "latency_ns": {}, "batch_evals_per_s": {}}
    # Single-call latency, the controller's case.
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
                      sigma_ratio=SIGMA_RATIO, width=WIDTH)
    kinds, mf, rules = fls.packed()
    X = rng.uniform([7500, -0.03, -0.04], [9200, 0.09, 0.04], size=(1024, 3))
    phi = np.empty(27)
    work = np.empty(K.it2_work_size(kinds, rules))      # flat scratch
    rows = K.it2_work(kinds, rules)                     # 2-D scratch (no reshape per call)
    old_loop = _latency_loop_for(base, False)
    new_loop = _latency_loop_for(K, True)
    n = 20_000 if quick else 100_000
    pairs = {}
    for label, theta in (("random theta", rng.normal(size=27)), ("theta = 0", np.zeros(27))):
        for name in METHOD_NAMES:
            code = method_code(name)
            old_loop(10, X, kinds, mf, rules, theta, code, phi)
            new_loop(10, X, kinds, mf, rules, theta, code, phi, work)
            new_loop(10, X, kinds, mf, rules, theta, code, phi, rows)
            pairs[("latency", f"{name}, {label}")] = (
                lambda th=theta, c=code: old_loop(n, X, kinds, mf, rules, th, c, phi),
                lambda th=theta, c=code: new_loop(n, X, kinds, mf, rules, th, c, phi, work),
                lambda th=theta, c=code: new_loop(n, X, kinds, mf, rules, th, c, phi, rows))
    # Batch throughput.
    B = 5_000 if quick else 20_000
    for M, p, ns in GRIDS:
        f = make_fls(p, ns)
        k_, m_, r_ = f.packed()
        th = rng.normal(size=M) * 2.0
        XB = np.ascontiguousarray(rng.uniform(-1.1, 1.1, size=(B, p)))
        y0, y1 = np.empty(B), np.empty(B)
        p0, p1 = np.empty((B, M)), np.empty((B, M))
        for name in METHOD_NAMES:
            code = method_code(name)
            base.it2_output_batch(XB, k_, m_, r_, th, code, y0, p0)
            K.it2_output_batch(XB, k_, m_, r_, th, code, y1, p1)
            out.setdefault("batch_max_abs_diff", {})[f"{M} {name}"] = float(np.abs(y1 - y0).max())
            pairs[("batch", f"{M} {name}")] = (
                lambda a=(XB, k_, m_, r_, th, code, y0, p0): base.it2_output_batch(*a),
                lambda a=(XB, k_, m_, r_, th, code, y1, p1): K.it2_output_batch(*a))
    times = _interleaved(pairs, rounds)
    for (kind, label), ts in times.items():
        if kind == "latency":
            t0, t1, t2 = ts
            out["latency_ns"][label] = {
                "before_best": 1e9 * min(t0) / n, "after_best": 1e9 * min(t1) / n,
                "before_median": 1e9 * statistics.median(t0) / n,
                "after_median": 1e9 * statistics.median(t1) / n,
                "after_rows_best": 1e9 * min(t2) / n,
                "after_rows_median": 1e9 * statistics.median(t2) / n}
        else:
            t0, t1 = ts
            out["batch_evals_per_s"][label] = {
                "before_best": B / min(t0), "after_best": B / min(t1),
                "before_median": B / statistics.median(t0),
                "after_median": B / statistics.median(t1)}
    return out


def report_compare(res) -> str:
    lines = [f"## Before/after, same process, {res['rounds']} interleaved rounds (best; median)", "",
             "Single-call latency of `it2_output` (p = 3, 3 sets each, M = 27), ns per call "
             "from compiled code; after: with caller-owned `work`, flat (`it2_work_size` words, "
             "reshaped on every call) and 2-D (`it2_work`).", "",
             "| method | before best | after best, flat | after/before | after best, 2-D "
             "| after/before | before median | after median, 2-D | after/before median |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for k, v in res["latency_ns"].items():
        lines.append(f"| {k} | {v['before_best']:.0f} | {v['after_best']:.0f} | "
                     f"{v['after_best'] / v['before_best']:.3f} | {v['after_rows_best']:.0f} | "
                     f"{v['after_rows_best'] / v['before_best']:.3f} | "
                     f"{v['before_median']:.0f} | {v['after_rows_median']:.0f} | "
                     f"{v['after_rows_median'] / v['before_median']:.3f} |")
    lines += ["", "Batch throughput of `it2_output_batch`, evaluations per second (y and phi), "
              "one thread.", "",
              "| rules, method | before best | after best | after/before best | before median "
              "| after median | after/before median |", "|---|---:|---:|---:|---:|---:|---:|"]
    for k, v in res["batch_evals_per_s"].items():
        lines.append(f"| {k} | {fmt(v['before_best'])} | {fmt(v['after_best'])} | "
                     f"{v['after_best'] / v['before_best']:.3f} | {fmt(v['before_median'])} | "
                     f"{fmt(v['after_median'])} | {v['after_median'] / v['before_median']:.3f} |")
    worst = max(res["batch_max_abs_diff"].values())
    lines += ["", f"Largest |y_after - y_before| over the batches: {worst:.1e}."]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------
# The same rule base in the three libraries
# ------------------------------------------------------------------------------------------------

def make_fls(p: int, n: int):
    names = [f"x{i + 1}" for i in range(p)]
    fls = grid_system([(-1.0, 1.0)] * p, n_sets=n, sigma_ratio=SIGMA_RATIO, width=WIDTH,
                      names=names)
    return fls


def make_pyit2fls(fls, theta):
    import pyit2fls as P
    domain = np.linspace(-1.0, 1.0, 3)      # used by PyIT2FLS only for plotting
    sets = [[P.IT2FS(domain, P.gauss_uncert_std_umf, [s.center, s.sigma_lo, s.sigma_hi, 1.0],
                     P.gauss_uncert_std_lmf, [s.center, s.sigma_lo, s.sigma_hi, 1.0])
             for s in v.sets] for v in fls.inputs]
    tsk = P.IT2TSK(P.product_t_norm, P.max_s_norm)
    for v in fls.inputs:
        tsk.add_input_variable(v.name)
    tsk.add_output_variable("y")
    zero = {v.name: 0.0 for v in fls.inputs}
    for r, row in enumerate(fls.rules.antecedents):
        tsk.add_rule([(v.name, sets[i][j]) for i, (v, j) in enumerate(zip(fls.inputs, row))],
                     [("y", {"const": float(theta[r]), **zero})])
    return tsk


def make_ferrifuzz(fls, theta):
    import ferrifuzz as ff
    system = ff.FuzzySystem(and_method="product", type="it2", type_reduction="cos",
                            clamp_inputs=False)
    for v in fls.inputs:
        var = ff.Variable(v.name, -10.0, 10.0)
        for j, s in enumerate(v.sets):
            var[f"A{j}"] = ff.mf.it2(ff.mf.gaussian(s.center, s.sigma_hi),
                                     ff.mf.gaussian(s.center, s.sigma_lo))
        system.add_input(var)
    out = ff.Variable("y", float(theta.min()) - 1.0, float(theta.max()) + 1.0)
    for r in range(fls.n_rules):
        out[f"r{r}"] = ff.mf.singleton(float(theta[r]))
    system.add_output(out)
    system.add_rules([
        "IF " + " AND ".join(f"{v.name} IS A{j}" for v, j in zip(fls.inputs, row)) + f" THEN y IS r{r}"
        for r, row in enumerate(fls.rules.antecedents)])
    return system


# ------------------------------------------------------------------------------------------------
# Single-call latency of the controller's kernel
# ------------------------------------------------------------------------------------------------

@njit(cache=True)
def _latency_loop(n, X, kinds, mf, rules, theta, method, phi, work):
    s = 0.0
    B = X.shape[0]
    for k in range(n):
        s += K.it2_output(X[k % B], kinds, mf, rules, theta, method, phi, work)
    return s


def latency(quick: bool) -> dict:
    fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
                      sigma_ratio=SIGMA_RATIO, width=WIDTH)
    kinds, mf, rules = fls.packed()
    rng = np.random.default_rng(1)
    X = rng.uniform([7500, -0.03, -0.04], [9200, 0.09, 0.04], size=(1024, 3))
    phi = np.empty(27)
    work = np.empty(K.it2_work_size(kinds, rules))
    n = 50_000 if quick else 200_000
    res = {}
    for label, theta in (("random theta", rng.normal(size=27)), ("theta = 0", np.zeros(27))):
        for name in METHOD_NAMES:
            code = method_code(name)
            _latency_loop(10, X, kinds, mf, rules, theta, code, phi, work)
            t = best_time(lambda: _latency_loop(n, X, kinds, mf, rules, theta, code, phi, work), 7)
            res[f"{name}, {label}"] = 1e9 * t / n
    # From Python (numba dispatch included), for reference.
    x = X[0]
    theta = rng.normal(size=27)
    m = 20_000
    t = best_time(lambda: [K.it2_output(x, kinds, mf, rules, theta, 0, phi, work)
                           for _ in range(m)], 3)
    res["exact, called from Python"] = 1e9 * t / m
    return res


# ------------------------------------------------------------------------------------------------
# Throughput
# ------------------------------------------------------------------------------------------------

def run(quick: bool) -> dict:
    rng = np.random.default_rng(2026)
    results = {"grids": []}
    B = 5_000 if quick else 20_000
    for M, p, n in GRIDS:
        fls = make_fls(p, n)
        assert fls.n_rules == M
        theta = rng.normal(size=M) * 2.0
        X = np.ascontiguousarray(rng.uniform(-1.1, 1.1, size=(B, p)))
        kinds, mf, rules = fls.packed()
        entry = {"rules": M, "inputs": p, "sets_per_input": n, "batch": B, "fahv": {}}

        # fahv: the batch kernel, y and phi for every row, theta sorted once per batch.
        y = np.empty(B)
        phi = np.empty((B, M))
        for name in METHOD_NAMES:
            code = method_code(name)
            K.it2_output_batch(X[:10], kinds, mf, rules, theta, code, y[:10], phi[:10])
            t = best_time(lambda: K.it2_output_batch(X, kinds, mf, rules, theta, code, y, phi), 5)
            entry["fahv"][name] = B / t
        # The Python API (allocates the outputs, also returns y_l, y_r, switch points).
        fls.evaluate(X[:10], theta=theta)
        t = best_time(lambda: fls.evaluate(X, theta=theta), 5)
        entry["fahv"]["exact via IT2FLS.evaluate"] = B / t
        ours = fls.evaluate(X, theta=theta, method="exact")

        # PyIT2FLS IT2TSK (EIASC), one Python call per row; y only.
        try:
            tsk = make_pyit2fls(fls, theta)
            nb = {9: 2000, 25: 800, 125: 200, 343: 80}[M] // (4 if quick else 1)
            names = fls.input_names

            def py_eval():
                return [tsk.evaluate(dict(zip(names, row)))["y"] for row in X[:nb]]

            theirs = np.array(py_eval(), float)
            entry["pyit2fls_max_abs_diff"] = float(np.abs(theirs - ours.y[:nb]).max())
            t = best_time(py_eval, 3)
            entry["pyit2fls"] = nb / t
            entry["pyit2fls_rows"] = nb
        except ImportError:
            entry["pyit2fls"] = None

        # ferrifuzz, compute_batch (Rust, IT2 centre-of-sets); y only.
        try:
            system = make_ferrifuzz(fls, theta)
            cols = {name: X[:, i].copy() for i, name in enumerate(fls.input_names)}
            theirs = np.asarray(system.compute_batch(cols)["y"], float)
            entry["ferrifuzz_max_abs_diff"] = float(np.abs(theirs - ours.y).max())
            iv = [system.compute_interval(dict(zip(fls.input_names, row)))["y"] for row in X[:200]]
            iv = np.array(iv, float)
            entry["ferrifuzz_interval_max_abs_diff"] = float(max(
                np.abs(iv[:, 0] - ours.y_l[:200]).max(), np.abs(iv[:, 1] - ours.y_r[:200]).max()))
            t = best_time(lambda: system.compute_batch(cols), 5)
            entry["ferrifuzz"] = B / t
            nb = 2000 // (4 if quick else 1)
            rows = [list(r) for r in X[:nb]]
            t = best_time(lambda: [system.evaluate(r) for r in rows], 3)
            entry["ferrifuzz_evaluate_loop"] = nb / t
        except ImportError:
            entry["ferrifuzz"] = None

        ex = entry["fahv"]["exact"]
        entry["ratio_vs_pyit2fls"] = ex / entry["pyit2fls"] if entry.get("pyit2fls") else None
        entry["ratio_vs_ferrifuzz"] = ex / entry["ferrifuzz"] if entry.get("ferrifuzz") else None
        results["grids"].append(entry)
        print(f"  {M:4d} rules done", flush=True)
    return results


def fmt(v):
    if v is None:
        return "n/a"
    if v >= 1e6:
        return f"{v / 1e6:.2f} M"
    if v >= 1e3:
        return f"{v / 1e3:.1f} k"
    return f"{v:.0f}"


def report(info, res, lat) -> str:
    lines = ["## Machine", ""]
    for k, v in info.items():
        lines.append(f"- {k}: {v}")
    lines += ["", "## Agreement checked before timing (max |difference|, same rule base)", "",
              "| rules | fahv vs PyIT2FLS y | fahv vs ferrifuzz y | fahv vs ferrifuzz [y_l, y_r] |",
              "|---:|---:|---:|---:|"]
    for e in res["grids"]:
        lines.append(f"| {e['rules']} | {e.get('pyit2fls_max_abs_diff', float('nan')):.1e} | "
                     f"{e.get('ferrifuzz_max_abs_diff', float('nan')):.1e} | "
                     f"{e.get('ferrifuzz_interval_max_abs_diff', float('nan')):.1e} |")
    lines += ["", "## Batch throughput, evaluations per second, one thread", "",
              "fahv: `kernels.it2_output_batch` (y and phi for every row). PyIT2FLS: `IT2TSK.evaluate` "
              "per row (y only). ferrifuzz: `FuzzySystem.compute_batch` (y only).", "",
              "| rules | " + " | ".join(f"fahv {m}" for m in METHOD_NAMES)
              + " | fahv exact via `evaluate` | PyIT2FLS IT2TSK | ferrifuzz batch "
                "| ferrifuzz `evaluate` loop | exact / PyIT2FLS | exact / ferrifuzz |",
              "|---:|" + "---:|" * (len(METHOD_NAMES) + 6)]
    for e in res["grids"]:
        f = e["fahv"]
        row = [str(e["rules"])] + [fmt(f[m]) for m in METHOD_NAMES]
        row += [fmt(f["exact via IT2FLS.evaluate"]), fmt(e.get("pyit2fls")), fmt(e.get("ferrifuzz")),
                fmt(e.get("ferrifuzz_evaluate_loop")),
                f"{e['ratio_vs_pyit2fls']:.0f}x" if e.get("ratio_vs_pyit2fls") else "n/a",
                f"{e['ratio_vs_ferrifuzz']:.1f}x" if e.get("ratio_vs_ferrifuzz") else "n/a"]
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "## Single-call latency of `it2_output` (p = 3, 3 sets each, M = 27), ns per call",
              "", "| method | ns/call |", "|---|---:|"]
    for k, v in lat.items():
        lines.append(f"| {k} | {v:.0f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller samples")
    ap.add_argument("--baseline", default=DEFAULT_BASELINE,
                    help=f"git revision of the kernels to compare with (default {DEFAULT_BASELINE})")
    ap.add_argument("--peers", action="store_true", help="also time PyIT2FLS and ferrifuzz")
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    pin = pin_one_cpu()
    info = machine_info(pin)
    print("fahv.fuzzy benchmark,", pin, flush=True)
    print_machine()
    base = load_baseline(args.baseline)
    cmp_res = compare(base, args.quick)
    text = f"Baseline: kernels.py at {args.baseline}\n\n" + report_compare(cmp_res)
    data = {"machine": info, "baseline": args.baseline, "compare": cmp_res}
    if args.peers:
        res = run(args.quick)
        lat = latency(args.quick)
        text += "\n\n" + report(info, res, lat)
        data.update({"throughput": res, "latency_ns": lat})
    print()
    print(text)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(data, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
