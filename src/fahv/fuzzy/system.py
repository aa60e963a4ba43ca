"""Interval type-2 fuzzy logic systems: inputs, rule bases, the system and its evaluation.

A system (paper section IV) has ``p`` inputs, each with interval type-2 sets (Gaussian or
trapezoidal); ``M`` rules, each choosing one set per input; consequents that are crisp centroids
``theta`` (zero-order TSK, the adaptive parameters) or linear functions of the inputs (first-order
TSK, as MATLAB's ``sugfistype2``); product t-norm firing intervals and centre-of-sets type
reduction. Its output is equation (17) of the paper,

    y = (y_l + y_r) / 2 = theta^T phi(x),  phi = (xi_l + xi_r) / 2,

and :meth:`IT2FLS.evaluate` returns ``y``, ``[y_l, y_r]``, the switch points and the regressor
``phi`` for one input vector or a batch. The compiled kernels behind it are in
:mod:`fahv.fuzzy.kernels`; :meth:`IT2FLS.packed` gives the arrays they take.

Type reduction methods, selected by name: ``"exact"`` (all M+1 switch points by prefix sums),
``"km"`` (Karnik–Mendel), ``"ekm"`` (enhanced KM), ``"eiasc"`` — all four exact — and the
approximations ``"nie-tan"`` and ``"wu-mendel"`` (uncertainty bounds).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

import numpy as np

from fahv.fuzzy import kernels as _k
from fahv.fuzzy.sets import GaussianUncertainMean, GaussianUncertainStd, IT2Set, TrapezoidalIT2

__all__ = [
    "METHOD_NAMES", "method_code", "InputVariable", "RuleBase", "IT2FLS", "IT2Output",
    "PackedSystem", "WuMendelBounds", "pack_system", "grid_system", "type_reduce",
    "wu_mendel_bounds", "default_set_names", "CONSEQUENTS", "load_system",
]

CONSEQUENTS: tuple[str, ...] = ("constant", "linear")
"""Consequent kinds: zero-order TSK (theta (M,)) and first-order TSK (theta (M, p + 1))."""

METHOD_NAMES: tuple[str, ...] = ("exact", "km", "ekm", "eiasc", "nie-tan", "wu-mendel")
_METHOD_CODES = {
    "exact": _k.METHOD_EXACT, "km": _k.METHOD_KM, "ekm": _k.METHOD_EKM,
    "eiasc": _k.METHOD_EIASC, "nie-tan": _k.METHOD_NIE_TAN, "wu-mendel": _k.METHOD_WU_MENDEL,
}


def _normalise_method(method: str) -> str:
    if not isinstance(method, str):
        raise ValueError(f"method must be a name, one of {', '.join(METHOD_NAMES)}; "
                         f"got {method!r}")
    key = method.strip().lower().replace("_", "-").replace(" ", "-")
    if key not in _METHOD_CODES:
        raise ValueError(f"unknown type-reduction method {method!r}; allowed: "
                         f"{', '.join(METHOD_NAMES)}")
    return key


def method_code(method: str) -> int:
    """The kernel constant (``METHOD_*``) of a method name such as ``"exact"`` or ``"nie-tan"``."""
    return _METHOD_CODES[_normalise_method(method)]


def default_set_names(n: int) -> tuple[str, ...]:
    """Linguistic labels for ``n`` evenly spaced sets (low/medium/high for 3)."""
    names = {1: ("all",), 2: ("low", "high"), 3: ("low", "medium", "high"),
             5: ("very low", "low", "medium", "high", "very high")}
    return names.get(n, tuple(f"S{j + 1}" for j in range(n)))


# --------------------------------------------------------------------------------------------
# Inputs and rules
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class InputVariable:
    """A linguistic input variable: a name and its interval type-2 sets.

    Parameters
    ----------
    name : str
        Input name (``"V"``, ``"alpha"`` ...).
    sets : sequence of GaussianUncertainStd, GaussianUncertainMean or TrapezoidalIT2
        The sets, in the order rules index them.
    bounds : (float, float), optional
        Universe of discourse, used for plots and grids only (inputs outside are allowed).
    """

    name: str
    sets: tuple[IT2Set, ...]
    bounds: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        sets = tuple(self.sets)
        if not sets:
            raise ValueError(f"input {self.name!r}: sets must not be empty")
        for j, s in enumerate(sets):
            if not isinstance(s, (GaussianUncertainStd, GaussianUncertainMean, TrapezoidalIT2)):
                raise ValueError(f"input {self.name!r}: sets[{j}] must be a GaussianUncertainStd, "
                                 f"GaussianUncertainMean or TrapezoidalIT2, got "
                                 f"{type(s).__name__}")
        labels = [s.name for s in sets if s.name]
        if len(labels) != len(set(labels)):
            raise ValueError(f"input {self.name!r}: set names must be unique, got {labels}")
        object.__setattr__(self, "sets", sets)
        object.__setattr__(self, "name", str(self.name))
        if self.bounds is not None:
            lo, hi = (float(v) for v in self.bounds)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"input {self.name!r}: bounds must be finite with lo < hi, "
                                 f"got {self.bounds!r}")
            object.__setattr__(self, "bounds", (lo, hi))

    @property
    def n_sets(self) -> int:
        return len(self.sets)

    def set_index(self, label: str | int) -> int:
        """Index of the set called ``label`` (an int is checked and returned)."""
        if isinstance(label, (int, np.integer)):
            if not 0 <= int(label) < self.n_sets:
                raise ValueError(f"input {self.name!r}: set index {label} out of range "
                                 f"0..{self.n_sets - 1}")
            return int(label)
        for j, s in enumerate(self.sets):
            if s.name == label:
                return j
        raise ValueError(f"input {self.name!r} has no set {label!r}; sets: "
                         f"{[s.name for s in self.sets]}")

    def grades(self, x):
        """``(lower, upper)`` grades of every set at ``x``, each ``(n_sets,) + shape(x)``."""
        lower = np.array([s.lower(x) for s in self.sets])
        upper = np.array([s.upper(x) for s in self.sets])
        return lower, upper


@dataclass(frozen=True)
class RuleBase:
    """The antecedents of the rules: for each rule, the set index used by each input.

    Build with :meth:`grid` (every combination, last input fastest) or :meth:`from_list`.

    Parameters
    ----------
    antecedents : tuple of tuple of int
        ``antecedents[r][i]`` is the set of input ``i`` in rule ``r``.
    """

    antecedents: tuple[tuple[int, ...], ...]

    def __post_init__(self) -> None:
        rows = tuple(tuple(int(j) for j in row) for row in self.antecedents)
        if not rows:
            raise ValueError("a rule base needs at least one rule")
        p = len(rows[0])
        if p == 0:
            raise ValueError("rules must use at least one input")
        for r, row in enumerate(rows):
            if len(row) != p:
                raise ValueError(f"rule {r} has {len(row)} antecedents, rule 0 has {p}")
            if min(row) < 0:
                raise ValueError(f"rule {r} has a negative set index: {row}")
        object.__setattr__(self, "antecedents", rows)

    @classmethod
    def grid(cls, n_sets: Sequence[int]) -> "RuleBase":
        """Every combination of sets: ``prod(n_sets)`` rules in C order (last input fastest)."""
        n = [int(v) for v in n_sets]
        if not n or min(n) < 1:
            raise ValueError(f"n_sets must be a non-empty sequence of positive ints, "
                             f"got {n_sets!r}")
        return cls(tuple(itertools.product(*(range(v) for v in n))))

    @classmethod
    def from_list(cls, rules: Iterable[Sequence[int]]) -> "RuleBase":
        """An explicit list of rules, each a sequence of set indices (one per input)."""
        return cls(tuple(tuple(r) for r in rules))

    @classmethod
    def from_labels(cls, inputs: Sequence[InputVariable],
                    rules: Iterable[Sequence[str | int] | Mapping[str, str | int]]) -> "RuleBase":
        """Rules written with set names: ``[("low", "high"), {"V": "low", "alpha": "high"}]``."""
        inputs = tuple(inputs)
        rows = []
        for r, rule in enumerate(rules):
            if isinstance(rule, Mapping):
                unknown = set(rule) - {v.name for v in inputs}
                if unknown:
                    raise ValueError(f"rule {r} names unknown inputs {sorted(unknown)}; inputs: "
                                     f"{[v.name for v in inputs]}")
                missing = [v.name for v in inputs if v.name not in rule]
                if missing:
                    raise ValueError(f"rule {r} gives no set for inputs {missing}")
                labels = [rule[v.name] for v in inputs]
            else:
                labels = list(rule)
                if len(labels) != len(inputs):
                    raise ValueError(f"rule {r} has {len(labels)} antecedents for "
                                     f"{len(inputs)} inputs")
            rows.append(tuple(v.set_index(lab) for v, lab in zip(inputs, labels)))
        return cls(tuple(rows))

    @property
    def n_rules(self) -> int:
        return len(self.antecedents)

    @property
    def n_inputs(self) -> int:
        return len(self.antecedents[0])

    @property
    def array(self) -> np.ndarray:
        """int64 ``(M, p)`` array of set indices (a fresh copy)."""
        return np.array(self.antecedents, dtype=np.int64).reshape(self.n_rules, self.n_inputs)


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------

class PackedSystem(NamedTuple):
    """The arrays the compiled kernels take (see :mod:`fahv.fuzzy.kernels`)."""

    kinds: np.ndarray
    """int64 (p, nmax): set kinds, ``KIND_NONE`` (-1) for padding."""
    mf: np.ndarray
    """float64 (p, nmax, N_MF_PARAMS): set parameters."""
    rules: np.ndarray
    """int64 (M, p): set index of each input in each rule."""


class WuMendelBounds(NamedTuple):
    """Wu–Mendel uncertainty bounds: ``y_l_lower <= y_l <= y_l_upper``, same for ``y_r``."""

    y_l_lower: float
    y_l_upper: float
    y_r_lower: float
    y_r_upper: float


@dataclass(frozen=True, eq=False)
class IT2Output:
    """Result of type reduction and defuzzification, equation (17).

    For a batch every field has a leading batch axis.

    Attributes
    ----------
    y : float or ndarray (B,)
        Output ``theta^T phi = (y_l + y_r)/2``.
    y_l, y_r : float or ndarray (B,)
        The type-reduced interval (for Nie–Tan both equal ``y``; for Wu–Mendel the midpoints of
        the uncertainty bounds).
    switch_l, switch_r : int or ndarray (B,)
        Switch points in ascending-``theta`` order: ``y_l`` uses the upper firing for the
        ``switch_l`` rules with the smallest ``theta``, ``y_r`` the lower firing for the
        ``switch_r`` smallest. -1 for the approximations.
    phi : ndarray (M,) or (B, M)
        The regressor ``(xi_l + xi_r)/2``; it sums to 1.
    method : str
        The type-reduction method used.
    """

    y: Any
    y_l: Any
    y_r: Any
    switch_l: Any
    switch_r: Any
    phi: np.ndarray
    method: str


# --------------------------------------------------------------------------------------------
# The system
# --------------------------------------------------------------------------------------------

def _as_theta(theta, M: int, what: str = "theta", p: int | None = None) -> np.ndarray:
    t = np.ascontiguousarray(theta, dtype=np.float64)
    if p is None and t.shape != (M,):
        raise ValueError(f"{what} must have shape ({M},) (one consequent per rule), "
                         f"got {t.shape}")
    if p is not None and t.shape != (M, p + 1):
        raise ValueError(f"{what} of a first-order (linear) system must have shape ({M}, {p + 1}) "
                         f"(per rule: constant, then one coefficient per input), got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{what} must be finite")
    return t


def _pack(inputs: Sequence[InputVariable], rules: RuleBase) -> PackedSystem:
    p = len(inputs)
    nmax = max(v.n_sets for v in inputs)
    kinds = np.full((p, nmax), _k.KIND_NONE, dtype=np.int64)
    # Padding gets harmless parameters; rules never reference it.
    mf = np.zeros((p, nmax, _k.N_MF_PARAMS))
    mf[:, :, 2:4] = 1.0
    for i, v in enumerate(inputs):
        for j, s in enumerate(v.sets):
            kinds[i, j] = s.kind
            row = s.params
            mf[i, j, :len(row)] = row
    arr = rules.array
    for a in (kinds, mf, arr):
        a.setflags(write=False)
    return PackedSystem(kinds, mf, arr)


@dataclass(frozen=True, eq=False)
class IT2FLS:
    """An interval type-2 fuzzy logic system with centre-of-sets type reduction.

    Parameters
    ----------
    inputs : sequence of InputVariable
        The ``p`` inputs.
    rules : RuleBase
        The ``M`` rules' antecedents.
    theta : array_like (M,) or (M, p + 1), optional
        Consequents (default zeros). For ``consequent="constant"`` the centroids (M,), the
        adaptive parameters; for ``"linear"`` (first-order TSK) row r holds
        ``[c_r0, c_r1, ..., c_rp]`` and rule r concludes ``c_r0 + c_r1 x_1 + ... + c_rp x_p``.
        Every evaluation method also takes ``theta`` as an argument, so one system serves any
        parameter vector.
    method : str
        Default type-reduction method: one of :data:`METHOD_NAMES`.
    consequent : {"constant", "linear"}
        Zero-order (crisp centroids) or first-order TSK consequents. For a linear system the
        type reduction runs on the rule outputs at ``x``, ``y = sum_r phi_r (c_r0 + c_r x)``, and
        ``dy/dc_r = phi_r [1, x]`` wherever the switch points do not change.

    Examples
    --------
    >>> fls = grid_system([(0.0, 1.0), (-1.0, 1.0)], n_sets=3)
    >>> out = fls.evaluate([0.3, 0.2], theta=np.arange(9.0))
    >>> round(float(out.phi.sum()), 12)
    1.0
    """

    inputs: tuple[InputVariable, ...]
    rules: RuleBase
    theta: np.ndarray | None = None
    method: str = "exact"
    consequent: str = "constant"

    def __post_init__(self) -> None:
        inputs = tuple(self.inputs)
        if not inputs:
            raise ValueError("a system needs at least one input")
        for i, v in enumerate(inputs):
            if not isinstance(v, InputVariable):
                raise ValueError(f"inputs[{i}] must be an InputVariable, got {type(v).__name__}")
        names = [v.name for v in inputs]
        if len(set(names)) != len(names):
            raise ValueError(f"input names must be unique, got {names}")
        if not isinstance(self.rules, RuleBase):
            raise ValueError(f"rules must be a RuleBase, got {type(self.rules).__name__}")
        if self.rules.n_inputs != len(inputs):
            raise ValueError(f"rules use {self.rules.n_inputs} inputs but the system has "
                             f"{len(inputs)}")
        arr = self.rules.array
        for i, v in enumerate(inputs):
            bad = arr[:, i] >= v.n_sets
            if bad.any():
                r = int(np.argmax(bad))
                raise ValueError(f"rule {r} uses set {arr[r, i]} of input {v.name!r}, which has "
                                 f"{v.n_sets} sets (0..{v.n_sets - 1})")
        cons = str(self.consequent).strip().lower()
        if cons not in CONSEQUENTS:
            raise ValueError(f"unknown consequent {self.consequent!r}; allowed: "
                             f"{', '.join(CONSEQUENTS)}")
        object.__setattr__(self, "consequent", cons)
        M = self.rules.n_rules
        pc = len(inputs) if cons == "linear" else None
        shape = (M,) if pc is None else (M, pc + 1)
        theta = np.zeros(shape) if self.theta is None else _as_theta(self.theta, M, p=pc).copy()
        theta.setflags(write=False)
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "method", _normalise_method(self.method))
        object.__setattr__(self, "_packed", _pack(inputs, self.rules))

    # -- structure ---------------------------------------------------------------------------

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_rules(self) -> int:
        return self.rules.n_rules

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.inputs)

    def packed(self) -> PackedSystem:
        """``(kinds, mf, rules)`` for the compiled kernels (read-only arrays).

        Use as ``kinds, mf, rules = fls.packed()`` and then, in compiled code,
        ``y = kernels.it2_output(x, kinds, mf, rules, theta, kernels.METHOD_EXACT, phi)``.
        """
        return self._packed  # type: ignore[attr-defined]

    def with_theta(self, theta) -> "IT2FLS":
        """A copy with other consequent centroids."""
        return dataclasses.replace(self, theta=theta)

    def rule_text(self, r: int) -> str:
        """Rule ``r`` as text: ``IF V is low AND alpha is high THEN y = theta[r]``."""
        row = self.rules.antecedents[r]
        parts = [f"{v.name} is {v.sets[j].name or j}" for v, j in zip(self.inputs, row)]
        if self.consequent == "linear":
            c = self.theta[r]
            rhs = f"{c[0]:g}" + "".join(f" + {a:g} {v.name}" for a, v in zip(c[1:], self.inputs))
        else:
            rhs = f"{self.theta[r]:g}"
        return "IF " + " AND ".join(parts) + f" THEN y = {rhs}"

    # -- saving and loading ------------------------------------------------------------------

    def to_mapping(self) -> dict:
        """The system as nested dicts and lists (the TOML layout of :meth:`to_toml`)."""
        inputs = []
        for v in self.inputs:
            sets = [_set_mapping(s) for s in v.sets]
            entry: dict[str, Any] = {"name": v.name, "sets": sets}
            if v.bounds is not None:
                entry["bounds"] = list(v.bounds)
            inputs.append(entry)
        return {"system": {"format": "fahv.fuzzy.IT2FLS", "version": 1, "method": self.method,
                           "consequent": self.consequent},
                "inputs": inputs,
                "rules": {"antecedents": [list(r) for r in self.rules.antecedents],
                          "theta": self.theta.tolist()}}

    def to_toml(self, path=None) -> str:
        """The system as TOML text (every float exactly); also written to ``path`` if given.

        Parameters
        ----------
        path : str or Path, optional
            File to write.

        Returns
        -------
        str
            TOML that :meth:`from_toml` reads back to an equal system.
        """
        from fahv.config import dump_toml
        text = dump_toml(self.to_mapping())
        if path is not None:
            from pathlib import Path
            Path(path).write_text(text)
        return text

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "IT2FLS":
        """A system from the layout of :meth:`to_mapping`; errors name the key and what is allowed."""
        return _system_from_mapping(data)

    @classmethod
    def from_toml(cls, path) -> "IT2FLS":
        """Load a system saved by :meth:`to_toml`.

        Parameters
        ----------
        path : str or Path
            TOML file.

        Returns
        -------
        IT2FLS
        """
        from fahv.config import read_toml
        data = read_toml(path)
        try:
            return _system_from_mapping(data)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None

    # -- evaluation --------------------------------------------------------------------------

    def _inputs(self, x) -> tuple[np.ndarray, bool]:
        xa = np.asarray(x, dtype=np.float64)
        p = self.n_inputs
        if xa.ndim == 0 and p == 1:
            X, single = xa.reshape(1, 1), True
        elif xa.ndim == 1 and xa.size == p:
            X, single = xa.reshape(1, p), True
        elif xa.ndim == 1 and p == 1:
            X, single = xa.reshape(-1, 1), False
        elif xa.ndim == 2 and xa.shape[1] == p:
            X, single = xa, False
        else:
            raise ValueError(f"x must have shape ({p},) or (B, {p}) for the inputs "
                             f"{list(self.input_names)}, got {xa.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("x must be finite")
        return np.ascontiguousarray(X), single

    def evaluate(self, x, theta=None, method: str | None = None) -> IT2Output:
        """Type-reduced output, switch points and regressor phi (17) at ``x``.

        Parameters
        ----------
        x : array_like (p,) or (B, p)
            One input vector or a batch.
        theta : array_like (M,) or (M, p + 1), optional
            Consequents; default the system's.
        method : str, optional
            Type-reduction method; default the system's.
        """
        X, single = self._inputs(x)
        linear = self.consequent == "linear"
        t = self.theta if theta is None else _as_theta(theta, self.n_rules,
                                                        p=self.n_inputs if linear else None)
        name = self.method if method is None else _normalise_method(method)
        kinds, mf, rules = self.packed()
        B = X.shape[0]
        M = self.n_rules
        y = np.empty(B)
        yl = np.empty(B)
        yr = np.empty(B)
        kl = np.empty(B, np.int64)
        kr = np.empty(B, np.int64)
        phi = np.empty((B, M))
        if linear:
            # Rule outputs at every row: (B, M).
            rows = np.ascontiguousarray(t[:, 0][None, :] + X @ t[:, 1:].T)
            _k.it2_full_batch_rows(X, kinds, mf, rules, rows, _METHOD_CODES[name], y, yl, yr, kl,
                                   kr, phi)
        else:
            _k.it2_full_batch(X, kinds, mf, rules, t, _METHOD_CODES[name], y, yl, yr, kl, kr,
                              phi)
        if single:
            return IT2Output(float(y[0]), float(yl[0]), float(yr[0]), int(kl[0]), int(kr[0]),
                             phi[0], name)
        return IT2Output(y, yl, yr, kl, kr, phi, name)

    def __call__(self, x, theta=None, method: str | None = None):
        """The output ``y`` at ``x`` (float, or (B,) array for a batch)."""
        return self.evaluate(x, theta, method).y

    def regressor(self, x, theta=None, method: str | None = None) -> np.ndarray:
        """The regressor phi(x) of equation (17): (M,) or (B, M)."""
        return self.evaluate(x, theta, method).phi

    def firing(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Firing interval ``(f_lo, f_hi)`` of every rule (product t-norm): (M,) or (B, M).

        These are the textbook values and may underflow to 0 far from the sets; the type
        reduction itself works on firing with a common factor removed, which cannot.
        """
        X, single = self._inputs(x)
        kinds, mf, rules = self.packed()
        f_lo = np.empty((X.shape[0], self.n_rules))
        f_hi = np.empty((X.shape[0], self.n_rules))
        for b in range(X.shape[0]):
            _k.firing_interval(X[b], kinds, mf, rules, f_lo[b], f_hi[b])
        return (f_lo[0], f_hi[0]) if single else (f_lo, f_hi)


_SET_KINDS = {
    "gaussian-uncertain-std": (GaussianUncertainStd, ("center", "sigma_lo", "sigma_hi")),
    "gaussian-uncertain-mean": (GaussianUncertainMean, ("mean_lo", "mean_hi", "sigma")),
    "trapezoid": (TrapezoidalIT2, ("a", "b", "c", "d", "lower_scale", "lower_lag")),
}


def _set_mapping(s) -> dict:
    for key, (cls, fields) in _SET_KINDS.items():
        if type(s) is cls:
            out: dict[str, Any] = {"kind": key, "name": s.name}
            for f in fields:
                v = getattr(s, f)
                out[f] = list(v) if isinstance(v, tuple) else v
            return out
    raise ValueError(f"cannot save a set of type {type(s).__name__}")


def _check_keys(where: str, table: Mapping[str, Any], required: Sequence[str],
                optional: Sequence[str] = ()) -> None:
    if not isinstance(table, Mapping):
        raise ValueError(f"{where} must be a table, got {type(table).__name__}")
    allowed = list(required) + list(optional)
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown}; allowed: {allowed}")
    missing = [k for k in required if k not in table]
    if missing:
        raise ValueError(f"{where}: missing keys {missing}")


def _system_from_mapping(data: Mapping[str, Any]) -> "IT2FLS":
    _check_keys("the file", data, ("system", "inputs", "rules"))
    sysd = data["system"]
    _check_keys("[system]", sysd, ("format",), ("version", "method", "consequent"))
    if sysd["format"] != "fahv.fuzzy.IT2FLS":
        raise ValueError(f"[system] format must be 'fahv.fuzzy.IT2FLS', got {sysd['format']!r}")
    if sysd.get("version", 1) != 1:
        raise ValueError(f"[system] version must be 1, got {sysd.get('version')!r}")
    if not isinstance(data["inputs"], list) or not data["inputs"]:
        raise ValueError("[[inputs]] must be a non-empty array of tables")
    inputs = []
    for i, entry in enumerate(data["inputs"]):
        where = f"inputs[{i}]"
        _check_keys(where, entry, ("name", "sets"), ("bounds",))
        sets = []
        for j, sd in enumerate(entry["sets"]):
            w = f"{where}.sets[{j}]"
            if not isinstance(sd, Mapping) or sd.get("kind") not in _SET_KINDS:
                raise ValueError(f"{w}: kind must be one of {list(_SET_KINDS)}, got "
                                 f"{sd.get('kind') if isinstance(sd, Mapping) else sd!r}")
            cls, fields = _SET_KINDS[sd["kind"]]
            opt = ("lower_scale", "lower_lag") if cls is TrapezoidalIT2 else ()
            _check_keys(w, sd, ("kind",) + tuple(f for f in fields if f not in opt),
                        ("name",) + opt)
            kwargs = {f: (tuple(sd[f]) if isinstance(sd[f], list) else sd[f])
                      for f in fields if f in sd}
            try:
                sets.append(cls(name=sd.get("name", ""), **kwargs))
            except ValueError as exc:
                raise ValueError(f"{w}: {exc}") from None
        bounds = tuple(entry["bounds"]) if "bounds" in entry else None
        inputs.append(InputVariable(entry["name"], tuple(sets), bounds))
    rules = data["rules"]
    _check_keys("[rules]", rules, ("antecedents",), ("theta",))
    return IT2FLS(tuple(inputs), RuleBase.from_list(rules["antecedents"]),
                  theta=rules.get("theta"), method=sysd.get("method", "exact"),
                  consequent=sysd.get("consequent", "constant"))


def load_system(path) -> IT2FLS:
    """Load a system saved with :meth:`IT2FLS.to_toml`.

    Parameters
    ----------
    path : str or Path
        TOML file.

    Returns
    -------
    IT2FLS
    """
    return IT2FLS.from_toml(path)


def pack_system(system: IT2FLS | Sequence[InputVariable],
                rules: RuleBase | None = None) -> PackedSystem:
    """``(kinds, mf, rules)`` arrays of a system, or of ``inputs`` and a ``rules`` base."""
    if isinstance(system, IT2FLS):
        if rules is not None:
            raise ValueError("pass rules only together with a sequence of inputs")
        return system.packed()
    if rules is None:
        raise ValueError("rules is required when packing a sequence of inputs")
    return IT2FLS(tuple(system), rules).packed()


def grid_system(ranges: Sequence[tuple[float, float]], n_sets: int | Sequence[int] = 3,
                sigma_ratio: float = 0.7, width: float = 0.5, kind: str = "uncertain-std",
                mean_spread: float = 0.2, names: Sequence[str] | None = None,
                theta=None, method: str = "exact") -> IT2FLS:
    """A grid rule base of evenly spaced Gaussian IT2 sets over given input ranges.

    For input ``i`` with range ``(lo, hi)`` and ``n`` sets the centres are ``linspace(lo, hi, n)``,
    spaced ``d = (hi - lo)/(n - 1)`` (``d = hi - lo`` and one centre in the middle for n = 1).

    Parameters
    ----------
    ranges : sequence of (lo, hi)
        One range per input, ``lo < hi``.
    n_sets : int or sequence of int
        Sets per input.
    sigma_ratio : float
        Uncertain std: ``sigma_lo / sigma_hi`` in (0, 1] (1 gives a type-1 system).
    width : float
        ``sigma_hi / d`` (uncertain std) or ``sigma / d`` (uncertain mean), > 0. The default 0.5
        puts the upper MFs of neighbours at exp(-1/2) where they cross.
    kind : {"uncertain-std", "uncertain-mean"}
        Kind of sets.
    mean_spread : float
        Uncertain mean: the interval of means is centre +- ``mean_spread * d / 2``, >= 0.
    names : sequence of str, optional
        Input names (default ``x1 .. xp``).
    theta : array_like (M,), optional
        Consequent centroids (default zeros).
    method : str
        Default type-reduction method.

    Examples
    --------
    The controller's approximator over (V, alpha, gamma) with 3 sets each, 27 rules:

    >>> fls = grid_system([(7600.0, 9100.0), (-0.02, 0.08), (-0.03, 0.03)], n_sets=3,
    ...                   names=["V", "alpha", "gamma"])
    >>> kinds, mf, rules = fls.packed()
    """
    ranges = list(ranges)
    if not ranges:
        raise ValueError("ranges must hold at least one (lo, hi) pair")
    p = len(ranges)
    if np.ndim(n_sets) == 0:
        counts = [int(n_sets)] * p  # type: ignore[arg-type]
    else:
        counts = [int(v) for v in n_sets]  # type: ignore[union-attr]
    if len(counts) != p:
        raise ValueError(f"n_sets has {len(counts)} entries for {p} ranges")
    if min(counts) < 1:
        raise ValueError(f"n_sets must be >= 1, got {counts}")
    if not (0.0 < float(sigma_ratio) <= 1.0):
        raise ValueError(f"sigma_ratio (sigma_lo/sigma_hi) must be in (0, 1], got {sigma_ratio!r}")
    if not (float(width) > 0.0 and math.isfinite(float(width))):
        raise ValueError(f"width (sigma/spacing) must be finite and > 0, got {width!r}")
    if not (float(mean_spread) >= 0.0 and math.isfinite(float(mean_spread))):
        raise ValueError(f"mean_spread must be finite and >= 0, got {mean_spread!r}")
    kinds_allowed = ("uncertain-std", "uncertain-mean")
    kkey = str(kind).strip().lower().replace("_", "-")
    if kkey not in kinds_allowed:
        raise ValueError(f"unknown set kind {kind!r}; allowed: {', '.join(kinds_allowed)}")
    if names is None:
        names = [f"x{i + 1}" for i in range(p)]
    names = list(names)
    if len(names) != p:
        raise ValueError(f"names has {len(names)} entries for {p} ranges")
    inputs = []
    for i, (rng, n) in enumerate(zip(ranges, counts)):
        try:
            lo, hi = (float(v) for v in rng)
        except (TypeError, ValueError):
            raise ValueError(f"ranges[{i}] must be a (lo, hi) pair, got {rng!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"ranges[{i}] must be finite with lo < hi, got {rng!r}")
        centres = np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])
        d = (hi - lo) / (n - 1) if n > 1 else hi - lo
        labels = default_set_names(n)
        sets: list[IT2Set] = []
        for c, lab in zip(centres, labels):
            if kkey == "uncertain-std":
                s_hi = width * d
                sets.append(GaussianUncertainStd(float(c), sigma_ratio * s_hi, s_hi, lab))
            else:
                half = 0.5 * mean_spread * d
                sets.append(GaussianUncertainMean(float(c) - half, float(c) + half, width * d, lab))
        inputs.append(InputVariable(names[i], tuple(sets), (lo, hi)))
    return IT2FLS(tuple(inputs), RuleBase.grid(counts), theta=theta, method=method)


# --------------------------------------------------------------------------------------------
# Type reduction of given firing intervals
# --------------------------------------------------------------------------------------------

def _firing_args(theta, f_lo, f_hi):
    t = np.ascontiguousarray(theta, dtype=np.float64)
    lo = np.ascontiguousarray(f_lo, dtype=np.float64)
    hi = np.ascontiguousarray(f_hi, dtype=np.float64)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"theta must be a non-empty 1-D array, got shape {t.shape}")
    if lo.shape != t.shape or hi.shape != t.shape:
        raise ValueError(f"f_lo and f_hi must have the shape of theta {t.shape}, got "
                         f"{lo.shape} and {hi.shape}")
    for name, a in (("theta", t), ("f_lo", lo), ("f_hi", hi)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
    if np.any(lo < 0.0):
        raise ValueError("f_lo must be >= 0")
    if np.any(lo > hi):
        r = int(np.argmax(lo > hi))
        raise ValueError(f"firing intervals must have f_lo <= f_hi; rule {r} has "
                         f"f_lo={float(lo[r])!r} > f_hi={float(hi[r])!r}")
    return t, lo, hi


def type_reduce(theta, f_lo, f_hi, method: str = "exact") -> IT2Output:
    """Centre-of-sets type reduction of given firing intervals.

    Parameters
    ----------
    theta : array_like (M,)
        Consequent centroids.
    f_lo, f_hi : array_like (M,)
        Firing interval of each rule, ``0 <= f_lo <= f_hi``.
    method : str
        One of :data:`METHOD_NAMES`.

    Returns
    -------
    IT2Output
        ``y``, ``y_l``, ``y_r``, switch points and phi of equation (17).
    """
    t, lo, hi = _firing_args(theta, f_lo, f_hi)
    name = _normalise_method(method)
    phi = np.empty(t.size)
    y, yl, yr, kl, kr = _k.type_reduce(t, lo, hi, _METHOD_CODES[name], phi)
    return IT2Output(float(y), float(yl), float(yr), int(kl), int(kr), phi, name)


def wu_mendel_bounds(theta, f_lo, f_hi) -> WuMendelBounds:
    """Wu–Mendel (2002) inner and outer bounds of the type-reduced interval ``[y_l, y_r]``."""
    t, lo, hi = _firing_args(theta, f_lo, f_hi)
    return WuMendelBounds(*(float(v) for v in _k.wu_mendel_bounds(t, lo, hi)))
