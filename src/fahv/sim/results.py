"""Simulation results: labelled time histories, the measures of SPEC section 5, and export.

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
from fahv.sim import closed_loop as cl
from fahv.vehicle.eom import STATE_NAMES

__all__ = ["SimulationResult", "atomic_write", "atomic_write_via", "jsonable", "check_formats",
           "STATUS_TEXT", "metrics_from_raw"]

STATUS_TEXT = {cl.STATUS_OK: "completed", cl.STATUS_NONFINITE: "non-finite",
               cl.STATUS_ENVELOPE: "left envelope"}
COLUMN_NAMES = tuple(STATE_NAMES) + cl.CONTROLLER_STATE_NAMES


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
    """The measures of SPEC 5 from the accumulator array of the compiled loop."""
    idx = {n: i for i, n in enumerate(cl.METRIC_NAMES)}
    n_all = max(m[idx["n_steps"]], 1.0)
    n_set = m[idx["n_steps_settled"]]
    out: dict[str, Any] = {}
    for name in cl.METRIC_NAMES:
        if name.startswith("sum_sq") or name.startswith("n_steps"):
            continue
        out[name] = float(m[idx[name]])
    out["rms_e_V"] = math.sqrt(m[idx["sum_sq_e_V"]] / n_all)
    out["rms_e_h"] = math.sqrt(m[idx["sum_sq_e_h"]] / n_all)
    out["rms_e_V_settled"] = math.sqrt(m[idx["sum_sq_e_V_settled"]] / n_set) if n_set else math.nan
    out["rms_e_h_settled"] = math.sqrt(m[idx["sum_sq_e_h_settled"]] / n_set) if n_set else math.nan
    if n_set == 0:
        for name in list(out):
            if name.endswith("_settled") and not name.startswith("time_sat"):
                out[name] = math.nan
    out["simulated_time"] = float(m[idx["n_steps"]] * dt)
    if final_diag is not None and final_diag.size:
        out["final_e_V"] = float(final_diag[cl.D_E_V])
        out["final_e_h"] = float(final_diag[cl.D_E_H])
    out["in_envelope"] = bool(status == cl.STATUS_OK)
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
    states : ndarray (n, 25)
        Plant and controller states, columns :data:`COLUMN_NAMES` (theta norms are diagnostics).
    diagnostics : ndarray (n, N_DIAG)
        References, errors, virtual controls, inputs, F_hat, gains, theta norms, observer errors,
        columns :data:`fahv.sim.closed_loop.DIAG_NAMES`.
    metrics : dict
        The measures of SPEC section 5.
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

    @classmethod
    def from_arrays(cls, *, t, states, diagnostics, metrics_raw, status, steps_done, message,
                    final_state, wall_time, run) -> "SimulationResult":
        final_diag = diagnostics[-1] if len(diagnostics) else None
        metrics = metrics_from_raw(metrics_raw, run.scenario.dt, final_diag, status, wall_time)
        config = run_config(run)
        if message:
            last = {n: float(v) for n, v in zip(STATE_NAMES, final_state[: cl.N_PLANT])}
            message = f"{message}; last finite state: " + ", ".join(
                f"{k} = {v:.6g}" for k, v in last.items())
        return cls(t=t, states=states, diagnostics=diagnostics, metrics=metrics,
                   status=STATUS_TEXT[int(status)], message=message,
                   final_state=final_state.copy(), config=config, wall_time=wall_time)

    # -- access ---------------------------------------------------------------------------
    @property
    def columns(self) -> tuple[str, ...]:
        return COLUMN_NAMES + cl.DIAG_NAMES

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name in COLUMN_NAMES:
            return self.states[:, COLUMN_NAMES.index(name)]
        if name in cl.DIAG_NAMES:
            return self.diagnostics[:, cl.DIAG_NAMES.index(name)]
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

    return {
        "vehicle": {"name": run.vehicle.name, "source": run.vehicle.source,
                    "provenance": dict(run.vehicle.provenance), "values": run.vehicle.as_dict()},
        "truth": {"perturbation": {k: (list(v) if isinstance(v, tuple) else v)
                                   for k, v in run.truth.perturbation.items()},
                  "net_direct_lift_CL_de_plus_k_ec_CL_dc": net_direct_lift(run.truth)},
        "controller": to_mapping(run.controller),
        "scenario": to_mapping(run.scenario),
        "envelope": to_mapping(run.envelope),
        "theta0": [run.z0[cl.Z_THETA + sum(run.theta_sizes[:k]):
                          cl.Z_THETA + sum(run.theta_sizes[:k + 1])].tolist() for k in range(4)],
        "substitute_data_note": ("canard and flexible-coupling coefficients of the default set are "
                                 "SUBSTITUTES (SPEC 2.2), not the published values"),
    }
