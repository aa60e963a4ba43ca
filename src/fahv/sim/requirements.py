"""Requirements as data: named limits on a run's measures, with units and reasons.

The shipped set is ``data/requirements.toml`` (the paper study); a study may load another file.
Each requirement names a measure of :func:`fahv.sim.results.metrics_from_raw`, a ``max`` or ``min``
limit, and ``when`` it applies (``all`` cases, only the ``nominal`` model or only ``perturbed``
ones). A run that did not complete fails every requirement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from fahv.config import ConfigError, check_choice, check_fields, check_range, read_toml, show

__all__ = ["Requirement", "Requirements", "load_requirements", "default_requirements",
           "check_requirements", "all_met", "failed_names"]

WHEN = ("all", "nominal", "perturbed")
#: Largest magnitude of a requirement's limit (any measure of a run is far below it).
LIMIT_MAX = 1e12


@dataclass(frozen=True)
class Requirement:
    """One named limit on one measure.

    Attributes
    ----------
    name : str
    measure : str
        Key of the run's measures.
    max, min : float or None
        Upper or lower limit (one of them).
    unit : str
    when : {"all", "nominal", "perturbed"}
    reason : str
    """

    name: str
    measure: str
    unit: str
    reason: str
    max: float | None = None
    min: float | None = None
    when: str = "all"

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.name.strip():
            raise ConfigError("requirement: key 'name' must not be empty")
        if (self.max is None) == (self.min is None):
            raise ConfigError(f"requirement {self.name!r}: give exactly one of 'max' and 'min'")
        check_choice(f"requirement {self.name!r}: when", self.when, WHEN)
        if not self.reason.strip():
            raise ConfigError(f"requirement {self.name!r}: a 'reason' is required")
        for k in ("max", "min"):
            if getattr(self, k) is not None:
                check_range(f"requirement {self.name!r}: {k}", getattr(self, k), -LIMIT_MAX,
                            LIMIT_MAX, unit=self.unit)
        known = measure_names()
        if self.measure not in known:
            raise ConfigError(f"requirement {self.name!r}: 'measure' = {show(self.measure)} is "
                              f"not a measure of a run; allowed: {sorted(known)}")

    def applies(self, case: str) -> bool:
        """Whether the requirement applies to an uncertainty case."""
        return self.when == "all" or (self.when == "nominal") == (case == "nominal")

    def check(self, metrics: dict) -> dict:
        """``{name, measure, value, limit, kind, unit, ok, reason}`` for one run's measures."""
        value = metrics.get(self.measure, math.nan)
        value = float(value) if isinstance(value, (int, float)) else math.nan
        completed = metrics.get("status") == "completed"
        limit = self.max if self.max is not None else self.min
        within = value <= limit if self.max is not None else value >= limit
        return {"name": self.name, "measure": self.measure, "value": value, "limit": limit,
                "kind": "max" if self.max is not None else "min", "unit": self.unit,
                "ok": bool(completed and math.isfinite(value) and within), "reason": self.reason}


@dataclass(frozen=True)
class Requirements:
    """A named set of requirements and the measurement settings they need.

    Attributes
    ----------
    name, description : str
    final_window : float
        The oscillation and elevator-rate measures use the last ``final_window`` s of a run.
    oscillation_cutoff : float
        Cutoff of the second-order Butterworth high-pass filter on q, rad/s.
    items : tuple of Requirement
    source : str
    """

    name: str
    description: str
    final_window: float
    oscillation_cutoff: float
    items: tuple[Requirement, ...] = field(default_factory=tuple)
    source: str = ""

    def __post_init__(self) -> None:
        check_fields(self)
        check_range("measures.final_window", self.final_window, 0.0, 1e5, lo_open=True, unit="s")
        check_range("measures.oscillation_cutoff", self.oscillation_cutoff, 0.0, 1e4,
                    lo_open=True, unit="rad/s")
        bad = [r for r in self.items if not isinstance(r, Requirement)]
        if bad:
            raise ConfigError(f"requirements: 'items' must hold Requirement objects, got "
                              f"{show(bad[0])}")

    def applicable(self, case: str) -> tuple[Requirement, ...]:
        """The requirements that apply to an uncertainty case."""
        return tuple(r for r in self.items if r.applies(case))

    def names(self) -> tuple[str, ...]:
        """Names of every requirement, in file order."""
        return tuple(r.name for r in self.items)


def measure_names() -> frozenset[str]:
    """Names of every measure of a run (:func:`fahv.sim.results.metrics_from_raw`)."""
    global _MEASURES
    if _MEASURES is None:
        import numpy as np

        from fahv.sim import loop as lp
        from fahv.sim.results import metrics_from_raw

        m = metrics_from_raw(np.zeros(lp.N_METRICS), 0.005, np.zeros(lp.N_LOOP_DIAG),
                             lp.STATUS_OK, 0.0)
        _MEASURES = frozenset(m)
    return _MEASURES


_MEASURES: frozenset[str] | None = None


def _parse(data: dict[str, Any], source: str) -> Requirements:
    try:
        return _parse_checked(data, source)
    except ConfigError as exc:
        if str(exc).startswith(f"{source}: "):
            raise
        raise ConfigError(f"{source}: {exc}") from None


def _parse_checked(data: dict[str, Any], source: str) -> Requirements:
    allowed = {"name", "description", "measures", "requirement"}
    unknown = set(data) - allowed
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    for k in ("name", "description"):
        if k in data and not isinstance(data[k], str):
            raise ConfigError(f"key '{k}' must be a string, got {show(data[k])}")
    measures = data.get("measures", {})
    if not isinstance(measures, dict):
        raise ConfigError(f"key 'measures' must be a table, got {show(measures)}")
    for k in measures:
        if k not in ("final_window", "oscillation_cutoff"):
            raise ConfigError(f"{source}: unknown key 'measures.{k}'; allowed: "
                              "['final_window', 'oscillation_cutoff']")
    final_window = measures.get("final_window", 60.0)
    cutoff = measures.get("oscillation_cutoff", 3.0)
    check_range("measures.final_window", final_window, 0.0, 1e5, lo_open=True, unit="s")
    check_range("measures.oscillation_cutoff", cutoff, 0.0, 1e4, lo_open=True, unit="rad/s")
    final_window, cutoff = float(final_window), float(cutoff)
    items = []
    fields = {"name", "measure", "max", "min", "unit", "when", "reason"}
    entries = data.get("requirement", [])
    if not isinstance(entries, list):
        raise ConfigError(f"key 'requirement' must be an array of tables ([[requirement]]), got "
                          f"{show(entries)}")
    for k, raw in enumerate(entries):
        if not isinstance(raw, dict):
            raise ConfigError(f"{source}: requirement #{k + 1} must be a table")
        bad = set(raw) - fields
        if bad:
            raise ConfigError(f"{source}: requirement #{k + 1}: unknown key(s) {sorted(bad)}; "
                              f"allowed: {sorted(fields)}")
        missing = {"name", "measure", "unit", "reason"} - set(raw)
        if missing:
            raise ConfigError(f"{source}: requirement #{k + 1}: missing {sorted(missing)}")
        try:
            items.append(Requirement(**raw))
        except TypeError as exc:
            raise ConfigError(f"{source}: requirement #{k + 1}: {exc}") from None
    names = [r.name for r in items]
    if len(set(names)) != len(names):
        raise ConfigError(f"{source}: requirement names must be unique, got {names}")
    if not items:
        raise ConfigError(f"{source}: no [[requirement]] entries")
    return Requirements(name=str(data.get("name", "requirements")),
                        description=str(data.get("description", "")), final_window=final_window,
                        oscillation_cutoff=cutoff, items=tuple(items), source=source)


def load_requirements(path: str | Path | None = None) -> Requirements:
    """Requirements from a TOML file (default: the shipped paper-study set)."""
    if path is None:
        return default_requirements()
    return _parse(read_toml(path), str(path))


def default_requirements() -> Requirements:
    """The shipped requirements of the paper study (``data/requirements.toml``)."""
    ref = resources.files("fahv") / "data" / "requirements.toml"
    with resources.as_file(ref) as p:
        return _parse(read_toml(p), "requirements.toml")


def check_requirements(metrics: dict, case: str,
                       requirements: Requirements | None = None) -> list[dict]:
    """Every applicable requirement checked against a run's measures (see :meth:`Requirement.check`)."""
    reqs = requirements or default_requirements()
    return [r.check(metrics) for r in reqs.applicable(case)]


def all_met(results: list[dict]) -> bool:
    """True when every checked requirement holds."""
    return all(r["ok"] for r in results)


def failed_names(results: list[dict]) -> list[str]:
    """Names of the requirements that do not hold."""
    return [r["name"] for r in results if not r["ok"]]
