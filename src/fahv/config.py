"""Shared helpers for frozen-dataclass configuration loaded from TOML (controller, scenario).

Each configuration section is a frozen dataclass; :func:`from_mapping` validates a TOML table
against the dataclass fields (unknown key, wrong type, out-of-range value) and names the key, the
value and what is allowed in its message.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from pathlib import Path
from typing import Any, Mapping, TypeVar

__all__ = ["ConfigError", "from_mapping", "to_mapping", "read_toml", "check_range", "dump_toml",
           "TomlConfig"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the key, the value and what is allowed."""


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning file and syntax problems into :class:`ConfigError`."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"file not found: {path}")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from exc


def _type_ok(value: Any, hint: Any) -> tuple[bool, Any]:
    origin = typing.get_origin(hint)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False, value
        return True, float(value)
    if hint is int:
        return (isinstance(value, int) and not isinstance(value, bool)), value
    if hint is bool:
        return isinstance(value, bool), value
    if hint is str:
        return isinstance(value, str), value
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            return False, value
        if len(args) == 2 and args[1] is Ellipsis:
            items = [_type_ok(v, args[0]) for v in value]
        else:
            if len(value) != len(args):
                return False, value
            items = [_type_ok(v, a) for v, a in zip(value, args)]
        if not all(ok for ok, _ in items):
            return False, value
        return True, tuple(v for _, v in items)
    if origin is typing.Union or str(origin) == "types.UnionType":
        for a in typing.get_args(hint):
            if a is type(None) and value is None:
                return True, None
            ok, v = _type_ok(value, a)
            if ok:
                return True, v
        return False, value
    if dataclasses.is_dataclass(hint):
        return isinstance(value, Mapping), value
    return True, value


def _type_name(hint: Any) -> str:
    origin = typing.get_origin(hint)
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return f"a list of {len(args)} {', '.join(_type_name(a) for a in args)}"
    if dataclasses.is_dataclass(hint):
        return "a table"
    return getattr(hint, "__name__", str(hint))


def from_mapping(cls: type[T], data: Mapping[str, Any], *, where: str = "") -> T:
    """Build the frozen dataclass ``cls`` from a TOML table, validating keys and types.

    Nested dataclass fields are read from sub-tables. Missing keys take the field default.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"'{where or cls.__name__}' must be a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        full = f"{where}.{key}" if where else key
        if key not in fields:
            raise ConfigError(f"unknown key '{full}'; allowed: {sorted(fields)}")
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            kwargs[key] = from_mapping(hint, value, where=full)
            continue
        ok, conv = _type_ok(value, hint)
        if not ok:
            raise ConfigError(f"key '{full}' must be {_type_name(hint)}, got {value!r}")
        kwargs[key] = conv
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if where:
            raise ConfigError(f"in [{where}]: {exc}") from None
        raise


def to_mapping(obj: Any) -> Any:
    """The inverse of :func:`from_mapping`: nested dicts and lists (for TOML/JSON output)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, Mapping):
        return {k: to_mapping(v) for k, v in obj.items()}
    return obj


def check_range(name: str, value: float, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False, unit: str = "") -> None:
    """Raise :class:`ConfigError` unless ``lo <= value <= hi`` (open ends as flagged) and finite."""
    u = f" {unit}" if unit else ""
    if not math.isfinite(value):
        raise ConfigError(f"key '{name}' must be finite, got {value!r}")
    bad = (lo is not None and (value <= lo if lo_open else value < lo)) or (
        hi is not None and (value >= hi if hi_open else value > hi))
    if bad:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ConfigError(f"key '{name}' = {value!r}{u} is outside the allowed range "
                          f"{left}{lo_s}, {hi_s}{right}{u}")


def _without_none(v: Any) -> Any:
    """Drop ``None`` values (TOML has no null) from nested mappings; tuples become lists."""
    if isinstance(v, Mapping):
        return {str(k): _without_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, (list, tuple)):
        return [_without_none(x) for x in v]
    return v


def dump_toml(data: Mapping[str, Any]) -> str:
    """Write nested mappings as TOML text with :mod:`tomli_w`; ``None`` values are left out.

    Parameters
    ----------
    data : Mapping
        Tables are nested mappings; values are bools, numbers (``inf`` allowed), strings (any
        characters, newlines included), and lists of these.

    Returns
    -------
    str
        TOML text that :func:`tomllib.loads` reads back to ``data`` (less the ``None`` values).

    Raises
    ------
    TypeError
        For a value TOML cannot hold (e.g. an arbitrary object).
    """
    import tomli_w

    return tomli_w.dumps(_without_none(data))


class TomlConfig:
    """Mixin for the top-level frozen configuration dataclasses: TOML in and out, and ``replace``
    with ``section__field=value`` for the fields of nested sections."""

    @classmethod
    def from_toml(cls, path: str | Path):
        """Load and validate from a TOML file; errors name the file, the key and what is allowed."""
        data = read_toml(path)
        try:
            return from_mapping(cls, data)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    def to_toml(self) -> str:
        """The configuration as TOML text (round-trips through :meth:`from_toml`)."""
        return dump_toml(to_mapping(self))

    def replace(self, **changes: Any):
        """A copy with fields changed; nested sections by ``section__field=value``
        (e.g. ``adaptation__beta_q=10``, ``initial_state__V=8000``)."""
        top: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for k, v in changes.items():
            if "__" in k:
                sec, fld = k.split("__", 1)
                nested.setdefault(sec, {})[fld] = v
            else:
                top[k] = v
        for sec, vals in nested.items():
            if not (hasattr(self, sec) and dataclasses.is_dataclass(getattr(self, sec))):
                raise ConfigError(f"unknown settings section {sec!r}")
            top[sec] = dataclasses.replace(getattr(self, sec), **vals)
        return dataclasses.replace(self, **top)
