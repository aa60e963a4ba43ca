"""Figures and the Markdown report of a controller comparison (:mod:`fahv.sim.compare`).

- ``overlay_paper.png``: the controllers overlaid on the paper scenario, one column per case
  (nominal, plus30, minus30): altitude and velocity tracking errors, angle of attack, elevator;
- ``distributions.png``: the distributions over the paired random30 draws (empirical cumulative
  distributions of the tracking and elevator-rate measures; lost runs never reach the top, their
  share is the gap below 1), with the requirement limits;
- ``pass_fail.png``: which single runs (paper cases, manoeuvre library) each controller passes,
  fails or loses, and its success rate over the draws;
- ``report.md``: the ranking, the table, where each controller fails and the paired comparisons.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fahv.sim.results import atomic_write, md_code

__all__ = ["write_figures", "write_report_md", "ranking"]

_DEG = 180.0 / math.pi


def _colors(n: int):
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return [cmap(k % 10) for k in range(n)]


def _figure_overlay(result):
    import matplotlib.pyplot as plt

    from fahv.sim.compare import PAPER_CASES

    cases = [c for c in PAPER_CASES if any((n, c) in result.traces for n in result.controllers)]
    if not cases:
        return None
    panels = (("e_h", "e_h (ft)", 1.0), ("e_V", "e_V (ft/s)", 1.0), ("alpha", "alpha (deg)", _DEG),
              ("delta_e", "delta_e (deg)", _DEG))
    fig, ax = plt.subplots(len(panels), len(cases), figsize=(4.2 * len(cases), 9.5),
                           sharex=True, squeeze=False)
    colors = _colors(len(result.controllers))
    for j, case in enumerate(cases):
        for k, n in enumerate(result.controllers):
            tr = result.traces.get((n, case))
            if tr is None:
                continue
            for i, (sig, _, sc) in enumerate(panels):
                ax[i, j].plot(tr["t"], np.asarray(tr[sig]) * sc, color=colors[k], lw=1.0,
                              label=n if (i == 0 and j == 0) else None)
        ax[0, j].set_title(f"paper scenario, {case}")
        ax[-1, j].set_xlabel("t (s)")
    for i, (_, label, _) in enumerate(panels):
        ax[i, 0].set_ylabel(label)
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.legend(loc="upper center", ncol=min(len(result.controllers), 6), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _figure_distributions(result):
    import matplotlib.pyplot as plt

    reqs = next(iter(result.requirements.values()), None)
    limits = {}
    if reqs is not None:
        for q in reqs.items:
            if q.max is not None:
                limits[q.measure] = q.max
    panels = (("max_abs_e_h_settled", "max |e_h| after settle (ft)"),
              ("max_abs_e_V_settled", "max |e_V| after settle (ft/s)"),
              ("rms_e_h", "RMS e_h (ft)"),
              ("max_abs_delta_e_rate_deg", "max elevator rate (deg/s)"))
    fig, ax = plt.subplots(2, 2, figsize=(10, 7.5), squeeze=False)
    colors = _colors(len(result.controllers))
    any_data = False
    for a, (col, label) in zip(ax.flat, panels):
        for k, n in enumerate(result.controllers):
            rows = [r for r in result.rows if r["controller"] == n and r["set"] == "draws"]
            if not rows:
                continue
            v = np.array([r[col] if r["status"] == "completed" else np.inf for r in rows])
            v = np.sort(v[np.isfinite(v) & (v > 0)])
            if not v.size:
                continue
            any_data = True
            y = np.arange(1, v.size + 1) / len(rows)
            a.step(v, y, where="post", color=colors[k], label=n)
        if col in limits:
            a.axvline(limits[col], color="k", ls="--", lw=0.8, label="requirement")
        a.set_xscale("log")
        a.set_xlabel(label)
        a.set_ylabel("share of draws")
        a.set_ylim(0, 1.02)
        a.grid(alpha=0.3, which="both")
    if not any_data:
        plt.close(fig)
        return None
    handles, labels = ax[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 7), frameon=False)
    fig.suptitle("paired random30 draws (lost runs: the gap below 1)", y=0.94, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return fig


def _single_columns(result) -> list[tuple[str, str]]:
    cols = []
    for r in result.rows:
        if r["set"] != "draws" and (r["scenario"], r["case"]) not in cols:
            cols.append((r["scenario"], r["case"]))
    return cols


def _figure_pass_fail(result):
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    cols = _single_columns(result)
    if not cols:
        return None
    names = list(result.controllers)
    grid = np.full((len(names), len(cols)), np.nan)
    for r in result.rows:
        if r["set"] == "draws":
            continue
        i, j = names.index(r["controller"]), cols.index((r["scenario"], r["case"]))
        grid[i, j] = 0 if r["success"] else (2 if r["status"] != "completed" else 1)
    fig, ax = plt.subplots(figsize=(1.1 * len(cols) + 3.5, 0.55 * len(names) + 2.2))
    ax.imshow(grid, cmap=ListedColormap(["#4caf50", "#ffb300", "#e53935"]), vmin=0, vmax=2,
              aspect="auto")
    text = {0: "pass", 1: "fail", 2: "lost"}
    for i in range(len(names)):
        for j in range(len(cols)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, text[int(grid[i, j])], ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(cols)))
    ax.set_xticklabels([f"{s}\n{c}" for s, c in cols], rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)))
    rates = {}
    for n in names:
        d = [r for r in result.rows if r["controller"] == n and r["set"] == "draws"]
        rates[n] = f" ({100 * np.mean([r['success'] for r in d]):.0f} % of draws)" if d else ""
    ax.set_yticklabels([f"{n}{rates[n]}" for n in names], fontsize=9)
    ax.set_title("single runs against the requirements (pass / fail / lost)", fontsize=10)
    fig.tight_layout()
    return fig


def write_figures(result, out: Path) -> list[Path]:
    """Draw ``overlay_paper.png``, ``distributions.png`` and ``pass_fail.png`` into ``out``.

    Parameters
    ----------
    result : ComparisonResult
        The comparison.
    out : Path
        Output folder.

    Returns
    -------
    list of Path
        The figures written (a figure without data is skipped).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fahv.plots import save_figure

    files: list[Path] = []
    for stem, make in (("overlay_paper", _figure_overlay),
                       ("distributions", _figure_distributions),
                       ("pass_fail", _figure_pass_fail)):
        fig = make(result)
        if fig is None:
            continue
        files += save_figure(fig, out / stem, formats=("png",))
        plt.close(fig)
    return files


def ranking(summary) -> list[str]:
    """Controllers ranked: highest success rate over the draws (all single runs passed as the
    tie-break when there are no draws), then fewest runs lost, then the smallest median of the
    settled altitude error.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`fahv.sim.compare.summary_table`.

    Returns
    -------
    list of str
    """
    def key(rec):
        sr = rec["success_rate"]
        sr = -1.0 if not math.isfinite(sr) else sr
        single = rec["single_runs_passed"] / rec["single_runs"] if rec["single_runs"] else 0.0
        med = rec["max_abs_e_h_settled_median"]
        med = math.inf if not math.isfinite(med) else med
        return (-sr, -single, rec["runs_lost"] + rec["single_runs_lost"], med)

    return [r["controller"] for r in sorted(summary.to_dict(orient="records"), key=key)]


def _num(v, fmt=".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, float) and math.isinf(v):
        return "lost"
    return format(v, fmt)


def _pct(v) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{100 * v:.1f} %"


def write_report_md(result, summary, paired, out: Path) -> Path:
    """Write ``report.md``: ranking, table of measures, where each fails, paired comparisons.

    Parameters
    ----------
    result : ComparisonResult
        The comparison.
    summary : pandas.DataFrame
        :func:`fahv.sim.compare.summary_table` of it.
    paired : pandas.DataFrame
        :func:`fahv.sim.compare.paired_table` of it.
    out : Path
        Output folder.

    Returns
    -------
    Path
        The report.
    """
    from fahv.sim.compare import MEASURES

    st = result.settings
    order = ranking(summary)
    recs = {r["controller"]: r for r in summary.to_dict(orient="records")}
    lines = [f"# Controller comparison: {len(result.controllers)} controllers, "
             f"{st['n_runs']} paired random30 draws, profile {md_code(st['profile'])}", "",
             f"Study seed {st['seed']}; single runs: {', '.join(md_code(s) for s in st['scenarios'])}"
             f" (the paper scenario in its nominal, plus30 and minus30 cases)"
             + (f"; every scenario shortened to {st['duration']:g} s" if st["duration"] else "")
             + f". Wall time {result.wall_time:.0f} s. Model data: public curve fit with "
             "**substitute** canard and flexible-coupling coefficients (docs/provenance.md).", "",
             "Every controller flies the same draws: run i of each has the same coefficient "
             "errors, sensor-noise sequences and initial adaptive weights. A lost run (left the "
             "envelope or non-finite) fails every requirement and counts as worst (+inf, shown "
             "'lost') in the percentiles. Controllers without an observer (state-feedback, "
             "lqr-scheduled) are not judged on the estimation requirements.", "",
             "## Ranking", ""]
    for k, n in enumerate(order, 1):
        r = recs[n]
        lines.append(f"{k}. {md_code(n)}: success {_pct(r['success_rate'])} of the draws "
                     f"(95 % CI {_pct(r['success_ci_lo'])} – {_pct(r['success_ci_hi'])}), "
                     f"{r['runs_lost']} draws lost; single runs passed "
                     f"{r['single_runs_passed']}/{r['single_runs']}")
    lines += ["", "## Measures over the draws (median / 95th percentile / worst)", ""]
    head = "| measure | unit | " + " | ".join(md_code(n) for n in order) + " |"
    lines += [head, "|---|---|" + "---|" * len(order)]
    for col, label, unit, _ in MEASURES:
        cells = [f"{_num(recs[n][f'{col}_median'])} / {_num(recs[n][f'{col}_p95'])} / "
                 f"{_num(recs[n][f'{col}_worst'])}" for n in order]
        lines.append(f"| {label} | {unit} | " + " | ".join(cells) + " |")
    lines.append("| success rate (95 % CI) | | " + " | ".join(
        f"{_pct(recs[n]['success_rate'])} ({_pct(recs[n]['success_ci_lo'])} – "
        f"{_pct(recs[n]['success_ci_hi'])})" for n in order) + " |")
    lines.append("| runs lost | | " + " | ".join(str(recs[n]["runs_lost"]) for n in order) + " |")
    lines += ["", "## Where each fails", ""]
    for n in order:
        singles = [r for r in result.rows if r["controller"] == n and r["set"] != "draws"]
        bad = [r for r in singles if not r["success"]]
        draws = [r for r in result.rows if r["controller"] == n and r["set"] == "draws"]
        counts: dict[str, int] = {}
        for r in draws:
            for f in r["failed_requirements"]:
                counts[f] = counts.get(f, 0) + 1
        txt = []
        if bad:
            txt.append("single runs: " + "; ".join(
                f"{r['scenario']} {r['case']} ({'lost: ' + r['message'].split(';')[0] if r['status'] != 'completed' else ', '.join(r['failed_requirements'])})"
                for r in bad))
        else:
            txt.append(f"passes every single run ({len(singles)})" if singles else "no single runs")
        if counts:
            top = sorted(counts.items(), key=lambda kv: -kv[1])
            txt.append("draws: " + ", ".join(f"{md_code(k)} {v}" for k, v in top))
        elif draws:
            txt.append("draws: every requirement met in every draw")
        lines.append(f"- {md_code(n)}: " + "; ".join(txt))
    if len(paired):
        lines += ["", "## Paired comparisons (a − b over the draws both completed)", "",
                  "Median of the paired differences with a 95 % bootstrap interval, the median "
                  "ratio a/b, the share of draws where a is better and the Wilcoxon signed-rank "
                  "p-value; success: the difference of the success rates (paired bootstrap).", "",
                  "| a | b | measure | n | a | b | a − b (95 % CI) | a/b (95 % CI) | a better | "
                  "Wilcoxon p |", "|---|---|---|---|---|---|---|---|---|---|"]
        ref = order[0]
        focus = [("default", "type1"), ("default", "state-feedback"),
                 ("default", "nominal-backstepping")]
        focus += [(ref, n) for n in order if n != ref]
        seen = set()
        for a, b in focus:
            rows = paired[((paired["a"] == a) & (paired["b"] == b))]
            sign = 1.0
            if not len(rows):
                rows = paired[((paired["a"] == b) & (paired["b"] == a))]
                sign = -1.0
            if not len(rows) or (a, b) in seen or a == b:
                continue
            seen.add((a, b))
            for p in rows.to_dict(orient="records"):
                av, bv = (p["a_value"], p["b_value"]) if sign > 0 else (p["b_value"], p["a_value"])
                lo, hi = sorted((sign * p["diff_ci_lo"], sign * p["diff_ci_hi"]))
                if p["measure"] == "success":
                    lines.append(f"| {md_code(a)} | {md_code(b)} | success | {p['n_pairs']} | "
                                 f"{_pct(av)} | {_pct(bv)} | {_pct(sign * p['difference'])} "
                                 f"({_pct(lo)} – {_pct(hi)}) | | | |")
                    continue
                ratio = p["median_ratio"] if sign > 0 else 1.0 / p["median_ratio"]
                rl, rh = (p["ratio_ci_lo"], p["ratio_ci_hi"]) if sign > 0 else \
                    (1.0 / p["ratio_ci_hi"], 1.0 / p["ratio_ci_lo"])
                better = p["a_better_share"] if sign > 0 else 1.0 - p["a_better_share"]
                lines.append(f"| {md_code(a)} | {md_code(b)} | {p['measure']} | {p['n_pairs']} | "
                             f"{_num(av)} | {_num(bv)} | {_num(sign * p['difference'])} "
                             f"({_num(lo)} – {_num(hi)}) | {_num(ratio)} ({_num(rl)} – "
                             f"{_num(rh)}) | {_pct(better)} | {_num(p['wilcoxon_p'], '.2g')} |")
        lines += ["", "Every pair is in `paired.csv`."]
    lines += ["", "Files: `measures.csv` (this table, every percentile), `runs.csv` (every run), "
              "`paired.csv`, `overlay_paper.png`, `distributions.png`, `pass_fail.png`; the draws "
              "of each controller are a Monte Carlo study in `draws/<controller>/`.", ""]
    path = out / "report.md"
    with atomic_write(path, "w") as fh:
        fh.write("\n".join(lines))
    return path
