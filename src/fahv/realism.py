"""``fahv realism``: the paper scenario flown through each realism element alone and all together.

Each element changes one part of the ``ideal`` loop (the paper's): altitude noise; velocity and
pitch-rate noise with a gyro bias; a sampled flight computer at 100 Hz and at 50 Hz; actuator
dynamics; a discrete gust; then the whole ``realistic`` profile. Every run is judged against the
requirements by name; a lost vehicle is reported with the time and the bound it crossed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from pathlib import Path
from typing import Callable, Sequence

from fahv.control.settings import PRESETS, controller_preset
from fahv.reproduce import PROVENANCE_TEXT, STUDY_CASES
from fahv.sim.profiles import profile_preset
from fahv.sim.requirements import (Requirements, all_met, check_requirements, default_requirements,
                                   failed_names)
from fahv.sim.results import (atomic_write, check_output_folder, folder_lock, jsonable, md_code,
                              md_escape, remove_stale, sweep_partial, write_manifest)
from fahv.sim.run import simulate
from fahv.sim.scenario import Scenario, paper_scenario

__all__ = ["REALISM_ELEMENTS", "realism_profiles", "realism_study"]

#: Each element: (name, description, overrides of the ideal profile). ``realistic`` is the file.
REALISM_ELEMENTS = (
    ("ideal", "the paper's loop", {}),
    ("altitude noise", "h: white noise 1 ft per 5 ms sample",
     {"sensors": {"h": {"sigma": 1.0}}}),
    ("V and q noise", "V: 0.1 ft/s, q: 0.01 deg/s white noise, 0.005 deg/s gyro bias",
     {"sensors": {"V": {"sigma": 0.1}, "q": {"sigma_deg": 0.01, "bias_deg": 0.005}}}),
    ("sampled 100 Hz", "flight computer at 100 Hz, zero-order hold",
     {"flight_computer": {"mode": "sampled", "rate": 100.0}}),
    ("sampled 50 Hz", "flight computer at 50 Hz, zero-order hold",
     {"flight_computer": {"mode": "sampled", "rate": 50.0}}),
    ("actuators", "elevator 50 rad/s, zeta 0.7, 60 deg/s; fuel lag 0.1 s",
     {"actuators": {"elevator": {"model": "second-order", "bandwidth": 50.0, "damping": 0.7,
                                 "rate_limit_deg": 60.0},
                    "fuel": {"model": "first-order", "time_constant": 0.1}}}),
    ("gust", "1-cosine vertical gust, 30 ft/s peak, 1 s long, at t = 60 s",
     {"gust": {"kind": "one-minus-cosine", "amplitude": 30.0, "t_start": 60.0,
               "duration": 1.0}}),
    ("realistic", "the whole 'realistic' profile", None),
)


def realism_profiles():
    """``[(name, description, RealismProfile)]`` of the study."""
    ideal = profile_preset("ideal")
    out = []
    for name, desc, overrides in REALISM_ELEMENTS:
        prof = profile_preset("realistic") if overrides is None else ideal.with_overrides(overrides)
        out.append((name, desc, prof))
    return out


def realism_study(out_dir: str | Path = "results/realism", *,
                  presets: Sequence[str] = ("default", "nominal-backstepping"),
                  cases: Sequence[str] = STUDY_CASES, scenario: Scenario | None = None,
                  requirements: Requirements | None = None,
                  progress: Callable[[str], None] | None = None) -> dict:
    """Run the realism study and write ``realism.md``, ``realism.csv`` and ``realism.json``.

    Parameters
    ----------
    out_dir : path
        Output folder.
    presets : sequence of str
        Controller presets.
    cases : sequence of str
        Uncertainty cases.
    scenario : Scenario, optional
        Default: the paper scenario (its profile is replaced by each element's).
    requirements : Requirements, optional
        Default: the shipped requirements.
    progress : callable, optional
        Called with a line of text after each run.

    Returns
    -------
    dict
        ``records`` (one per element, preset and case) and ``files`` written.
    """
    out = check_output_folder(out_dir, what="output folder")
    with folder_lock(out, "fahv realism"):
        sweep_partial(out, recursive=False)
        remove_stale(out, ("realism.md", "realism.csv", "realism.json"), owner="fahv realism")
        return _study(out, presets, cases, scenario, requirements, progress)


def _study(out, presets, cases, scenario, requirements, progress) -> dict:
    base = scenario or paper_scenario()
    requirements = requirements or default_requirements()
    records = []
    t0 = time.perf_counter()
    for element, desc, prof in realism_profiles():
        for preset in presets:
            ctrl = controller_preset(preset) if preset in PRESETS else preset   # a block preset
            for case in cases:
                r = simulate(None, ctrl, base.replace(uncertainty=case, profile_overrides={}),
                             profile=prof, requirements=requirements)
                checked = check_requirements(r.metrics, case, requirements)
                m = r.metrics
                rec = {"element": element, "description": desc, "preset": preset, "case": case,
                       "status": r.status, "message": r.message, "met": all_met(checked),
                       "failed": failed_names(checked), "metrics": m}
                records.append(rec)
                if progress:
                    progress(f"{element:16s} {preset:20s} {case:8s} {r.status:14s} "
                             f"{'met' if rec['met'] else 'NOT met: ' + ', '.join(rec['failed'])}")
    wall = time.perf_counter() - t0
    files = _write(out, records, base, requirements, wall)
    return {"records": records, "files": files}


_COLUMNS = (("max abs e_h >10 s (ft)", "max_abs_e_h_settled"),
            ("max abs e_V >10 s (ft/s)", "max_abs_e_V_settled"),
            ("alpha err >10 s (deg)", "max_abs_alpha_error_settled_deg"),
            ("q osc. RMS (deg/s)", "rms_q_hp_final_deg"),
            ("max elevator rate (deg/s)", "max_abs_delta_e_rate_deg"))


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.3g}"


def _outcome(rec) -> str:
    if rec["status"] != "completed":
        return f"**lost**: {md_escape(rec['message'].split(';')[0])}"
    if rec["met"]:
        return "every requirement met"
    return "misses " + ", ".join(md_code(n) for n in rec["failed"])


def _write(out: Path, records, scenario, requirements, wall) -> list[Path]:
    header = ["element", "preset", "case", "status"] + [c[0] for c in _COLUMNS] + ["outcome"]
    lines = ["# Realism study: the paper scenario through sensors, sampling, actuators and gusts",
             "", PROVENANCE_TEXT, "",
             f"Scenario {md_code(scenario.name)} ({scenario.duration} s), requirements "
             f"{md_code(requirements.name)} (docs/requirements.md). Each element changes one "
             "part of the ideal loop; `realistic` is the whole shipped profile "
             "(docs/realism.md).", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["element", "preset", "case", "status", "met", "failed"] + [c[1] for c in _COLUMNS])
    for rec in records:
        m = rec["metrics"]
        vals = [m.get(key, math.nan) for _, key in _COLUMNS]
        lines.append(f"| {rec['element']} | {md_escape(rec['preset'])} | {rec['case']} | "
                     f"{rec['status']} | " + " | ".join(_fmt(v) for v in vals)
                     + f" | {_outcome(rec)} |")
        w.writerow([rec["element"], rec["preset"], rec["case"], rec["status"], rec["met"],
                    ";".join(rec["failed"])] + vals)
    lines += ["", "Elements: " + "; ".join(f"**{n}**: {d}" for n, d, _ in REALISM_ELEMENTS),
              "", f"Wall time of the study: {wall:.1f} s.", ""]
    files = [out / "realism.md", out / "realism.csv", out / "realism.json"]
    with atomic_write(files[0], "w") as fh:
        fh.write("\n".join(lines))
    with atomic_write(files[1], "w") as fh:
        fh.write(buf.getvalue())
    with atomic_write(files[2], "w") as fh:
        json.dump(jsonable({"records": records, "provenance": PROVENANCE_TEXT}), fh, indent=2)
    write_manifest(out, files, written_by="fahv realism")
    return files
