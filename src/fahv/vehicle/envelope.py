"""The flight envelope of the curve fit and the actuator limits (docs/vehicle.md), as data.

The curve fit is meaningful roughly for 7000 <= V <= 11000 ft/s, 70000 <= h <= 135000 ft,
-5 deg <= alpha <= 10 deg and 0 < phi <= 1.2 (ours: phi > 1 is beyond stoichiometric). Actuator
limits (ours, configurable): phi in [0.05, 1.2], delta_e and delta_c in [-20 deg, 20 deg].

:class:`Envelope` holds the bounds (angles in rad); :meth:`Envelope.to_array` lays them out in the
order of :data:`BOUND_NAMES` for the compiled checks :func:`envelope_check` (state),
:func:`input_check` (fuel equivalence ratio) and :func:`actuator_check` (actuator limits), which
return an integer code: 0 inside, ``k >= 1`` the bound ``BOUND_NAMES[k - 1]`` is violated,
:data:`CODE_NONFINITE` (-1) a non-finite value. :func:`envelope_message` turns a code into text and
:func:`envelope_violation` is the Python counterpart that returns the message directly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numba import njit

from fahv.config import ConfigError, read_toml, show
from fahv.vehicle.parameters import ParameterError

__all__ = ["Envelope", "BOUND_NAMES", "CODE_INSIDE", "CODE_NONFINITE", "envelope_check",
           "input_check", "actuator_check", "envelope_violation", "actuator_violation",
           "envelope_message", "load_envelope"]

#: Order of the bounds in :meth:`Envelope.to_array`; code k (>= 1) means ``BOUND_NAMES[k - 1]``.
BOUND_NAMES = (
    "V_min", "V_max", "h_min", "h_max", "alpha_min", "alpha_max", "phi_min", "phi_max",
    "phi_act_min", "phi_act_max", "delta_e_min", "delta_e_max", "delta_c_min", "delta_c_max",
)
CODE_INSIDE = 0
CODE_NONFINITE = -1

# index constants (0-based positions in the array); numba freezes them
_V_MIN, _V_MAX, _H_MIN, _H_MAX, _A_MIN, _A_MAX, _PHI_MIN, _PHI_MAX = range(8)
_PHI_ACT_MIN, _PHI_ACT_MAX, _DE_MIN, _DE_MAX, _DC_MIN, _DC_MAX = range(8, 14)

# quantity, unit, lower/upper, whether the quantity is an angle (shown in deg)
_BOUND_INFO = {
    "V_min": ("V", "ft/s", "below", False), "V_max": ("V", "ft/s", "above", False),
    "h_min": ("h", "ft", "below", False), "h_max": ("h", "ft", "above", False),
    "alpha_min": ("alpha", "deg", "below", True), "alpha_max": ("alpha", "deg", "above", True),
    "phi_min": ("phi", "", "at or below", False), "phi_max": ("phi", "", "above", False),
    "phi_act_min": ("phi", "", "below actuator limit", False),
    "phi_act_max": ("phi", "", "above actuator limit", False),
    "delta_e_min": ("delta_e", "deg", "below actuator limit", True),
    "delta_e_max": ("delta_e", "deg", "above actuator limit", True),
    "delta_c_min": ("delta_c", "deg", "below actuator limit", True),
    "delta_c_max": ("delta_c", "deg", "above actuator limit", True),
}
_ANGLE_BOUNDS = {n for n, info in _BOUND_INFO.items() if info[3]}
# Physical range of every bound (internal units): V and h where the vehicle can fly at all, angles
# within +/-90 deg, the fuel equivalence ratio non-negative and at most 10.
_PHYSICAL = {"V": (0.0, 1e5, "ft/s"), "h": (-1e4, 1e6, "ft"),
             "alpha": (-math.pi / 2, math.pi / 2, "rad"), "phi": (0.0, 10.0, ""),
             "delta_e": (-math.pi / 2, math.pi / 2, "rad"),
             "delta_c": (-math.pi / 2, math.pi / 2, "rad")}
# state index of the quantity each state bound refers to (V, h, alpha)
_STATE_INDEX = {"V": 0, "h": 1, "alpha": 3}


@dataclass(frozen=True)
class Envelope:
    """Envelope of validity of the curve fit and the actuator limits. Angles in rad.

    The envelope bounds are inclusive except ``phi_min`` (``phi > phi_min`` is required, the fit's
    ``0 < phi``). Actuator limits are inclusive.
    """

    V_min: float = 7000.0                      # ft/s
    V_max: float = 11000.0                     # ft/s
    h_min: float = 70000.0                     # ft
    h_max: float = 135000.0                    # ft
    alpha_min: float = math.radians(-5.0)      # rad
    alpha_max: float = math.radians(10.0)      # rad
    phi_min: float = 0.0                       # exclusive
    phi_max: float = 1.2
    phi_act_min: float = 0.05
    phi_act_max: float = 1.2
    delta_e_min: float = math.radians(-20.0)   # rad
    delta_e_max: float = math.radians(20.0)    # rad
    delta_c_min: float = math.radians(-20.0)   # rad
    delta_c_max: float = math.radians(20.0)    # rad

    def __post_init__(self) -> None:
        for name in BOUND_NAMES:
            v = getattr(self, name)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)) \
                    or not math.isfinite(v):
                raise ParameterError(f"envelope: '{name}' must be a finite number, got {show(v)}")
            object.__setattr__(self, name, float(v))
            lo, hi, unit = _PHYSICAL[_BOUND_INFO[name][0]]
            if not lo <= float(v) <= hi:
                u = f" {unit}" if unit else ""
                raise ParameterError(f"envelope: '{name}' = {float(v)!r}{u} is outside the "
                                     f"physical range [{lo:.6g}, {hi:.6g}]{u}")
        for k in range(0, len(BOUND_NAMES), 2):
            lo, hi = BOUND_NAMES[k], BOUND_NAMES[k + 1]
            if not getattr(self, lo) < getattr(self, hi):
                raise ParameterError(
                    f"envelope: '{lo}' must be smaller than '{hi}', got {getattr(self, lo)!r} >= "
                    f"{getattr(self, hi)!r}")

    def to_array(self) -> np.ndarray:
        """The bounds as a float64 array in the order of :data:`BOUND_NAMES` (angles in rad)."""
        return np.array([getattr(self, n) for n in BOUND_NAMES], dtype=float)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "<dict>") -> "Envelope":
        """Build from a mapping; angle bounds may be given in rad (``alpha_min``) or in degrees
        (``alpha_min_deg``), not both. Unspecified bounds keep their defaults."""
        if not isinstance(data, Mapping):
            raise ParameterError(f"{source}: the envelope must be a table, got {show(data)}")
        kwargs: dict[str, float] = {}
        for key, val in data.items():
            name = key[:-4] if key.endswith("_deg") else key
            if name not in _BOUND_INFO or (key.endswith("_deg") and name not in _ANGLE_BOUNDS):
                allowed = list(BOUND_NAMES) + [n + "_deg" for n in BOUND_NAMES
                                               if n in _ANGLE_BOUNDS]
                raise ParameterError(f"{source}: unknown envelope key '{key}'; allowed: {allowed}")
            if isinstance(val, bool) or not isinstance(val, (int, float)):
                raise ParameterError(
                    f"{source}: envelope key '{key}' must be a number, got {type(val).__name__} "
                    f"{show(val)}")
            if name in kwargs:
                raise ParameterError(f"{source}: envelope bound '{name}' given twice "
                                     f"(as '{name}' and '{name}_deg')")
            kwargs[name] = math.radians(val) if key.endswith("_deg") else float(val)
        try:
            return cls(**kwargs)
        except ParameterError as exc:
            raise ParameterError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path, table: str = "envelope") -> "Envelope":
        """Load from the table ``[envelope]`` (or ``table``, dotted allowed) of a TOML file."""
        path = Path(path)
        try:
            data: Any = read_toml(path, what="envelope file")
        except ConfigError as exc:
            raise ParameterError(str(exc)) from None
        for part in table.split("."):
            if not isinstance(data, Mapping) or part not in data:
                raise ParameterError(f"{path}: missing table '[{table}]'")
            data = data[part]
        if not isinstance(data, Mapping):
            raise ParameterError(f"{path}: '[{table}]' must be a table")
        return cls.from_dict(data, source=str(path))

    def replace(self, **changes: float) -> "Envelope":
        """A copy with some bounds changed (validated).

        Parameters
        ----------
        **changes
            Bound name (:data:`BOUND_NAMES`) -> value in internal units (rad for angles).
        """
        unknown = sorted(set(changes) - set(BOUND_NAMES))
        if unknown:
            raise ParameterError(f"envelope: unknown bound(s) {unknown}; allowed: "
                                 f"{list(BOUND_NAMES)}")
        return dataclasses.replace(self, **changes)


def load_envelope(path: str | Path, table: str = "envelope") -> Envelope:
    """Shorthand for :meth:`Envelope.from_toml`."""
    return Envelope.from_toml(path, table)


@njit(cache=True)
def envelope_check(x, env):
    """Compiled envelope check of a state ``x`` (11,) against ``env = Envelope.to_array()``.

    Returns 0 inside; -1 if any state is not finite; ``k`` (1-based index into :data:`BOUND_NAMES`)
    for the first violated bound among V, h, alpha (checked in that order).
    """
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return -1
    V = x[0]
    h = x[1]
    alpha = x[3]
    if V < env[_V_MIN]:
        return _V_MIN + 1
    if V > env[_V_MAX]:
        return _V_MAX + 1
    if h < env[_H_MIN]:
        return _H_MIN + 1
    if h > env[_H_MAX]:
        return _H_MAX + 1
    if alpha < env[_A_MIN]:
        return _A_MIN + 1
    if alpha > env[_A_MAX]:
        return _A_MAX + 1
    return 0


@njit(cache=True)
def input_check(phi, env):
    """Compiled check of the fit's fuel-equivalence-ratio range ``phi_min < phi <= phi_max``.

    Returns 0, -1 (not finite) or the code of ``phi_min`` / ``phi_max``.
    """
    if not math.isfinite(phi):
        return -1
    if phi <= env[_PHI_MIN]:
        return _PHI_MIN + 1
    if phi > env[_PHI_MAX]:
        return _PHI_MAX + 1
    return 0


@njit(cache=True)
def actuator_check(phi, delta_e, delta_c, env):
    """Compiled check of the actuator limits (inclusive). Returns 0, -1 or the bound's code."""
    if not (math.isfinite(phi) and math.isfinite(delta_e) and math.isfinite(delta_c)):
        return -1
    if phi < env[_PHI_ACT_MIN]:
        return _PHI_ACT_MIN + 1
    if phi > env[_PHI_ACT_MAX]:
        return _PHI_ACT_MAX + 1
    if delta_e < env[_DE_MIN]:
        return _DE_MIN + 1
    if delta_e > env[_DE_MAX]:
        return _DE_MAX + 1
    if delta_c < env[_DC_MIN]:
        return _DC_MIN + 1
    if delta_c > env[_DC_MAX]:
        return _DC_MAX + 1
    return 0


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def envelope_message(code: int, value: float | None = None, envelope: Envelope | None = None
                     ) -> str | None:
    """Text of a check code: ``None`` for 0, else e.g. ``"alpha = 11.2 deg above 10 deg"``.

    Parameters
    ----------
    code : int
        A code of :func:`envelope_check`, :func:`input_check` or :func:`actuator_check`.
    value : float, optional
        The offending value in internal units (rad for angles); without it the message names the
        bound only (``"alpha above 10 deg"``).
    envelope : Envelope, optional
        The envelope the code was computed with (default: :class:`Envelope`).
    """
    code = int(code)
    if code == CODE_INSIDE:
        return None
    if code == CODE_NONFINITE:
        return "non-finite value" if value is None else f"non-finite value {float(value)!r}"
    if not 1 <= code <= len(BOUND_NAMES):
        raise ValueError(f"unknown envelope code {code}; valid: -1, 0 .. {len(BOUND_NAMES)}")
    env = envelope or Envelope()
    name = BOUND_NAMES[code - 1]
    qty, unit, rel, angle = _BOUND_INFO[name]
    bound = getattr(env, name)
    if angle:
        bound = math.degrees(bound)
    sfx = f" {unit}" if unit else ""
    if value is None:
        return f"{qty} {rel} {_fmt(bound)}{sfx}"
    shown = math.degrees(value) if angle else value
    return f"{qty} = {_fmt(shown)}{sfx} {rel} {_fmt(bound)}{sfx}"


def _state_value(code: int, x: np.ndarray) -> float | None:
    if code <= 0:
        return None
    qty = _BOUND_INFO[BOUND_NAMES[code - 1]][0]
    return float(x[_STATE_INDEX[qty]])


def envelope_violation(x, envelope: Envelope | None = None, u=None) -> str | None:
    """Which envelope bound the state ``x`` (and, if given, the input ``u = [phi, delta_e]``)
    violates, as text (``"alpha = 11.2 deg above 10 deg"``), or ``None`` inside the envelope.

    Checks, in order: finiteness of ``x``, V, h, alpha, then the fit's range of phi.
    """
    env = envelope or Envelope()
    x = np.asarray(x, dtype=float).reshape(-1)
    arr = env.to_array()
    code = envelope_check(x, arr)
    if code == CODE_NONFINITE:
        from fahv.vehicle.eom import STATE_NAMES

        bad = [f"{STATE_NAMES[i] if x.size == len(STATE_NAMES) else i} = {float(x[i])!r}"
               for i in range(x.size) if not math.isfinite(x[i])]
        return "non-finite state: " + ", ".join(bad)
    if code:
        return envelope_message(code, _state_value(code, x), env)
    if u is not None:
        phi = float(np.asarray(u, dtype=float).reshape(-1)[0])
        code = input_check(phi, arr)
        if code == CODE_NONFINITE:
            return f"non-finite input: phi = {phi!r}"
        if code:
            return envelope_message(code, phi, env)
    return None


def actuator_violation(phi: float, delta_e: float, delta_c: float,
                       envelope: Envelope | None = None) -> str | None:
    """Which actuator limit ``(phi, delta_e, delta_c)`` violates, as text, or ``None``."""
    env = envelope or Envelope()
    code = actuator_check(float(phi), float(delta_e), float(delta_c), env.to_array())
    if code == CODE_NONFINITE:
        return (f"non-finite input: phi = {float(phi)!r}, delta_e = {float(delta_e)!r}, "
                f"delta_c = {float(delta_c)!r}")
    if code == 0:
        return None
    qty = _BOUND_INFO[BOUND_NAMES[code - 1]][0]
    value = {"phi": phi, "delta_e": delta_e, "delta_c": delta_c}[qty]
    return envelope_message(code, float(value), env)
