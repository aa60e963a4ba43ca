"""Shared helpers for frozen-dataclass configuration loaded from TOML (controller, scenario).

Each configuration section is a frozen dataclass; :func:`from_mapping` validates a TOML table
against the dataclass fields (unknown key, wrong type, out-of-range value) and names the key, the
value and what is allowed in its message. Every loader reads its file with :func:`read_toml`,
which reads bytes and turns a missing or unreadable file, a file that is not UTF-8 (Latin-1,
UTF-16), invalid TOML and values nested too deeply into a :class:`ConfigError` naming the file.
The same checks apply to objects built from Python (:func:`check_fields`) and to
:meth:`TomlConfig.replace`: every entry point refuses the same values with the same message.
"""

from __future__ import annotations

import codecs
import dataclasses
import math
import numbers
import stat
import tomllib
import typing
import warnings
from pathlib import Path
from typing import Any, Mapping, TypeVar

__all__ = ["ConfigError", "ConfigWarning", "from_mapping", "to_mapping", "read_toml",
           "check_range", "check_int", "check_choice", "check_fields", "dump_toml", "TomlConfig",
           "show", "MAX_FILE_BYTES", "MAX_DEPTH"]

T = TypeVar("T")

#: Largest configuration file read (bytes); the shipped files are a few kB.
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Deepest nesting of tables and arrays accepted in a configuration file.
MAX_DEPTH = 8


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the key, the value and what is allowed.

    Every input problem the package reports (a bad file, key, value or command-line option) is
    this error or a subclass of it (e.g. :class:`fahv.vehicle.parameters.ParameterError`).
    """


class ConfigWarning(UserWarning):
    """Input that is accepted but probably not what was meant (e.g. an empty section)."""


def show(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (values in messages stay on one short line)."""
    try:
        text = repr(value)
    except Exception:  # pragma: no cover - a repr that fails
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _decode(raw: bytes, path: Path) -> str:
    """UTF-8 text of a file's bytes (a UTF-8 BOM is dropped), or a ConfigError naming the file."""
    for bom, name in ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
                      (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16")):
        if raw.startswith(bom):
            raise ConfigError(f"{path}: the file is encoded as {name}; TOML files must be UTF-8 "
                              "(save it as UTF-8)")
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]
    if b"\x00" in raw:
        line = raw.count(b"\n", 0, raw.index(b"\x00")) + 1
        raise ConfigError(f"{path}: the file holds NUL bytes (line {line}): is it UTF-16 or a "
                          "binary file? TOML files must be UTF-8 text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ConfigError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} on line {line}); "
                          "TOML files must be UTF-8: save it as UTF-8 (Latin-1 and UTF-16 are "
                          "not accepted)") from None


def _check_depth(data: Any, path: Path) -> None:
    """Refuse tables or arrays nested deeper than :data:`MAX_DEPTH` (named by their key)."""
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack:
        value, key, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ConfigError(f"{path}: key '{key}' is nested more than {MAX_DEPTH} levels deep "
                              "(tables and arrays); no setting needs that")
        if isinstance(value, Mapping):
            stack.extend((v, f"{key}.{k}" if key else str(k), depth + 1) for k, v in value.items())
        elif isinstance(value, list):
            stack.extend((v, f"{key}[{i}]", depth + 1) for i, v in enumerate(value))


def read_toml(path: str | Path, *, what: str = "file") -> dict[str, Any]:
    """Read a TOML file, turning every file and syntax problem into :class:`ConfigError`.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the "not found" message (e.g. ``"parameter file"``).

    Returns
    -------
    dict
        The parsed tables.

    Raises
    ------
    ConfigError
        When the file is missing, a folder, unreadable, larger than :data:`MAX_FILE_BYTES`, not
        UTF-8 (Latin-1, UTF-16), not valid TOML, or nested more than :data:`MAX_DEPTH` levels;
        the message names the file.
    """
    if isinstance(path, str) and not path.strip():
        raise ConfigError(f"{what}: no file name given (empty path)")
    try:
        path = Path(path)
        st = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except (OSError, ValueError, TypeError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise ConfigError(f"{what} {show(str(path), 200)}: cannot read it ({reason})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{path}: is a folder, not a TOML {what}")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{path}: not a regular file (a TOML {what} is expected)")
    if st.st_size > MAX_FILE_BYTES:
        raise ConfigError(f"{path}: {st.st_size} bytes is too large for a TOML {what} "
                          f"(at most {MAX_FILE_BYTES} bytes)")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    text = _decode(raw, path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(f"{path}: values nested too deeply to parse (at most {MAX_DEPTH} "
                          "levels of tables and arrays)") from None
    _check_depth(data, path)
    return data


def existing_path(spec: str | Path) -> Path | None:
    """``spec`` as a :class:`~pathlib.Path` if it names something that exists, else ``None``.

    An empty name, and a name the operating system refuses (too long, a NUL byte), count as not
    existing, so that a caller can say "neither a preset nor a file" instead of raising OSError.
    """
    try:
        path = Path(spec)
        return path if str(spec).strip() and path.exists() else None
    except (OSError, ValueError):
        return None


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) \
        and type(value).__name__ != "bool_"


def _as_float(value: Any) -> float:
    try:
        return float(value)
    except OverflowError:
        return math.copysign(math.inf, value)


def _type_ok(value: Any, hint: Any) -> tuple[bool, Any]:
    origin = typing.get_origin(hint)
    if hint is float:
        if not _is_real(value):
            return False, value
        return True, _as_float(value)
    if hint is int:
        ok = isinstance(value, numbers.Integral) and _is_real(value)
        return ok, (int(value) if ok else value)
    if hint is bool:
        ok = isinstance(value, bool) or type(value).__name__ == "bool_"
        return ok, (bool(value) if ok else value)
    if hint is str:
        return isinstance(value, str), value
    if hint is dict or origin in (dict, Mapping) or hint is Mapping:
        ok = isinstance(value, Mapping)
        return ok, (dict(value) if ok else value)
    if origin is tuple:
        args = typing.get_args(hint)
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__") \
                or not hasattr(value, "__iter__"):
            return False, value
        value = list(value)
        if len(args) == 2 and args[1] is Ellipsis:
            items = [_type_ok(v, args[0]) for v in value]
        else:
            if len(value) != len(args):
                return False, value
            items = [_type_ok(v, a) for v, a in zip(value, args)]
        if not all(ok for ok, _ in items):
            return False, value
        return True, tuple(v for _, v in items)
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>" \
            or type(hint).__name__ == "UnionType":
        for a in typing.get_args(hint):
            if a is type(None):
                if value is None:
                    return True, None
                continue
            ok, v = _type_ok(value, a)
            if ok:
                return True, v
        return False, value
    if dataclasses.is_dataclass(hint):
        return isinstance(value, (Mapping, hint)), value
    return True, value


def _type_name(hint: Any) -> str:
    origin = typing.get_origin(hint)
    if origin is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return f"a list of {len(args)} {', '.join(_type_name(a) for a in args)}"
    if dataclasses.is_dataclass(hint) or hint is dict or origin in (dict, Mapping):
        return "a table"
    if typing.get_args(hint):
        names = [_type_name(a) for a in typing.get_args(hint) if a is not type(None)]
        return " or ".join(names)
    return getattr(hint, "__name__", str(hint))


def check_fields(obj: Any, where: str = "") -> None:
    """Check (and normalise in place) the type of every field of a frozen dataclass instance.

    The same rules as :func:`from_mapping` (numbers for floats, integers for ints, lists of the
    right length for tuples, tables for sections), so that an object built from Python is
    refused exactly like the same values in a file. Integers given for float fields become floats
    and lists become tuples.

    Parameters
    ----------
    obj : dataclass instance
        The object, from its ``__post_init__``.
    where : str
        Prefix of the key names in messages (e.g. ``"initial_state"``).

    Raises
    ------
    ConfigError
        For a value of the wrong type; the message names the key, the value and the type.
    """
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        hint = hints[f.name]
        full = f"{where}.{f.name}" if where else f.name
        if dataclasses.is_dataclass(hint):
            if not isinstance(value, hint):
                raise ConfigError(f"key '{full}' must be a {hint.__name__} (a table), got "
                                  f"{show(value)}")
            continue
        ok, conv = _type_ok(value, hint)
        if not ok:
            raise ConfigError(f"key '{full}' must be {_type_name(hint)}, got {show(value)}")
        if conv is not value:
            object.__setattr__(obj, f.name, conv)


def from_mapping(cls: type[T], data: Mapping[str, Any], *, where: str = "",
                 source: str = "") -> T:
    """Build the frozen dataclass ``cls`` from a TOML table, validating keys and types.

    Nested dataclass fields are read from sub-tables. Missing keys take the field default; an
    empty sub-table is accepted with a :class:`ConfigWarning` (its defaults fill it).

    Parameters
    ----------
    cls : dataclass type
        The configuration class.
    data : Mapping
        The table.
    where : str
        Dotted name of the table, for messages.
    source : str
        The file the table came from, for the warning of an empty section.

    Returns
    -------
    object
        The instance.

    Raises
    ------
    ConfigError
        On an unknown key, a wrong type or an out-of-range value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"'{where or cls.__name__}' must be a table, got {show(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        full = f"{where}.{key}" if where else key
        if key not in fields:
            raise ConfigError(f"unknown key '{full}'; allowed: {sorted(fields)}")
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            if isinstance(value, hint):
                kwargs[key] = value
                continue
            if isinstance(value, Mapping) and not value:
                warnings.warn(f"{source + ': ' if source else ''}section [{full}] is empty; its "
                              "defaults are used", ConfigWarning, stacklevel=2)
            kwargs[key] = from_mapping(hint, value, where=full, source=source)
            continue
        ok, conv = _type_ok(value, hint)
        if not ok:
            raise ConfigError(f"key '{full}' must be {_type_name(hint)}, got {show(value)}")
        kwargs[key] = conv
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if where and f"'{where}." not in str(exc) and not str(exc).startswith(f"in [{where}]"):
            raise ConfigError(f"in [{where}]: {exc}") from None
        raise
    except TypeError as exc:  # a required field missing
        raise ConfigError(f"'{where or cls.__name__}': {exc}") from None


def to_mapping(obj: Any) -> Any:
    """The inverse of :func:`from_mapping`: nested dicts and lists (for TOML/JSON output)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, Mapping):
        return {k: to_mapping(v) for k, v in obj.items()}
    return obj


def check_range(name: str, value: float, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False, unit: str = "") -> None:
    """Raise :class:`ConfigError` unless ``value`` is a finite number with ``lo <= value <= hi``.

    Parameters
    ----------
    name : str
        The key, as the user writes it (e.g. ``"initial_state.V"``).
    value : float
        The value.
    lo, hi : float, optional
        Bounds (``None``: unbounded).
    lo_open, hi_open : bool
        Exclude the bound itself.
    unit : str
        Unit shown in the message.

    Raises
    ------
    ConfigError
        For a value that is not a number, NaN or infinite, or outside the range; the message names
        the key, the value and the allowed range.
    """
    u = f" {unit}" if unit else ""
    if not _is_real(value):
        raise ConfigError(f"key '{name}' must be a number, got {show(value)}")
    v = _as_float(value)
    if not math.isfinite(v):
        raise ConfigError(f"key '{name}' must be a finite number, got {show(value)}")
    bad = (lo is not None and (v <= lo if lo_open else v < lo)) or (
        hi is not None and (v >= hi if hi_open else v > hi))
    if bad:
        # an infinite bound is never allowed (the value must be finite): open bracket
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ConfigError(f"key '{name}' = {show(value)}{u} is outside the allowed range "
                          f"{left}{lo_s}, {hi_s}{right}{u}")


def check_int(name: str, value: int, lo: int | None = None, hi: int | None = None) -> None:
    """Raise :class:`ConfigError` unless ``value`` is an integer in ``[lo, hi]``.

    Parameters
    ----------
    name : str
        The key or option.
    value : int
        The value.
    lo, hi : int, optional
        Inclusive bounds.

    Raises
    ------
    ConfigError
        For a non-integer or a value outside the range.
    """
    if not (isinstance(value, numbers.Integral) and _is_real(value)):
        raise ConfigError(f"key '{name}' must be an integer, got {show(value)}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        lo_s = "-inf" if lo is None else str(lo)
        hi_s = "inf" if hi is None else str(hi)
        raise ConfigError(f"key '{name}' = {show(value)} is outside the allowed range "
                          f"[{lo_s}, {hi_s}]")


def check_choice(name: str, value: Any, allowed: typing.Sequence[str]) -> None:
    """Raise :class:`ConfigError` unless ``value`` is one of ``allowed``.

    Parameters
    ----------
    name : str
        The key.
    value : object
        The value.
    allowed : sequence of str
        The accepted values.

    Raises
    ------
    ConfigError
        Naming the key, the value and the allowed values.
    """
    if not isinstance(value, str) or value not in allowed:
        raise ConfigError(f"key '{name}' = {show(value)}; allowed: {list(allowed)}")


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
        """Load and validate from a TOML file; errors name the file, the key and what is allowed.

        Parameters
        ----------
        path : str or Path
            The file (UTF-8 TOML).

        Raises
        ------
        ConfigError
            For a file problem (:func:`read_toml`), an empty file, or an invalid key or value.
        """
        data = read_toml(path)
        if not data:
            raise ConfigError(f"{path}: the file holds no settings (empty or comments only); "
                              f"write at least one key of {cls.__name__}")
        try:
            return from_mapping(cls, data, source=str(path))
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None

    def to_toml(self) -> str:
        """The configuration as TOML text (round-trips through :meth:`from_toml`)."""
        return dump_toml(to_mapping(self))

    def replace(self, **changes: Any):
        """A copy with fields changed; nested sections by ``section__field=value``
        (e.g. ``adaptation__beta_q=10``, ``initial_state__V=8000``).

        The copy is validated like a file: unknown names, wrong types and out-of-range values
        raise :class:`ConfigError`.

        Parameters
        ----------
        **changes
            Field name (or ``section__field``) -> new value.

        Returns
        -------
        object
            The validated copy.
        """
        data = to_mapping(self)
        names = [f.name for f in dataclasses.fields(self) if f.init]
        for k, v in changes.items():
            v = to_mapping(v)
            if "__" in k:
                sec, fld = k.split("__", 1)
                sections = [n for n in names if dataclasses.is_dataclass(getattr(self, n))]
                if sec not in sections:
                    raise ConfigError(f"unknown settings section {sec!r} in {k!r}; allowed: "
                                      f"{sections}")
                data[sec][fld] = v
            else:
                if k not in names:
                    raise ConfigError(f"unknown key {k!r}; allowed: {sorted(names)}")
                data[k] = v
        return from_mapping(type(self), data)
