"""The performance bounds of the paper study (controller issue), checked against a run's measures.

With the ``default`` preset, for each of nominal, plus30 and minus30 in the paper scenario:
after the first 10 s |e_h| <= 3 ft and |e_V| <= 1.5 ft/s; over the whole run |e_h| <= 5 ft and
|e_V| <= 2 ft/s; after 10 s |gamma - gamma_hat| <= 0.05 deg and |alpha - alpha_hat| <= 0.1 deg
(nominal) or 0.25 deg (perturbed); after 10 s no input at its limit; the bending states bounded;
the run inside the envelope throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Bound", "PAPER_BOUNDS", "check_bounds", "ETA_BOUND"]

#: |eta_i| above this (modal units; the trim deflection is 0.594) counts as unbounded bending.
ETA_BOUND = 5.0


@dataclass(frozen=True)
class Bound:
    name: str
    metric: str
    limit: float
    unit: str
    scale: float = 1.0   # metric (internal units) * scale -> shown units


PAPER_BOUNDS = (
    Bound("|e_h| after 10 s", "max_abs_e_h_settled", 3.0, "ft"),
    Bound("|e_V| after 10 s", "max_abs_e_V_settled", 1.5, "ft/s"),
    Bound("|e_h| whole run", "max_abs_e_h", 5.0, "ft"),
    Bound("|e_V| whole run", "max_abs_e_V", 2.0, "ft/s"),
    Bound("|gamma - gamma_hat| after 10 s", "max_abs_gamma_error_settled", 0.05, "deg",
          180.0 / math.pi),
)


def _alpha_bound(case: str) -> Bound:
    limit = 0.1 if case == "nominal" else 0.25
    return Bound("|alpha - alpha_hat| after 10 s", "max_abs_alpha_error_settled", limit, "deg",
                 180.0 / math.pi)


def check_bounds(metrics: dict, case: str) -> list[dict]:
    """Each bound with its value and whether it holds: a list of dicts
    ``{name, value, limit, unit, ok}``. A run that stopped early fails every bound it did not reach.
    """
    rows = []
    completed = metrics.get("status") == "completed"
    for b in PAPER_BOUNDS + (_alpha_bound(case),):
        v = metrics.get(b.metric, math.nan) * b.scale
        ok = completed and math.isfinite(v) and v <= b.limit
        rows.append({"name": b.name, "value": v, "limit": b.limit, "unit": b.unit, "ok": ok})
    sat = metrics.get("time_sat_phi_settled", math.nan) + metrics.get("time_sat_delta_e_settled",
                                                                       math.nan)
    rows.append({"name": "time at an input limit after 10 s", "value": sat, "limit": 0.0,
                 "unit": "s", "ok": completed and sat == 0.0})
    eta = max(abs(metrics.get(k, math.nan)) for k in
              ("eta1_min", "eta1_max", "eta2_min", "eta2_max", "eta3_min", "eta3_max"))
    rows.append({"name": "max |eta_i| (bending bounded)", "value": eta, "limit": ETA_BOUND,
                 "unit": "", "ok": completed and math.isfinite(eta) and eta <= ETA_BOUND})
    rows.append({"name": "inside the envelope throughout", "value": float(completed),
                 "limit": 1.0, "unit": "", "ok": completed})
    return rows
