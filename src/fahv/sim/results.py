"""Simulation results: labelled time histories, the run measures, and export.

Files are written to a temporary name in the target folder and renamed into place, so an
interrupted save never leaves a truncated file that looks complete.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from fahv.config import to_mapping
from fahv.sim import loop as lp
from fahv.vehicle.eom import STATE_NAMES

__all__ = ["SimulationResult", "atomic_write", "atomic_write_via", "jsonable", "check_formats",
           "md_escape",
           "STATUS_TEXT", "metrics_from_raw"]

STATUS_TEXT = {lp.STATUS_OK: "completed", lp.STATUS_NONFINITE: "non-finite",
               lp.STATUS_ENVELOPE: "left envelope"}
RAD2DEG = 180.0 / math.pi


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb"):
    """Open a temporary file beside ``path`` and rename it to ``path`` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_via(path: str | Path, writer) -> None:
    """Call ``writer(tmp_path)`` for a library that writes by file name, then rename into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part" + path.suffix,
                               dir=path.parent)
    os.close(fd)
    try:
        writer(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def metrics_from_raw(m: np.ndarray, dt: float, final_diag: np.ndarray | None,
                     status: int, wall_time: float | None = None) -> dict[str, float | bool | str]:
    """The run measures from the accumulator array of the compiled loop.

    Internal units (ft, ft/s, rad, rad/s), plus the derived measures the requirements use:
    ``*_deg`` angles in degrees, ``time_at_limit_settled`` (s), ``max_abs_eta``,
    ``rms_q_hp_final_deg`` (deg/s, the oscillation measure), ``rms_delta_e_rate_final_deg``
    (deg/s) and ``completed`` (1 or 0).
    """
    idx = {n: i for i, n in enumerate(lp.METRIC_NAMES)}
    n_all = max(m[idx["n_steps"]], 1.0)
    n_set = m[idx["n_steps_settled"]]
    n_fin = m[idx["n_steps_final"]]
    out: dict[str, Any] = {}
    for name in lp.METRIC_NAMES:
        if name.startswith("sum_sq") or name.startswith("n_steps"):
            continue
        out[name] = float(m[idx[name]])
    out["rms_e_V"] = math.sqrt(m[idx["sum_sq_e_V"]] / n_all)
    out["rms_e_h"] = math.sqrt(m[idx["sum_sq_e_h"]] / n_all)
    out["rms_e_V_settled"] = math.sqrt(m[idx["sum_sq_e_V_settled"]] / n_set) if n_set else math.nan
    out["rms_e_h_settled"] = math.sqrt(m[idx["sum_sq_e_h_settled"]] / n_set) if n_set else math.nan
    if n_set == 0:
        for name in list(out):
            if name.endswith("_settled") and not name.startswith("time_"):
                out[name] = math.nan
    fin = (lambda k: math.sqrt(m[idx[k]] / n_fin) * RAD2DEG) if n_fin else (lambda k: math.nan)
    out["rms_q_hp_final_deg"] = fin("sum_sq_q_hp_final")
    out["rms_delta_e_rate_final_deg"] = fin("sum_sq_delta_e_rate_final")
    out["max_abs_delta_e_rate_deg"] = out["max_abs_delta_e_rate"] * RAD2DEG
    out["max_abs_alpha_error_settled_deg"] = out["max_abs_alpha_error_settled"] * RAD2DEG
    out["max_abs_gamma_error_settled_deg"] = out["max_abs_gamma_error_settled"] * RAD2DEG
    out["time_at_limit_settled"] = out["time_sat_phi_settled"] + out["time_sat_delta_e_settled"]
    out["max_abs_eta"] = max(abs(out[f"eta{i}_{b}"]) for i in (1, 2, 3) for b in ("min", "max"))
    out["simulated_time"] = float(m[idx["n_steps"]] * dt)
    if final_diag is not None and final_diag.size:
        out["final_e_V"] = float(final_diag[lp.D_E_V])
        out["final_e_h"] = float(final_diag[lp.D_E_H])
    out["in_envelope"] = bool(status == lp.STATUS_OK)
    out["completed"] = 1.0 if status == lp.STATUS_OK else 0.0
    out["status"] = STATUS_TEXT[int(status)]
    if wall_time is not None:
        out["wall_time"] = float(wall_time)
    return out


@dataclasses.dataclass
class SimulationResult:
    """The outcome of one closed-loop run.

    Attributes
    ----------
    t : ndarray (n,)
        Output times, s.
    states : ndarray (n, k)
        Plant, actuator, reference and controller states, columns ``state_columns``.
    diagnostics : ndarray (n, m)
        The loop's diagnostics (truth tracking errors, measurements, commands, applied inputs,
        limits, gust, observer errors) then the controller's, columns ``diag_columns``.
    metrics : dict
        The run measures (:func:`metrics_from_raw`).
    status : str
        ``completed``, ``left envelope`` or ``non-finite``.
    message : str
        Diagnostic of a stopped run (which bound, when).
    final_state : ndarray
        The last finite closed-loop state.
    config : dict
        The full configuration that produced the run (vehicle, truth perturbation, controller,
        scenario, envelope), JSON-serialisable.
    """

    t: np.ndarray
    states: np.ndarray
    diagnostics: np.ndarray
    metrics: dict
    status: str
    message: str
    final_state: np.ndarray
    config: dict
    wall_time: float = math.nan
    state_columns: tuple = ()
    diag_columns: tuple = ()

    @classmethod
    def from_arrays(cls, *, t, states, diagnostics, metrics_raw, status, steps_done, message,
                    final_state, wall_time, run) -> "SimulationResult":
        final_diag = diagnostics[-1] if len(diagnostics) else None
        metrics = metrics_from_raw(metrics_raw, run.scenario.dt, final_diag, status, wall_time)
        for name, key in (("alpha_hat", "alpha"), ("gamma_hat", "gamma")):
            if name not in run.controller.estimates:   # no estimate: no estimation error
                for m in [k for k in metrics if k.startswith(f"max_abs_{key}_error")]:
                    metrics[m] = math.nan
        config = run_config(run)
        if message:
            last = {n: float(v) for n, v in zip(STATE_NAMES, final_state[: lp.N_PLANT])}
            message = f"{message}; last finite state: " + ", ".join(
                f"{k} = {v:.6g}" for k, v in last.items())
        return cls(t=t, states=states, diagnostics=diagnostics, metrics=metrics,
                   status=STATUS_TEXT[int(status)], message=message,
                   final_state=final_state.copy(), config=config, wall_time=wall_time,
                   state_columns=tuple(run.state_columns), diag_columns=tuple(run.diag_columns))

    # -- access ---------------------------------------------------------------------------
    @property
    def columns(self) -> tuple[str, ...]:
        """Names of every stored signal (states, then diagnostics)."""
        return self.state_columns + self.diag_columns

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name in self.state_columns:
            return self.states[:, self.state_columns.index(name)]
        if name in self.diag_columns:
            return self.diagnostics[:, self.diag_columns.index(name)]
        raise KeyError(f"unknown signal {name!r}; available: t, {', '.join(self.columns)}")

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    def to_dataframe(self):
        """Time histories as a pandas DataFrame indexed by time ``t`` (s)."""
        import pandas as pd

        data = np.hstack([self.states, self.diagnostics])
        df = pd.DataFrame(data, columns=list(self.columns))
        df.insert(0, "t", self.t)
        return df

    def summary(self) -> dict:
        """JSON-serialisable summary: status, message, measures and configuration."""
        return {"status": self.status, "message": self.message, "metrics": self.metrics,
                "config": self.config}

    # -- export ---------------------------------------------------------------------------
    def save(self, out_dir: str | Path, *, formats: Iterable[str] = ("parquet",),
             stem: str = "run") -> dict[str, Path]:
        """Write the time histories and a JSON summary into ``out_dir``.

        Parameters
        ----------
        out_dir : path
            Folder (created if needed).
        formats : iterable of {"parquet", "csv", "mat"}
            Time-history formats; the JSON summary ``<stem>.json`` is always written.
        stem : str
            File name stem.

        Returns
        -------
        dict
            Format -> path written.
        """
        formats = check_formats(formats)
        out_dir = Path(out_dir)
        written: dict[str, Path] = {}
        df = self.to_dataframe()
        if "parquet" in formats:
            p = out_dir / f"{stem}.parquet"
            atomic_write_via(p, lambda tmp: df.to_parquet(tmp, index=False))
            written["parquet"] = p
        if "csv" in formats:
            p = out_dir / f"{stem}.csv"
            atomic_write_via(p, lambda tmp: df.to_csv(tmp, index=False))
            written["csv"] = p
        if "mat" in formats:
            from scipy.io import savemat

            p = out_dir / f"{stem}.mat"
            mdict = {k: df[k].to_numpy() for k in df.columns}
            mdict["metrics"] = {k: (v if not isinstance(v, bool) else int(v))
                                for k, v in self.metrics.items()}
            atomic_write_via(p, lambda tmp: savemat(tmp, mdict, do_compression=True))
            written["mat"] = p
        p = out_dir / f"{stem}.json"
        with atomic_write(p, "w") as fh:
            json.dump(jsonable(self.summary()), fh, indent=2)
        written["json"] = p
        return written


RESULT_FORMATS = ("parquet", "csv", "mat")


def check_formats(formats: Iterable[str]) -> list[str]:
    """Validate time-history format names (before a long run, not after it)."""
    formats = list(formats)
    bad = [f for f in formats if f not in RESULT_FORMATS]
    if bad:
        raise ValueError(f"unknown result format(s) {bad}; allowed: {list(RESULT_FORMATS)}")
    return formats


def md_escape(text: Any) -> str:
    """A user-supplied name made safe inside Markdown: one line, no table or code delimiters."""
    out = " ".join(str(text).split())
    for ch in "\\`*_|[]<>#":
        out = out.replace(ch, "\\" + ch)
    return out


def jsonable(obj: Any) -> Any:
    """Plain JSON types (non-finite floats become null) from nested dicts, tuples and numpy."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    return obj


def run_config(run) -> dict:
    """The full configuration of a prepared run as plain data."""
    from fahv.vehicle.uncertainty import net_direct_lift

    cfg = {
        "vehicle": {"name": run.vehicle.name, "source": run.vehicle.source,
                    "provenance": dict(run.vehicle.provenance), "values": run.vehicle.as_dict()},
        "truth": {"perturbation": {k: (list(v) if isinstance(v, tuple) else v)
                                   for k, v in run.truth.perturbation.items()},
                  "net_direct_lift_CL_de_plus_k_ec_CL_dc": net_direct_lift(run.truth)},
        "controller": run.controller.describe(),
        "scenario": to_mapping(run.scenario),
        "profile": to_mapping(run.profile),
        "requirements": {"name": run.requirements.name, "source": run.requirements.source},
        "envelope": to_mapping(run.envelope),
        "noise_key": [int(k) for k in run.key],
        "substitute_data_note": ("canard and flexible-coupling coefficients of the default set are "
                                 "SUBSTITUTES (docs/provenance.md), not the published values"),
    }
    sizes = getattr(run.controller, "theta_sizes", None)
    if sizes is not None:
        from fahv.control.fuzzy_backstepping import C_THETA

        o = lp.Z_CTRL + C_THETA
        cfg["theta0"] = [run.z0[o + sum(sizes[:k]):o + sum(sizes[:k + 1])].tolist()
                         for k in range(4)]
    return cfg
