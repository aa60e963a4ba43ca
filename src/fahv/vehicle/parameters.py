"""Vehicle parameter sets: schema, TOML loading with validation, and the flat array the kernels read.

A parameter set is data (docs/vehicle.md, "Data and provenance"). :class:`VehicleParameters` is a
frozen dataclass holding every coefficient of equations (7)-(11) plus the mass, geometry, atmosphere
and structural data of equations (1)-(6). It is read from a TOML file (:func:`load_parameters`) and
written back to one (:meth:`VehicleParameters.to_toml`). The compiled kernels read the same numbers
from a flat ``float64`` array whose layout is fixed by :data:`LAYOUT`; the index constants
(``I_M``, ``I_CL_A`` ...) are generated from it so that the layout has one source of truth.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fahv.config import ConfigError, read_toml, show

__all__ = [
    "VehicleParameters",
    "ParameterError",
    "LAYOUT",
    "PARAMETER_NAMES",
    "AERO_COEFFICIENTS",
    "default_parameters",
    "load_parameters",
    "parameters_from_dict",
    "N_PARAMS",
]


class ParameterError(ConfigError):
    """A parameter file or value is invalid; the message names the key and what was expected.

    A :class:`~fahv.config.ConfigError` (and so a ``ValueError``), like every input error.
    """


# (toml group, name, length, lower bound, unit/description). length 0 = scalar, 9 = 3x3 matrix.
# lower bound: "pos" strictly positive, "nonneg" >= 0, None unrestricted.
_SCHEMA: list[tuple[str, str, int, str | None, str]] = [
    ("vehicle", "m", 0, "pos", "mass per unit span, slug/ft"),
    ("vehicle", "Iyy", 0, "pos", "pitch inertia per unit span, slug ft^2/ft"),
    ("vehicle", "S", 0, "pos", "reference area per unit span, ft^2/ft"),
    ("vehicle", "cbar", 0, "pos", "mean aerodynamic chord, ft"),
    ("vehicle", "zT", 0, None, "thrust moment arm, ft"),
    ("vehicle", "g", 0, "pos", "gravitational acceleration, ft/s^2"),
    ("atmosphere", "rho0", 0, "pos", "density at h0, slug/ft^3"),
    ("atmosphere", "h0", 0, None, "reference altitude, ft"),
    ("atmosphere", "hs", 0, "pos", "density scale height, ft"),
    ("structure", "zeta", 3, "nonneg", "modal damping ratios"),
    ("structure", "omega", 3, "pos", "modal natural frequencies, rad/s"),
    ("thrust", "CT_phi_a3", 0, None, "1/rad^3"),
    ("thrust", "CT_phi_a2", 0, None, "1/rad^2"),
    ("thrust", "CT_phi_a", 0, None, "1/rad"),
    ("thrust", "CT_phi_0", 0, None, "-"),
    ("thrust", "CT_a3", 0, None, "1/rad^3"),
    ("thrust", "CT_a2", 0, None, "1/rad^2"),
    ("thrust", "CT_a", 0, None, "1/rad"),
    ("thrust", "CT_0", 0, None, "-"),
    ("thrust", "CT_eta", 3, None, "per unit modal coordinate"),
    ("lift", "CL_a", 0, None, "1/rad"),
    ("lift", "CL_de", 0, None, "1/rad"),
    ("lift", "CL_0", 0, None, "-"),
    ("lift", "CL_dc", 0, None, "1/rad"),
    ("lift", "CL_eta", 3, None, "per unit modal coordinate"),
    ("drag", "CD_a2", 0, None, "1/rad^2"),
    ("drag", "CD_a", 0, None, "1/rad"),
    ("drag", "CD_de2", 0, None, "1/rad^2"),
    ("drag", "CD_de", 0, None, "1/rad"),
    ("drag", "CD_0", 0, None, "-"),
    ("drag", "CD_dc2", 0, None, "1/rad^2"),
    ("drag", "CD_dc", 0, None, "1/rad"),
    ("drag", "CD_eta", 3, None, "per unit modal coordinate"),
    ("moment", "CM_a2", 0, None, "1/rad^2"),
    ("moment", "CM_a", 0, None, "1/rad"),
    ("moment", "CM_0", 0, None, "-"),
    ("moment", "CM_de", 0, None, "1/rad"),
    ("moment", "CM_dc", 0, None, "1/rad"),
    ("moment", "CM_eta", 3, None, "per unit modal coordinate"),
    ("generalized_forces", "N_a2", 3, None, "1/rad^2"),
    ("generalized_forces", "N_a", 3, None, "1/rad"),
    ("generalized_forces", "N_de", 3, None, "1/rad"),
    ("generalized_forces", "N_dc", 3, None, "1/rad"),
    ("generalized_forces", "N_0", 3, None, "-"),
    ("generalized_forces", "N_eta", 9, None, "3x3, row i = mode i"),
]

# Physical ranges (inclusive) beyond the sign bounds: values outside are refused because the model
# is meaningless there (and numerically unsafe: hs -> 0 divides by zero, cbar = 1e30 overflows).
# The shipped set sits two or more orders of magnitude inside every range.
_RANGES: dict[str, tuple[float, float, str]] = {
    "m": (1e-3, 1e7, "slug/ft"), "Iyy": (1e-3, 1e12, "slug ft^2/ft"), "S": (0.1, 1e4, "ft^2/ft"),
    "cbar": (0.1, 1e3, "ft"), "zT": (-1e3, 1e3, "ft"), "g": (1.0, 100.0, "ft/s^2"),
    "rho0": (1e-9, 1e-1, "slug/ft^3"), "h0": (-1e4, 5e5, "ft"), "hs": (1e3, 1e6, "ft"),
    "zeta": (0.0, 10.0, ""), "omega": (1e-3, 1e4, "rad/s"),
}
#: Largest magnitude of a coefficient (thrust, lift, drag, moment, generalized forces) and of k_ec.
COEFFICIENT_LIMIT = 1e6
K_EC_LIMIT = 100.0

# Groups whose coefficients the "x % aerodynamic uncertainty" perturbs (T, D, L, M of (7)-(10)).
_AERO_GROUPS = ("thrust", "lift", "drag", "moment")
AERO_COEFFICIENTS: tuple[str, ...] = tuple(n for g, n, *_ in _SCHEMA if g in _AERO_GROUPS)

# Groups that are documentation only (accepted in a file, not used by the equations).
_INFO_GROUPS = {"canard", "flexible_coupling", "provenance", "meta"}


def _build_layout() -> dict[str, slice]:
    layout: dict[str, slice] = {}
    i = 0
    for _, name, n, *_ in _SCHEMA:
        k = max(n, 1)
        layout[name] = slice(i, i + k)
        i += k
    layout["k_ec"] = slice(i, i + 1)  # derived: -CL_de/CL_dc of the nominal set
    return layout


LAYOUT: dict[str, slice] = _build_layout()
N_PARAMS: int = LAYOUT["k_ec"].stop
PARAMETER_NAMES: tuple[str, ...] = tuple(n for _, n, *_ in _SCHEMA)

# Flat-array index constants, e.g. I_M, I_CL_A, I_CT_ETA (first element of a vector). Kernels import
# these; numba freezes module-level ints as compile-time constants.
for _name, _sl in LAYOUT.items():
    globals()["I_" + _name.upper()] = _sl.start
del _name, _sl


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _to_float(v: Any) -> float:
    try:
        return float(v)
    except OverflowError:
        return math.copysign(math.inf, v)


def _as_value(group: str, name: str, n: int, raw: Any, source: str) -> float | tuple:
    key = f"{group}.{name}"
    if n == 0:
        if not _is_number(raw):
            raise ParameterError(
                f"{source}: key '{key}' must be a number, got {type(raw).__name__} {show(raw)}"
            )
        return _to_float(raw)
    if n == 9:
        ok = (
            isinstance(raw, (list, tuple))
            and len(raw) == 3
            and all(isinstance(r, (list, tuple)) and len(r) == 3 for r in raw)
        )
        if not ok:
            raise ParameterError(f"{source}: key '{key}' must be a 3x3 list of numbers, got "
                                 f"{show(raw)}")
        flat = [v for r in raw for v in r]
    else:
        if not isinstance(raw, (list, tuple)):
            raise ParameterError(
                f"{source}: key '{key}' must be a list of {n} numbers, got {type(raw).__name__} "
                f"{show(raw)}"
            )
        if len(raw) != n:
            raise ParameterError(
                f"{source}: key '{key}' must have length {n}, got length {len(raw)}"
            )
        flat = list(raw)
    for v in flat:
        if not _is_number(v):
            raise ParameterError(f"{source}: key '{key}' must hold numbers only, got {show(v)}")
    return tuple(_to_float(v) for v in flat)


def _check_bound(key: str, value: float | tuple, bound: str | None, source: str) -> None:
    vals = value if isinstance(value, tuple) else (value,)
    name = key.rsplit(".", 1)[-1]
    for v in vals:
        if not math.isfinite(v):
            raise ParameterError(f"{source}: key '{key}' must be finite, got {v!r}")
        if bound == "pos" and not v > 0:
            raise ParameterError(f"{source}: key '{key}' must be > 0 (physical), got {v!r}")
        if bound == "nonneg" and not v >= 0:
            raise ParameterError(f"{source}: key '{key}' must be >= 0, got {v!r}")
        if name in _RANGES:
            lo, hi, unit = _RANGES[name]
            u = f" {unit}" if unit else ""
            if not lo <= v <= hi:
                raise ParameterError(f"{source}: key '{key}' = {v!r}{u} is outside the physical "
                                     f"range [{lo:g}, {hi:g}]{u}")
        elif key.startswith("meta.perturbation."):
            if not -1.0 <= v <= 1.0:
                raise ParameterError(f"{source}: key '{key}' = {v!r} is outside the allowed range "
                                     "[-1, 1] (a relative error)")
        else:
            limit = K_EC_LIMIT if name == "k_ec" else COEFFICIENT_LIMIT
            if not abs(v) <= limit:
                raise ParameterError(f"{source}: key '{key}' = {v!r} is outside the allowed range "
                                     f"[{-limit:g}, {limit:g}]")


def _normalise(name: str, raw: Any, source: str) -> float | tuple:
    """A value of :attr:`VehicleParameters.values` checked and in its canonical form (float, or
    tuple of 3, or row-major tuple of 9 for ``N_eta``, given flat or nested)."""
    n = _length(name)
    group = _group(name)
    if isinstance(raw, np.ndarray) or isinstance(raw, np.generic):
        raw = raw.tolist()
    if n == 9 and isinstance(raw, (list, tuple)) and len(raw) == 9 \
            and not any(isinstance(r, (list, tuple)) for r in raw):
        raw = [list(raw[3 * i:3 * i + 3]) for i in range(3)]
    val = _as_value(group, name, n, raw, source)
    _check_bound(f"{group}.{name}", val, _bound(name), source)
    return val


@dataclass(frozen=True)
class VehicleParameters:
    """A complete FAHV parameter set (docs/vehicle.md).

    Attributes
    ----------
    values : Mapping[str, float | tuple]
        Every coefficient by name (see :data:`PARAMETER_NAMES`); vectors are tuples of 3 floats,
        ``N_eta`` a row-major tuple of 9 floats.
    name : str
        Short name of the set, shown in reports.
    provenance : Mapping[str, str]
        Where each group of numbers comes from (group name -> text).
    source : str
        The file the set was read from, or a description.
    perturbation : Mapping[str, float]
        The relative coefficient errors applied to a nominal set (empty for a nominal set).
    k_ec : float
        Elevator-to-canard gearing, ``delta_c = k_ec * delta_e``, computed as ``-CL_de/CL_dc`` from the
        **nominal** coefficients (kept when the set is perturbed).
    """

    values: Mapping[str, Any]
    name: str = "custom"
    provenance: Mapping[str, str] = field(default_factory=dict)
    source: str = "<in memory>"
    perturbation: Mapping[str, float] = field(default_factory=dict)
    k_ec: float = float("nan")

    def __post_init__(self) -> None:
        missing = [n for n in PARAMETER_NAMES if n not in self.values]
        if missing:
            raise ParameterError(f"{self.source}: missing keys {missing}")
        unknown = [n for n in self.values if n not in LAYOUT or n == "k_ec"]
        if unknown:
            raise ParameterError(
                f"{self.source}: unknown parameter names {unknown}; allowed: {list(PARAMETER_NAMES)}"
            )
        for attr in ("name", "source"):
            if not isinstance(getattr(self, attr), str):
                raise ParameterError(f"{self.source!s}: '{attr}' must be a string, got "
                                     f"{show(getattr(self, attr))}")
        values = {n: _normalise(n, self.values[n], self.source) for n in PARAMETER_NAMES}
        object.__setattr__(self, "values", values)
        if not _is_number(self.k_ec):
            raise ParameterError(f"{self.source}: key 'vehicle.k_ec' must be a number, got "
                                 f"{show(self.k_ec)}")
        k_ec = _to_float(self.k_ec)
        if math.isnan(k_ec):
            k_ec = _derived_k_ec(self.values)
        _check_bound("vehicle.k_ec", k_ec, None, self.source)
        object.__setattr__(self, "k_ec", k_ec)
        if not isinstance(self.perturbation, Mapping):
            raise ParameterError(f"{self.source}: 'perturbation' must be a table, got "
                                 f"{show(self.perturbation)}")

    def __getitem__(self, name: str) -> Any:
        if name == "k_ec":
            return self.k_ec
        return self.values[name]

    def to_array(self) -> np.ndarray:
        """The flat ``float64`` array read by the compiled kernels (layout :data:`LAYOUT`)."""
        p = np.empty(N_PARAMS)
        for name in PARAMETER_NAMES:
            p[LAYOUT[name]] = self.values[name]
        p[LAYOUT["k_ec"]] = self.k_ec
        return p

    def replace(self, **changes: Any) -> "VehicleParameters":
        """A copy with some coefficients changed, e.g. ``params.replace(m=300.0)``.

        ``k_ec`` is recomputed as ``-CL_de/CL_dc`` from the new values when ``CL_de`` or ``CL_dc``
        change, unless given explicitly; otherwise it is kept (so a perturbed set keeps its
        nominal gearing).

        Parameters
        ----------
        **changes
            Coefficient name -> new value (a number, or 3 numbers for a vector, 9 or 3x3 for
            ``N_eta``); ``k_ec`` sets the gearing.

        Raises
        ------
        ParameterError
            On an unknown name, a wrong type or length, or a non-physical value.
        """
        if "k_ec" in changes:
            k_ec = changes.pop("k_ec")
            if not _is_number(k_ec) or math.isnan(_to_float(k_ec)):
                raise ParameterError(f"replace(): key 'vehicle.k_ec' must be a finite number, got "
                                     f"{show(k_ec)}")
        elif {"CL_de", "CL_dc"} & set(changes):
            k_ec = float("nan")
        else:
            k_ec = self.k_ec
        values = dict(self.values)
        for key, val in changes.items():
            if key not in values:
                raise ParameterError(
                    f"unknown parameter '{key}'; allowed: {list(PARAMETER_NAMES)} or k_ec"
                )
            n = _length(key)
            group = _group(key)
            if n == 0:
                raw = val.item() if isinstance(val, np.generic) else val
            else:
                try:
                    flat = [v.item() if isinstance(v, np.generic) else v for v in np.ravel(val)]
                except (TypeError, ValueError):
                    flat = val
                # a 3x3 matrix may be given nested or flat (row-major)
                raw = [flat[3 * i:3 * i + 3] for i in range(3)] if n == 9 and len(flat) == 9 \
                    else flat
            val = _as_value(group, key, n, raw, "replace()")
            _check_bound(f"{group}.{key}", val, _bound(key), "replace()")
            values[key] = val
        try:
            return dataclasses.replace(self, values=values, k_ec=k_ec, name=self.name + "*")
        except ParameterError as exc:
            raise ParameterError(str(exc).replace(f"{self.source}: ", "replace(): ", 1)) from None

    def as_dict(self) -> dict[str, Any]:
        """Plain dictionary (for JSON reports)."""
        out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.values.items()}
        out["k_ec"] = self.k_ec
        return out

    def to_dict(self) -> dict[str, Any]:
        """Nested tables in the layout of ``fahv-parameters.toml`` (the input of
        :func:`parameters_from_dict`).

        ``[meta]`` holds the name and, for a perturbed set, the record ``[meta.perturbation]`` of
        the relative errors already applied to the numbers (not applied again on load).
        ``[provenance]`` holds the provenance texts. ``vehicle.k_ec`` is written only when the
        gearing differs from ``-CL_de/CL_dc`` of the values (a perturbed set keeps its nominal
        gearing, the rigid variant has 0).
        """
        meta: dict[str, Any] = {"name": self.name}
        if self.perturbation:
            meta["perturbation"] = {k: (list(v) if isinstance(v, tuple) else float(v))
                                    for k, v in self.perturbation.items()}
        data: dict[str, Any] = {"meta": meta}
        if self.provenance:
            data["provenance"] = {str(k): str(v) for k, v in self.provenance.items()}
        for g, n, k, *_ in _SCHEMA:
            v = self.values[n]
            if k == 9:
                v = [list(v[3 * i:3 * i + 3]) for i in range(3)]
            elif k:
                v = list(v)
            data.setdefault(g, {})[n] = v
        if self.k_ec != _derived_k_ec(self.values):
            data["vehicle"]["k_ec"] = self.k_ec
        return data

    def to_toml(self) -> str:
        """The set as TOML text that :func:`load_parameters` reads back to an equal set.

        Values, name, provenance, ``k_ec`` and the perturbation record round-trip exactly
        (floats are written with ``repr``); ``source`` becomes the file read.

        Returns
        -------
        str
            TOML in the layout of the shipped ``fahv-parameters.toml``.
        """
        from fahv.config import dump_toml

        head = ("# FAHV parameter set written by fahv (VehicleParameters.to_toml).\n"
                "# Units: ft, s, slug, lbf, rad, per unit span. Layout and provenance: "
                "docs/vehicle.md.\n\n")
        return head + dump_toml(self.to_dict())


def _derived_k_ec(values: Mapping[str, Any]) -> float:
    """The ganging ``k_ec = -CL_de/CL_dc`` that cancels the elevator's direct lift (0 if CL_dc = 0)."""
    cl_dc = values["CL_dc"]
    return float(0.0 if cl_dc == 0.0 else -values["CL_de"] / cl_dc)


def _length(name: str) -> int:
    for _, n, k, *_ in _SCHEMA:
        if n == name:
            return k
    raise KeyError(name)


def _bound(name: str) -> str | None:
    for _, n, _, b, _ in _SCHEMA:
        if n == name:
            return b
    raise KeyError(name)


def _group(name: str) -> str:
    for g, n, *_ in _SCHEMA:
        if n == name:
            return g
    raise KeyError(name)


def parameters_from_dict(data: Mapping[str, Any], *, source: str = "<dict>", name: str | None = None
                         ) -> VehicleParameters:
    """Validate a nested mapping with the layout of ``fahv-parameters.toml`` and build the set.

    Parameters
    ----------
    data : Mapping
        Group name -> table, as read from the TOML file. Besides the coefficients, optional:
        ``vehicle.k_ec`` (the gearing, default ``-CL_de/CL_dc``), ``[meta]`` with ``name`` and the
        record ``[meta.perturbation]`` (coefficient name -> relative error already applied to the
        numbers), ``[provenance]`` (group -> text); ``[canard]`` and ``[flexible_coupling]`` are
        documentation only.
    source : str
        Where the data came from, used in error messages and stored as ``source``.
    name : str, optional
        Name of the set (default: ``meta.name``, else the stem of ``source``).

    Returns
    -------
    VehicleParameters

    Raises
    ------
    ParameterError
        On an unknown or missing group or key, a wrong type or length, or a non-physical value;
        the message names the key and what was expected.
    """
    if not isinstance(data, Mapping):
        raise ParameterError(f"{source}: a parameter set must be a table of groups, got "
                             f"{show(data)}")
    groups = {g for g, *_ in _SCHEMA}
    for g, content in data.items():
        if g not in groups and g not in _INFO_GROUPS:
            raise ParameterError(
                f"{source}: unknown group '[{g}]'; allowed: {sorted(groups | _INFO_GROUPS)}"
            )
        if g in groups and not isinstance(content, Mapping):
            raise ParameterError(f"{source}: '[{g}]' must be a table, got {show(content)}")
    values: dict[str, Any] = {}
    for g in groups:
        table = data.get(g)
        if table is None:
            raise ParameterError(f"{source}: missing group '[{g}]'")
        known = {n for gg, n, *_ in _SCHEMA if gg == g} | ({"k_ec"} if g == "vehicle" else set())
        for key in table:
            if key not in known:
                raise ParameterError(
                    f"{source}: unknown key '{g}.{key}'; allowed in [{g}]: {sorted(known)}"
                )
    for g, n, k, bound, _ in _SCHEMA:
        table = data[g]
        if n not in table:
            raise ParameterError(f"{source}: missing key '{g}.{n}'")
        val = _as_value(g, n, k, table[n], source)
        _check_bound(f"{g}.{n}", val, bound, source)
        values[n] = val
    k_ec = float("nan")
    if "k_ec" in data["vehicle"]:
        k_ec = _as_value("vehicle", "k_ec", 0, data["vehicle"]["k_ec"], source)
        _check_bound("vehicle.k_ec", k_ec, None, source)
    meta = data.get("meta", {})
    if not isinstance(meta, Mapping):
        raise ParameterError(f"{source}: '[meta]' must be a table, got {show(meta)}")
    if "name" in meta and not isinstance(meta["name"], str):
        raise ParameterError(f"{source}: key 'meta.name' must be a string, got "
                             f"{show(meta['name'])}")
    perturbation = _perturbation_record(meta.get("perturbation", {}), source)
    prov = data.get("provenance", {})
    if not isinstance(prov, Mapping):
        raise ParameterError(f"{source}: '[provenance]' must be a table of strings (group -> "
                             f"text), got {show(prov)}")
    for k, v in prov.items():
        if not isinstance(v, str):
            raise ParameterError(f"{source}: '[provenance]' must be a table of strings (group -> "
                                 f"text): key 'provenance.{k}' is {show(v)}")
    return VehicleParameters(
        values=values,
        name=name or str(meta.get("name", Path(source).stem)),
        provenance=dict(prov),
        source=source,
        perturbation=perturbation,
        k_ec=k_ec,
    )


def _perturbation_record(raw: Any, source: str) -> dict[str, float | tuple]:
    """Validate ``[meta.perturbation]``: T, D, L, M coefficient names -> number or 3 numbers."""
    if not isinstance(raw, Mapping):
        raise ParameterError(f"{source}: '[meta.perturbation]' must be a table")
    out: dict[str, float | tuple] = {}
    for key, d in raw.items():
        if key not in AERO_COEFFICIENTS:
            raise ParameterError(f"{source}: unknown key 'meta.perturbation.{key}'; allowed: "
                                 f"{list(AERO_COEFFICIENTS)}")
        n = _length(key) if isinstance(d, list) else 0
        val = _as_value("meta.perturbation", key, n, d, source)
        _check_bound(f"meta.perturbation.{key}", val, None, source)
        out[key] = val
    return out


def load_parameters(path: str | Path) -> VehicleParameters:
    """Load and validate a parameter set from a TOML file laid out like ``fahv-parameters.toml``.

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    VehicleParameters

    Raises
    ------
    ParameterError
        On a file that is missing, unreadable, not UTF-8 or not valid TOML, an unknown or missing
        key, a wrong type, a wrong vector length or a non-physical value; the message names the
        file, the key and what was expected.
    """
    try:
        data = read_toml(path, what="parameter file")
    except ParameterError:
        raise
    except ConfigError as exc:
        raise ParameterError(str(exc)) from None
    return parameters_from_dict(data, source=str(path))


def default_parameters() -> VehicleParameters:
    """The default parameter set shipped with the package, with its provenance (docs/vehicle.md).

    The rigid aerodynamic and thrust coefficients are the public curve-fit set; m, Iyy and the modal
    data are literature values; the canard and flexible-coupling coefficients are **substitutes**.
    """
    ref = resources.files("fahv") / "data" / "fahv-parameters.toml"
    with resources.as_file(ref) as p:
        params = load_parameters(p)
    return dataclasses.replace(params, name="default (substitute canard and flexible coupling)")


def rigid_variant(params: VehicleParameters | None = None) -> VehicleParameters:
    """The rigid reference variant: m = 300, Iyy = 5e5, k_ec = 0, no bending coupling.

    Its level trim at V = 7702.0808 ft/s, h = 85000 ft is a published reference point
    (docs/vehicle.md, "Trim, linearisation, poles").

    Parameters
    ----------
    params : VehicleParameters, optional
        The set to start from (default: the shipped set); its rigid aerodynamics are kept.
    """
    p = params or default_parameters()
    zeros3 = (0.0, 0.0, 0.0)
    out = p.replace(m=300.0, Iyy=5e5, CT_eta=zeros3, CL_eta=zeros3, CD_eta=zeros3, CM_eta=zeros3,
                    N_a2=zeros3, N_a=zeros3, N_de=zeros3, N_dc=zeros3, N_0=zeros3,
                    N_eta=(0.0,) * 9, k_ec=0.0)
    return dataclasses.replace(out, name="rigid variant")
