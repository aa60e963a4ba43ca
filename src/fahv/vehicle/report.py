"""Trim-and-poles report: the logic of ``fahv trim`` (tables, provenance line, JSON).

>>> from fahv.vehicle.report import trim_report
>>> rep = trim_report(7846.4, 85000.0)
>>> round(rep.trim.alpha, 7), [p.label for p in rep.poles][:2]
(0.0219, ['short period', 'altitude'])
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fahv.vehicle.envelope import Envelope, actuator_violation, envelope_violation
from fahv.vehicle.linearise import _sort_poles, linearise
from fahv.vehicle.parameters import VehicleParameters, default_parameters, load_parameters
from fahv.vehicle.trim import TrimResult, trim_level
from fahv.vehicle.uncertainty import apply_perturbation, net_direct_lift, uncertainty_case

__all__ = ["Pole", "TrimReport", "label_poles", "trim_report", "provenance_line",
           "render_trim_report", "write_json"]

SUBSTITUTE_NOTE = ("the canard and flexible-coupling coefficients are substitutes (the published "
                   "values could not be obtained), see docs/vehicle.md")


@dataclass(frozen=True)
class Pole:
    """One open-loop eigenvalue with its mode label."""

    value: complex
    label: str

    def as_dict(self) -> dict:
        return {"real": float(self.value.real), "imag": float(self.value.imag),
                "label": self.label}


@dataclass(frozen=True, eq=False)
class TrimReport:
    """Everything ``fahv trim`` prints."""

    trim: TrimResult
    poles: tuple[Pole, ...]
    params: VehicleParameters          # the truth model that was trimmed (perturbed if a case)
    nominal: VehicleParameters         # the set as loaded
    uncertainty: str
    seed: int | None
    provenance: str
    net_direct_lift: float
    warnings: tuple[str, ...] = field(default_factory=tuple)

    def as_dict(self) -> dict:
        """JSON-serialisable content."""
        return {
            "trim": self.trim.as_dict(),
            "poles": [p.as_dict() for p in self.poles],
            "parameter_set": {"name": self.nominal.name, "source": self.nominal.source,
                              "provenance": dict(self.nominal.provenance),
                              "statement": self.provenance},
            "uncertainty": {"case": self.uncertainty, "seed": self.seed,
                            "perturbation": {k: (list(v) if isinstance(v, tuple) else v)
                                             for k, v in self.params.perturbation.items()},
                            "net_direct_lift_CL_de_plus_k_ec_CL_dc": self.net_direct_lift},
            "k_ec": self.params.k_ec,
            "warnings": list(self.warnings),
        }


def label_poles(poles, params: VehicleParameters | None = None) -> list[str]:
    """Name the mode of each open-loop pole: short period, bending i, phugoid or altitude.

    Rules: a real pole with ``|s| < 1e-3`` is the altitude mode; a pole with ``|s| < 0.5`` the
    phugoid; a complex pole whose imaginary part is within 30 % of a modal frequency
    ``omega_i`` a bending mode; other real poles the short period; anything else ``other``.
    """
    omega = np.asarray((params or default_parameters())["omega"], dtype=float)
    out = []
    for s in np.asarray(poles, dtype=complex):
        mag = abs(s)
        if abs(s.imag) < 1e-9 and mag < 1e-3:
            out.append("altitude")
        elif mag < 0.5:
            out.append("phugoid")
        elif abs(s.imag) > 1e-9 and np.any(np.abs(abs(s.imag) - omega) < 0.3 * omega):
            i = int(np.argmin(np.abs(abs(s.imag) - omega)))
            out.append(f"bending {i + 1}")
        elif abs(s.imag) < 1e-9:
            out.append("short period")
        else:
            out.append("other")
    return out


def _is_default(params: VehicleParameters) -> bool:
    ref = default_parameters()
    return dict(params.values) == dict(ref.values)


def provenance_line(params: VehicleParameters) -> str:
    """One sentence on where the set's numbers come from, naming the substitutes."""
    prov = dict(params.provenance)
    says_substitute = any("substitute" in str(prov.get(k, "")).lower()
                          for k in ("canard", "flexible_coupling"))
    if _is_default(params) or says_substitute:
        head = (f"Parameter set '{params.name}' ({params.source}): public curve-fit rigid "
                "aerodynamics, thrust and atmosphere; literature m, Iyy and modal data; "
                if _is_default(params) else
                f"Parameter set '{params.name}' ({params.source}): ")
        return head + SUBSTITUTE_NOTE + "."
    if prov:
        groups = "; ".join(f"{k}: {v}" for k, v in prov.items())
        return f"Parameter set '{params.name}' ({params.source}), provenance as given: {groups}."
    return (f"Parameter set '{params.name}' ({params.source}): no provenance given in the file "
            "(the shipped default set uses substitute canard and flexible-coupling "
            "coefficients).")


def trim_report(V: float = 7846.4, h: float = 85000.0, params: VehicleParameters | str | Path |
                None = None, *, uncertainty: str = "nominal", seed: int | None = None,
                envelope: Envelope | None = None) -> TrimReport:
    """Trim the truth model at ``(V, h)``, linearise, and label the open-loop poles.

    Parameters
    ----------
    V, h : float
        Velocity (ft/s) and altitude (ft).
    params : VehicleParameters, path, or None
        The nominal set, or a TOML file to load it from (default: the shipped set).
    uncertainty : {"nominal", "plus30", "minus30", "random30"}
        Aerodynamic uncertainty case applied to the truth model (docs/vehicle.md).
    seed : int, optional
        Seed of ``random30``.

    envelope : Envelope, optional
        The envelope the trim is checked against (default: :class:`Envelope`).

    Raises
    ------
    ConfigError
        A seed outside [0, 2^63 - 1].
    ParameterError
        Bad parameter file or unknown uncertainty case (or random30 without seed).
    TrimError
        No trim at ``(V, h)``.
    """
    if seed is not None:
        from fahv.config import check_int
        from fahv.sim.scenario import SEED_MAX

        check_int("seed", seed, 0, SEED_MAX)
    if params is None:
        nominal = default_parameters()
    elif isinstance(params, VehicleParameters):
        nominal = params
    else:
        nominal = load_parameters(params)
    truth = apply_perturbation(nominal, uncertainty_case(uncertainty, seed))
    tr = trim_level(V, h, truth)
    A, _ = linearise(tr.x, tr.u, truth)
    poles = _sort_poles(np.linalg.eigvals(A))
    labels = label_poles(poles, truth)
    env = envelope or Envelope()
    warnings = []
    w = envelope_violation(tr.x, env, tr.u)
    if w:
        warnings.append(f"trim outside the envelope of the curve fit: {w}")
    w = actuator_violation(tr.phi, tr.delta_e, tr.delta_c, env)
    if w:
        warnings.append(f"trim outside the actuator limits: {w}")
    return TrimReport(
        trim=tr, poles=tuple(Pole(complex(p), lab) for p, lab in zip(poles, labels)),
        params=truth, nominal=nominal, uncertainty=uncertainty, seed=seed,
        provenance=provenance_line(nominal), net_direct_lift=net_direct_lift(truth),
        warnings=tuple(warnings),
    )


def render_trim_report(rep: TrimReport, console=None) -> None:
    """Print the trim and pole tables with rich."""
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    tr = rep.trim
    case = rep.uncertainty + (f" (seed {rep.seed})" if rep.uncertainty == "random30" else "")
    console.print(f"Trim at V = {tr.V:g} ft/s, h = {tr.h:g} ft, gamma = {tr.gamma:g} rad; "
                  f"uncertainty case: {case}", markup=False, highlight=False)
    t = Table(title="Trim")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("unit / note")
    t.add_row("alpha", f"{tr.alpha:.7f}", f"rad ({math.degrees(tr.alpha):.4f} deg)")
    t.add_row("phi", f"{tr.phi:.6f}", "fuel equivalence ratio")
    t.add_row("delta_e", f"{tr.delta_e:.6f}", f"rad ({math.degrees(tr.delta_e):.4f} deg)")
    t.add_row("delta_c", f"{tr.delta_c:.6f}",
              f"rad ({math.degrees(tr.delta_c):.4f} deg), k_ec = {rep.params.k_ec:g}")
    for i, e in enumerate(tr.eta):
        t.add_row(f"eta{i + 1}", f"{e:.6g}", "static modal displacement")
    t.add_row("residual", f"{tr.residual:.2e}", "max |xdot| at trim (hdot excluded)")
    if rep.uncertainty != "nominal":
        t.add_row("CL_de + k_ec CL_dc", f"{rep.net_direct_lift:.5g}",
                  "net direct lift of the ganged surfaces (truth model), 1/rad")
    console.print(t)
    pt = Table(title="Open-loop poles at the trim")
    pt.add_column("#", justify="right")
    pt.add_column("real, 1/s", justify="right")
    pt.add_column("imag, rad/s", justify="right")
    pt.add_column("mode")
    for i, p in enumerate(rep.poles):
        pt.add_row(str(i + 1), f"{p.value.real:+.5g}", f"{p.value.imag:+.5g}", p.label)
    console.print(pt)
    for w in rep.warnings:
        console.print(f"warning: {w}", markup=False, highlight=False)
    console.print(rep.provenance, markup=False, highlight=False)


def write_json(rep: TrimReport, path: str | Path) -> Path:
    """Write :meth:`TrimReport.as_dict` as JSON, atomically (a temporary file renamed into place:
    a failed write leaves no file, not an empty or truncated one).

    Parameters
    ----------
    rep : TrimReport
        The report.
    path : str or Path
        The JSON file (its folder must exist).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        When the file cannot be written (no folder, read-only, full disk).
    """
    from fahv.sim.results import atomic_write, jsonable

    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(2, "No such file or directory", str(path.parent))
    with atomic_write(path, "w") as fh:
        fh.write(json.dumps(jsonable(rep.as_dict()), indent=2) + "\n")
    return path
