"""``fahv reproduce``: the paper's simulation study.

Runs the paper scenario for the uncertainty cases nominal, plus30 and minus30 with each controller
preset, writes the paper's Fig. 3 and Fig. 4 (PNG and PDF), a metrics table (Markdown and CSV),
the time histories and a short report that states where the model data come from.

Every input (presets, cases, formats, scenario, profile) is checked before the first run, and the
output folder is locked, checked writable and cleared of the files of an earlier reproduction
(figures, tables, runs; other files are left alone) before anything is computed; the manifest
``manifest.json`` is written last.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Callable, Sequence

from fahv.config import ConfigError
from fahv.control.settings import controller_preset
from fahv.sim.profiles import RealismProfile, load_profile
from fahv.sim.requirements import Requirements, all_met, check_requirements, default_requirements
from fahv.sim.results import (RESULT_FORMATS, atomic_write, check_formats, check_output_folder,
                              folder_lock, jsonable, md_code, md_escape, remove_stale,
                              sweep_partial, write_manifest)
from fahv.sim.run import prepare, run_prepared
from fahv.vehicle.uncertainty import UNCERTAINTY_CASES
from fahv.sim.scenario import Scenario, paper_scenario
from fahv.vehicle.parameters import VehicleParameters, default_parameters

__all__ = ["reproduce_paper", "STUDY_CASES", "metrics_table_rows", "metrics_data_table",
           "METRICS_CSV_COLUMNS", "PROVENANCE_TEXT",
           "stale_patterns", "check_presets"]

STUDY_CASES = ("nominal", "plus30", "minus30")
STUDY_PRESETS = ("default", "full-scaled", "paper", "nominal-backstepping")
BASELINE = "nominal-backstepping"

PROVENANCE_TEXT = (
    "Model data: the rigid lift, drag and moment coefficients, the thrust polynomial, S, cbar, zT "
    "and the atmosphere are the public curve-fit set; m, Iyy and the modal data are literature "
    "values not checked against the primary table; the canard and flexible-coupling coefficients "
    "are SUBSTITUTES (the published values of the paper's reference [3] could not be obtained), "
    "calibrated so that the paper's initial state is an exact trim (docs/provenance.md). Results therefore "
    "show this controller on this substitute model, not the paper's exact vehicle."
)

_TABLE_COLUMNS = [
    ("preset", "preset", None), ("case", "case", None), ("status", "status", None),
    ("max |e_V| (ft/s)", "max_abs_e_V", 1.0), ("max |e_V| >10 s", "max_abs_e_V_settled", 1.0),
    ("RMS e_V >10 s", "rms_e_V_settled", 1.0),
    ("max |e_h| (ft)", "max_abs_e_h", 1.0), ("max |e_h| >10 s", "max_abs_e_h_settled", 1.0),
    ("RMS e_h >10 s", "rms_e_h_settled", 1.0),
    ("max |alpha err| >10 s (deg)", "max_abs_alpha_error_settled", 180 / math.pi),
    ("max |gamma err| >10 s (deg)", "max_abs_gamma_error_settled", 180 / math.pi),
    ("phi range", ("phi_min", "phi_max"), 1.0),
    ("delta_e range (deg)", ("delta_e_min", "delta_e_max"), 180 / math.pi),
    ("alpha range (deg)", ("alpha_min", "alpha_max"), 180 / math.pi),
    ("q range (deg/s)", ("q_min", "q_max"), 180 / math.pi),
    ("eta1 range", ("eta1_min", "eta1_max"), 1.0),
    ("t saturated >10 s (s)", ("time_sat_phi_settled", "time_sat_delta_e_settled"), None),
    ("final e_V", "final_e_V", 1.0), ("final e_h", "final_e_h", 1.0),
    ("simulated (s)", "simulated_time", 1.0), ("wall (s)", "wall_time", 1.0),
    ("requirements met", "requirements_met", None),
]


#: The columns of ``metrics.csv`` after ``preset, case, status``: run measures under their names
#: in ``run.json``, in the same units (ft, ft/s, rad, rad/s, s; ``metrics_units.csv``), ranges as
#: ``*_min``/``*_max`` pairs, then ``requirements_met``.
METRICS_CSV_COLUMNS = (
    "max_abs_e_V", "max_abs_e_V_settled", "rms_e_V_settled",
    "max_abs_e_h", "max_abs_e_h_settled", "rms_e_h_settled",
    "max_abs_alpha_error_settled", "max_abs_gamma_error_settled",
    "phi_min", "phi_max", "delta_e_min", "delta_e_max", "alpha_min", "alpha_max",
    "q_min", "q_max", "eta1_min", "eta1_max", "time_at_limit_settled",
    "final_e_V", "final_e_h", "simulated_time", "wall_time",
)


def metrics_data_table(records: Sequence[dict]) -> tuple[list[str], list[str], list[list]]:
    """``metrics.csv`` as data: column names, their units and the rows (numbers, not text).

    Parameters
    ----------
    records : sequence of dict
        Run records (``preset``, ``case``, ``metrics``, ``requirements``).

    Returns
    -------
    columns : list of str
        ``preset, case, status``, :data:`METRICS_CSV_COLUMNS`, ``requirements_met``.
    units : list of str
        The unit of each column (``""`` for text columns, ``1`` for ``requirements_met``).
    rows : list of list
        One row per run; a missing or non-finite measure is an empty cell.
    """
    from fahv.sim.results import metric_unit

    columns = ["preset", "case", "status", *METRICS_CSV_COLUMNS, "requirements_met"]
    units = ["", "", "", *(metric_unit(c) for c in METRICS_CSV_COLUMNS), "1"]
    rows = []
    for rec in records:
        m = rec["metrics"]
        vals = [m.get(c) for c in METRICS_CSV_COLUMNS]
        vals = ["" if v is None or not math.isfinite(v) else repr(float(v)) for v in vals]
        rows.append([rec["preset"], rec["case"], m["status"], *vals,
                     int(all_met(rec["requirements"]))])
    return columns, units, rows


def stale_patterns() -> tuple[str, ...]:
    """The files a reproduction writes (glob patterns): removed when a new one starts."""
    runs = tuple(f"runs/*_{case}.{ext}" for case in UNCERTAINTY_CASES
                 for ext in (*RESULT_FORMATS, "json"))
    return ("fig3.png", "fig3.pdf", "fig4.png", "fig4.pdf", "fig3_*.png", "fig3_*.pdf",
            "fig4_*.png", "fig4_*.pdf", "metrics.csv", "metrics_units.csv", "metrics.md",
            "report.md",
            "summary.json") + runs


def check_presets(presets: Sequence[str], allow_blocks: bool = False) -> list:
    """The settings of each preset, in order; every name checked before any run.

    Parameters
    ----------
    presets : sequence of str
        Controller preset names.
    allow_blocks : bool
        Also accept the presets of other controller blocks (``robust``, ``lqr-scheduled``, ...;
        :func:`fahv.control.presets.block_preset_names`); their names are returned as they are.

    Raises
    ------
    ConfigError
        For an empty list, a repeated name or an unknown preset (naming it and the presets).
    """
    if isinstance(presets, str):
        presets = [presets]
    presets = list(presets)
    if not presets:
        raise ConfigError("--preset: give at least one controller preset")
    seen = set()
    for p in presets:
        if p in seen:
            raise ConfigError(f"--preset {p!r} is given twice; give each preset once")
        seen.add(p)
    if allow_blocks:
        from fahv.control.presets import block_preset_names
        from fahv.control.settings import PRESETS

        blocks = block_preset_names()
        for p in presets:
            if p not in PRESETS and p not in blocks:
                raise ConfigError(f"unknown controller preset {p!r}; allowed: "
                                  f"{list(PRESETS) + list(blocks)}")
        return [controller_preset(p) if p in PRESETS else p for p in presets]
    return [controller_preset(p) for p in presets]


def _fmt(v) -> str:
    if isinstance(v, str):
        return md_escape(v)
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    a = abs(v)
    if a != 0 and (a < 1e-3 or a >= 1e5):
        return f"{v:.3e}"
    return f"{v:.4g}"


def metrics_table_rows(records: Sequence[dict]) -> tuple[list[str], list[list]]:
    """Header and rows (raw values) of the metrics table for a list of run records."""
    header = [c[0] for c in _TABLE_COLUMNS]
    rows = []
    for rec in records:
        m = rec["metrics"]
        row = []
        for _, key, scale in _TABLE_COLUMNS:
            if key in ("preset", "case"):
                row.append(rec[key])
            elif key == "status":
                row.append(m["status"])
            elif key == "requirements_met":
                row.append(all_met(rec["requirements"]))
            elif isinstance(key, tuple) and scale is None:
                row.append(m[key[0]] + m[key[1]])
            elif isinstance(key, tuple):
                row.append(f"[{_fmt(m[key[0]] * scale)}, {_fmt(m[key[1]] * scale)}]")
            else:
                row.append(m.get(key, math.nan) * scale if scale else m.get(key))
        rows.append(row)
    return header, rows


def _markdown_table(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(_fmt(v) for v in r) + " |")
    return "\n".join(out)


def reproduce_paper(out_dir: str | Path = "results/paper", *, presets: Sequence[str] = STUDY_PRESETS,
                    cases: Sequence[str] = STUDY_CASES, vehicle: VehicleParameters | None = None,
                    scenario: Scenario | None = None, formats: Sequence[str] = ("parquet",),
                    profile: RealismProfile | str | None = None,
                    requirements: Requirements | None = None,
                    progress: Callable[[str], None] | None = None, title: bool = True,
                    note: bool = True) -> dict:
    """Run the paper study and write figures, tables, time histories and a report.

    Parameters
    ----------
    out_dir : path
        Output folder.
    presets : sequence of str
        Controller presets; the figures are drawn for each, the first is the headline.
    cases : sequence of str
        Uncertainty cases.
    vehicle : VehicleParameters, optional
        Nominal parameter set (default: shipped set).
    scenario : Scenario, optional
        Default: the paper scenario; its ``uncertainty`` is replaced by each case.
    formats : sequence of str
        Time-history formats (parquet, csv, mat).
    profile : RealismProfile, ``"ideal"``, ``"realistic"`` or path, optional
        Realism profile (default: the scenario's, ``ideal`` for the paper scenario).
    requirements : Requirements, optional
        Requirements each run is judged against (default: the shipped set).
    progress : callable, optional
        Called with a line of text after each run.
    title : bool
        Title the figures with the controller preset.
    note : bool
        Footer the figures with the substitute-data note.

    Returns
    -------
    dict
        ``records`` (per run: preset, case, metrics, requirements, message) and ``files``.
    """
    controllers = check_presets(presets)
    presets = list(presets) if not isinstance(presets, str) else [presets]
    cases = [cases] if isinstance(cases, str) else list(cases)
    if not cases:
        raise ConfigError("cases: give at least one uncertainty case")
    for case in cases:
        if case not in UNCERTAINTY_CASES:
            raise ConfigError(f"unknown uncertainty case {case!r}; allowed: "
                              f"{list(UNCERTAINTY_CASES)}")
    if len(set(cases)) != len(cases):
        raise ConfigError(f"cases {cases}: each case once")
    formats = check_formats(formats)
    vehicle = vehicle or default_parameters()
    base = scenario or paper_scenario()
    prof = load_profile(profile if profile is not None else base.profile)
    prof = prof.with_overrides(base.profile_overrides)
    base = base.replace(profile_overrides={})
    requirements = requirements or default_requirements()
    # every run prepared (checked) before the first is computed or anything is written
    prepared = [[prepare(vehicle, ctrl, base.replace(uncertainty=case), profile=prof,
                         requirements=requirements) for case in cases] for ctrl in controllers]
    out = check_output_folder(out_dir, what="output folder")
    with folder_lock(out, "fahv reproduce"):
        sweep_partial(out)
        remove_stale(out, stale_patterns(), owner="fahv reproduce")
        return _reproduce(out, presets, cases, prepared, vehicle, base, formats, prof,
                          requirements, progress, title, note)


def _reproduce(out, presets, cases, prepared, vehicle, base, formats, prof, requirements,
               progress, with_title=True, note=True) -> dict:
    from fahv.plots import figure_states, figure_tracking, save_figure
    import csv
    import io

    records = []
    files: list[Path] = []
    t_start = time.perf_counter()
    for preset, runs in zip(presets, prepared):
        results = {}
        for case, run in zip(cases, runs):
            r = run_prepared(run)
            results[case] = r
            checked = check_requirements(r.metrics, case, requirements)
            rec = {"preset": preset, "case": case, "profile": prof.name, "metrics": r.metrics,
                   "requirements": checked, "message": r.message,
                   "evidence": stop_evidence(r) if not r.completed else ""}
            records.append(rec)
            files += list(r.save(out / "runs", formats=formats, stem=f"{preset}_{case}").values())
            if progress:
                ok = all_met(checked)
                progress(f"{preset:20s} {case:8s} {r.status:14s} wall {r.wall_time:6.2f} s  "
                         f"max|e_h|>10s {r.metrics['max_abs_e_h_settled']:.3g} ft  "
                         f"max|e_V|>10s {r.metrics['max_abs_e_V_settled']:.3g} ft/s  "
                         f"requirements {'met' if ok else 'NOT met'}")
        suffix = "" if preset == presets[0] else f"_{preset}"
        title = f"controller preset '{preset}'" if with_title else None
        files += save_figure(figure_tracking(results, title=title, note=note),
                             out / f"fig3{suffix}")
        files += save_figure(figure_states(results, title=title, note=note),
                             out / f"fig4{suffix}")

    header, rows = metrics_table_rows(records)
    md_table = _markdown_table(header, rows)
    columns, units, data = metrics_data_table(records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    w.writerows(data)
    with atomic_write(out / "metrics.csv", "w") as fh:
        fh.write(buf.getvalue())
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["column", "unit"])
    w.writerows(zip(columns, units))
    with atomic_write(out / "metrics_units.csv", "w") as fh:
        fh.write(buf.getvalue())
    with atomic_write(out / "metrics.md", "w") as fh:
        fh.write(md_table + "\n")
    files += [out / "metrics.csv", out / "metrics_units.csv", out / "metrics.md"]
    report = _report_text(records, md_table, vehicle, base, presets,
                          time.perf_counter() - t_start, prof, requirements)
    with atomic_write(out / "report.md", "w") as fh:
        fh.write(report)
    with atomic_write(out / "summary.json", "w") as fh:
        json.dump(jsonable({"records": records, "provenance": PROVENANCE_TEXT}), fh, indent=2)
    files += [out / "report.md", out / "summary.json"]
    write_manifest(out, files, written_by="fahv reproduce", presets=list(presets),
                   cases=list(cases))
    return {"records": records, "files": files}


def stop_evidence(r) -> str:
    """Why a stopped run was lost, from its own time histories: the fuzzy terms at t = 0 against
    the size of the true unknown dynamics, and when each input first hit its limit."""
    import numpy as np

    parts = []
    g_alpha0 = float(r["g_gamma"][0] * r["alpha"][0])
    parts.append(
        f"at t = 0 the fuzzy terms were F_hat_gamma = {r['fuzzy_gamma'][0]:.3g} rad/s, "
        f"F_hat_alpha = {r['fuzzy_alpha'][0]:.3g} rad/s, F_hat_q = {r['fuzzy_q'][0]:.3g} rad/s^2 "
        f"and F_hat_V = {r['fuzzy_V'][0]:.3g} ft/s^2, while the true F_gamma is of the order of "
        f"g_gamma alpha = {g_alpha0:.2g} rad/s")
    for name, flag in (("delta_e", "sat_delta_e"), ("phi", "sat_phi")):
        hit = np.flatnonzero(r[flag] > 0.5)
        if hit.size:
            parts.append(f"{name} first reached its limit at t = {r.t[hit[0]]:.3g} s")
    parts.append(f"max |q| = {np.degrees(np.max(np.abs(r['q']))):.3g} deg/s, "
                 f"max |eta1| = {np.max(np.abs(r['eta1'])):.3g} before the stop")
    return "; ".join(parts)


def _baseline_comparison(records) -> list[str]:
    """What the adaptive fuzzy terms add: the default preset against the baseline without them."""
    by = {(r["preset"], r["case"]): r["metrics"] for r in records}
    cases = [c for (p, c) in by if p == "default" and ("nominal-backstepping", c) in by]
    if not cases:
        return []
    deg = 180 / math.pi
    out = ["", "## Comparison with the baseline (adaptation off)", "",
           "`nominal-backstepping` is ours, not the paper's: the `default` preset with beta_k = 0 and "
           "theta = 0, i.e. the same observer-based backstepping on the nominal control-oriented "
           "model without the IT2 fuzzy terms. Ratios > 1 mean the adaptive controller is better.",
           "", "| case | measure | default | baseline | baseline / default |", "|---|---|---|---|---|"]
    for c in cases:
        a, b = by[("default", c)], by[("nominal-backstepping", c)]
        for label, key, sc in (("max abs e_V after 10 s (ft/s)", "max_abs_e_V_settled", 1.0),
                               ("max abs e_h after 10 s (ft)", "max_abs_e_h_settled", 1.0),
                               ("max abs alpha error after 10 s (deg)",
                                "max_abs_alpha_error_settled", deg)):
            va, vb = a.get(key, math.nan) * sc, b.get(key, math.nan) * sc
            ratio = vb / va if va and math.isfinite(va) and math.isfinite(vb) else math.nan
            out.append(f"| {c} | {label} | {_fmt(va)} | {_fmt(vb)} | {_fmt(ratio)} |")
    return out


def _report_text(records, md_table, vehicle, scenario, presets, wall, profile,
                 requirements) -> str:
    lines = [
        "# Paper study: adaptive IT2 fuzzy output-feedback control of the FAHV",
        "",
        "Liu, Pu, Yi, *Adaptive Type-2 Fuzzy Output Feedback Control for Flexible Air-breathing "
        "Hypersonic Vehicles*, simulation study reproduced by `fahv reproduce`.",
        "",
        "## Model data",
        "",
        PROVENANCE_TEXT,
        "",
        f"Parameter set: {md_code(vehicle.name)} from {md_code(vehicle.source)}.",
        "",
        "## Scenario",
        "",
        f"V0 = {scenario.initial_state.V} ft/s, h0 = {scenario.initial_state.h} ft; commands "
        f"+{scenario.commands.V_step} ft/s and +{scenario.commands.h_step} ft through second-order "
        f"prefilters (omega_n = {scenario.prefilters.V_omega} rad/s); {scenario.duration} s, "
        f"RK4 step {scenario.dt} s; uncertainty cases: 0 % and +/-30 % in every T, D, L, M "
        "coefficient (the controller uses the nominal values).",
        "",
        f"Realism profile {md_code(profile.name)}"
        + (" (the paper's loop: exact continuous measurements, continuous controller, instant "
           "actuators)." if profile.is_ideal else f": {md_escape(profile.description)}."),
        "",
        "## Measures",
        "",
        md_table,
        "",
        f"## Requirements per run ({md_code(requirements.name)}, docs/requirements.md)",
        "",
    ]
    for rec in records:
        bad = [b for b in rec["requirements"] if not b["ok"]]
        head = f"- **{md_escape(rec['preset'])} / {rec['case']}**: "
        m = rec["metrics"]
        if rec["message"]:
            lines.append(head + f"the vehicle was lost ({m['status']}), so no requirement holds; "
                         f"before the stop max |e_h| = {_fmt(m['max_abs_e_h'])} ft and max |e_V| = "
                         f"{_fmt(m['max_abs_e_V'])} ft/s.")
            lines.append(f"  - when: {md_escape(rec['message'])}")
            lines.append(f"  - why (evidence): {md_escape(rec['evidence'])}")
        elif not bad:
            lines.append(head + "every requirement met.")
        else:
            lines.append(head + "not met: " + "; ".join(
                f"{md_code(b['name'])} = {_fmt(b['value'])} {md_escape(b['unit'])} ({b['kind']} "
                f"{_fmt(b['limit'])})"
                for b in bad))
    lines += _baseline_comparison(records)
    lines += [
        "",
        "## Figures",
        "",
        f"`fig3.png`/`fig3.pdf` and `fig4.png`/`fig4.pdf`: preset {md_code(presets[0])}; the "
        "other presets "
        "as `fig3_<preset>` and `fig4_<preset>`. Time histories: `runs/<preset>_<case>.*` with a "
        "JSON summary of each run (full configuration included).",
        "",
        f"Total wall time of the study: {wall:.1f} s (the first run's wall time includes loading "
        "or compiling the kernels).",
        "",
    ]
    return "\n".join(lines)
