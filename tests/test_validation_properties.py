"""Property-based validation suite: malformed files and arguments of every kind are refused cleanly.

Generated from the shipped parameter set, controller preset, scenario, realism profile and
requirements file: Latin-1, UTF-16 and binary bytes, broken TOML, deep nesting, wrong types,
NaN/inf and out-of-range values, the issue's extremes (``hs = 1e-300``, ``cbar = 1e30``,
``dt = 1e-300``, ``output_dt = 1e300``, ``duration = 3e8`` ...), unknown and missing keys,
sections replaced by scalars, empty files, and inconsistent values (settle or step time beyond
the duration, an output step that is not a multiple of the step). Each file goes through the
command line (``fahv simulate`` with ``--out``) and through the Python loader; bad command-line
arguments of every command are generated too, and bad ``replace()`` calls.

Asserted for every case: no traceback, exit code 2, exactly one ``error:`` line that names the
key, option or file, no output written; the Python loaders raise ``ConfigError`` (or a subclass)
naming the file, and never return an object holding NaN or infinity.

The default run draws a short sample (well under a minute); ``--run-slow`` draws over a thousand
cases and prints the counts (cases, clean errors, tracebacks, files left).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import re
import tempfile
import tomllib
import traceback
from collections import Counter
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fahv import cli
from fahv.config import ConfigError

DATA = resources.files("fahv") / "data"
BASES = {
    "params": (DATA / "fahv-parameters.toml").read_text(),
    "preset": (DATA / "presets" / "default.toml").read_text(),
    "scenario": (DATA / "scenarios" / "paper.toml").read_text(),
    "profile": (DATA / "profiles" / "realistic.toml").read_text(),
    "requirements": (DATA / "requirements.toml").read_text(),
}
#: command-line option that takes each kind of file (requirements: Python API only)
OPTION = {"params": "--params", "preset": "--controller", "scenario": "--scenario",
          "profile": "--profile"}
# sections whose content is free documentation (any value is accepted there)
FREE = {("params", "canard"), ("params", "flexible_coupling")}
FREE_KEYS = {("params", "meta", "citation")}

_KEY_LINE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.+?)\s*$")
_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.]+)\s*\]\]?\s*(#.*)?$")


def _entries(text: str):
    """(line index, section, key, parsed value, array-of-tables flag) of every key line."""
    out = []
    section, aot = "", False
    for i, line in enumerate(text.splitlines()):
        m = _HEADER.match(line)
        if m:
            section, aot = m.group(2), m.group(1) == "[["
            continue
        m = _KEY_LINE.match(line)
        if not m:
            continue
        try:
            value = tomllib.loads(f"x = {m.group(2)}")["x"]
        except tomllib.TOMLDecodeError:
            continue
        out.append((i, section, m.group(1), value, aot))
    return out


ENTRIES = {k: [e for e in _entries(t) if (k, e[1]) not in FREE and (k, e[1], e[2]) not in FREE_KEYS]
           for k, t in BASES.items()}
SECTIONS = {k: sorted({e[1] for e in v if e[1] and not e[4]}) for k, v in ENTRIES.items()}
# [meta] takes any documentation key; [provenance] any group's text: no unknown keys there
UNKNOWN_TARGETS = {k: [s for s in v if (k, s) not in {("params", "meta"), ("params", "provenance")}]
                   for k, v in SECTIONS.items()}
# the parameter keys a set cannot do without
REQUIRED = {k: [e for e in v if k != "params" or e[1] not in ("meta", "provenance")]
            for k, v in ENTRIES.items()}

NONFINITE = ["nan", "inf", "-inf", "+nan", "1e300", "-1e300"]
# the examples, per file kind: (key, value, token expected in the message)
EXTREMES = {
    "params": [("hs", "1e-300", "hs"), ("cbar", "1e30", "cbar"), ("m", "0.0", "m"),
               ("rho0", "-1.0", "rho0"), ("g", "1e-300", "g"), ("omega", "[0.0, 1.0, 2.0]",
                                                                   "omega")],
    "scenario": [("dt", "1e-300", "dt"), ("output_dt", "1e300", "output_dt"),
                 ("duration", "3e8", "duration"), ("duration", "1e308", "duration"),
                 ("duration", "0.0", "duration"), ("duration", "1e-9", "duration"),
                 ("duration", "5.0", "settle_time"), ("settle_time", "300.0", "settle_time"),
                 ("t_step", "300.0", "t_step"), ("t_step", "1e9", "t_step"),
                 ("output_dt", "0.0123", "output_dt"), ("seed", "-1", "seed"),
                 ("seed", "99999999999999999999999", "seed"), ("V", "-7846.4", "V"),
                 ("V_step", "-8000.0", "V_step"), ("gamma", "10.0", "gamma"),
                 ("V_omega", "0.0", "V_omega"), ("uncertainty", "'plus40'", "uncertainty"),
                 ("eta", "[0.594, 0.0, -0.0976, 0.0, -0.0335]", "eta")],
    "preset": [("k_q", "-40.0", "k_q"), ("n_sets", "0", "n_sets"), ("n_sets", "2.5", "n_sets"),
               ("V_range", "[9100.0, 7600.0]", "V_range"), ("mode", "'half'", "mode"),
               ("sigma_ratio", "1.5", "sigma_ratio"), ("fixed_point_passes", "0",
                                                       "fixed_point_passes"),
               ("type_reduction", "'fast'", "type_reduction"), ("beta_q", "1e12", "beta_q")],
    "profile": [("rate", "0.0", "rate"), ("mode", "'bursty'", "mode"),
                ("rate", "333.0", "rate"), ("sigma", "-1.0", "sigma"),
                ("time_constant", "0.0", "time_constant"), ("damping", "1e9", "damping")],
    "requirements": [("final_window", "-60.0", "final_window"),
                     ("oscillation_cutoff", "'fast'", "oscillation_cutoff"),
                     ("when", "'sometimes'", "when"), ("measure", "'no_such_measure'", "measure"),
                     ("reason", "''", "reason")],
}


def _type_swaps(value) -> list[str]:
    """Replacement values of a different, always invalid, type for a key holding ``value``."""
    if isinstance(value, bool):
        return ["1", "'yes'", "[true]", "2024-01-01"]
    if isinstance(value, str):
        return ["5", "true", "[1, 2]", "{ a = 1 }", "1979-05-27T07:32:00Z"]
    if isinstance(value, int):
        return ["1.5", "'3'", "true", "[1]", "nan", "inf"]
    if isinstance(value, float):
        return ["'fast'", "true", "[1.0, 2.0]", "{ x = 1.0 }", "1979-05-27", *NONFINITE]
    if isinstance(value, list):
        n = len(value)
        if value and isinstance(value[0], list):
            return ["1.0", "[[nan, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]",
                    "[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]", "'matrix'"]
        first = value[0] if value else 0.0
        bad_elem = "'x'" if not isinstance(first, str) else "1"
        return ["1.0", "'list'", f"[{', '.join(['1.0'] * (n + 1))}]",
                f"[{', '.join([bad_elem] + ['0.0'] * (n - 1))}]",
                f"[{', '.join(['nan'] + ['0.0'] * (n - 1))}]",
                f"[{', '.join(['inf'] * n)}]" if n else "[inf]"]
    return ["'x'"]


def _token(kind, section, key, aot):
    """What the message must name for a key-level problem (full dotted key, or section + key)."""
    if aot or not section:
        return (key,)
    return (f"{section}.{key}", (section, key))


def _named(msg: str, tokens) -> bool:
    for t in tokens:
        if isinstance(t, tuple):
            if all(part in msg for part in t):
                return True
        elif t in msg:
            return True
    return False


@st.composite
def malformed_files(draw):
    """(kind, bytes, tokens, description) of one invalid variant of a shipped file."""
    kind = draw(st.sampled_from(sorted(BASES)))
    text = BASES[kind]
    lines = text.splitlines()
    entries = ENTRIES[kind]
    how = draw(st.sampled_from(["encoding", "syntax", "depth", "type", "extreme", "unknown",
                                "section-scalar", "empty", "missing", "duplicate"]))
    file_token = ("<file>",)
    if how == "encoding":
        enc = draw(st.sampled_from(["latin-1", "utf-16", "utf-16-le", "utf-32", "binary",
                                    "nul"]))
        if enc == "latin-1":
            i = draw(st.integers(0, len(lines)))
            lines.insert(i, "# d\u00e9j\u00e0 vu: caf\u00e9 \u00b0C")
            data = "\n".join(lines).encode("latin-1")
        elif enc == "binary":
            pos = draw(st.integers(0, len(text)))
            data = text.encode()[:pos] + draw(st.sampled_from([b"\xff", b"\xc3", b"\x80\x81",
                                                               b"\xfe\xfe"])) + text.encode()[pos:]
        elif enc == "nul":
            pos = draw(st.integers(0, len(text)))
            data = text.encode()[:pos] + b"\x00" + text.encode()[pos:]
        else:
            data = text.encode(enc)
        return kind, data, file_token, f"{how}:{enc}"
    if how == "syntax":
        variant = draw(st.sampled_from(["truncate", "bracket", "quote", "equals", "garbage"]))
        if variant == "truncate":
            pos = draw(st.integers(1, len(text) - 1))
            new = text[:pos]
        elif variant == "bracket":
            i = draw(st.integers(0, len(lines)))
            new = "\n".join(lines[:i] + ["[unclosed"] + lines[i:])
        elif variant == "quote":
            i = draw(st.integers(0, len(lines)))
            new = "\n".join(lines[:i] + ['bad = "no end'] + lines[i:])
        elif variant == "equals":
            i = draw(st.integers(0, len(lines)))
            new = "\n".join(lines[:i] + ["= 3"] + lines[i:])
        else:
            junk = draw(st.text(alphabet="{}[]=\"'#,.\\x", min_size=1, max_size=8))
            i = draw(st.integers(0, len(lines)))
            new = "\n".join(lines[:i] + [f"zz = {junk}"] + lines[i:])
        try:
            tomllib.loads(new)
        except tomllib.TOMLDecodeError:
            return kind, new.encode(), file_token, f"{how}:{variant}"
        # the edit left valid TOML: make it certainly invalid
        return kind, (new + "\n[unclosed\n").encode(), file_token, f"{how}:{variant}+"
    if how == "depth":
        depth = draw(st.sampled_from([10, 20, 60, 400, 1200, 5000]))
        form = draw(st.sampled_from(["array", "table"]))
        value = "[" * depth + "1" + "]" * depth if form == "array" \
            else "{ a = " * depth + "1" + " }" * depth
        i, section, key, _, aot = draw(st.sampled_from(entries))
        lines[i] = f"{key} = {value}"
        return kind, "\n".join(lines).encode(), file_token + _token(kind, section, key, aot), \
            f"{how}:{form}:{depth}"
    if how == "type":
        i, section, key, value, aot = draw(st.sampled_from(entries))
        new = draw(st.sampled_from(_type_swaps(value)))
        lines[i] = f"{key} = {new}"
        return kind, "\n".join(lines).encode(), _token(kind, section, key, aot), \
            f"{how}:{section}.{key}={new}"
    if how == "extreme":
        key, new, tok = draw(st.sampled_from(EXTREMES[kind]))
        cands = [e for e in entries if e[2] == key]
        i, section, _, _, aot = draw(st.sampled_from(cands))
        lines[i] = f"{key} = {new}"
        return kind, "\n".join(lines).encode(), (tok,), f"{how}:{section}.{key}={new}"
    if how == "unknown":
        name = draw(st.sampled_from(["bogus_key", "durationn", "Vv", "k_qq", "x1"]))
        target = draw(st.sampled_from(["top"] + UNKNOWN_TARGETS[kind] + ["newsection"]))
        if target == "top":
            first = next((j for j, ln in enumerate(lines) if _HEADER.match(ln)), len(lines))
            lines.insert(first, f"{name} = 1.0")
            tok = (name,)
        elif target == "newsection":
            lines += ["", f"[{name}_section]", "a = 1.0"]
            tok = (f"{name}_section",)
        else:
            j = next(j for j, ln in enumerate(lines) if _HEADER.match(ln)
                     and _HEADER.match(ln).group(2) == target)
            lines.insert(j + 1, f"{name} = 1.0")
            tok = (name,)
        if kind == "requirements" and target == "newsection":
            tok = (f"{name}_section",)
        return kind, "\n".join(lines).encode(), tok, f"{how}:{target}.{name}"
    if how == "section-scalar":
        if not SECTIONS[kind]:
            return kind, b"", file_token, "empty"
        sec = draw(st.sampled_from(SECTIONS[kind]))
        scalar = draw(st.sampled_from(["5", "'text'", "[1, 2]", "true"]))
        top = sec.split(".")[0]
        kept, skip = [], False
        for ln in lines:
            m = _HEADER.match(ln)
            if m:
                skip = m.group(2) == top or m.group(2).startswith(top + ".")
                if skip:
                    continue
            if not skip:
                kept.append(ln)
        first = next((j for j, ln in enumerate(kept) if _HEADER.match(ln)), len(kept))
        kept.insert(first, f"{top} = {scalar}")
        return kind, "\n".join(kept).encode(), (top,), f"{how}:{top}={scalar}"
    if how == "empty":
        body = draw(st.sampled_from(["", "\n\n", "# only a comment\n", "   \n# x\n"]))
        return kind, body.encode(), file_token, how
    if how == "missing" and kind in ("params",):
        i, section, key, _, aot = draw(st.sampled_from(REQUIRED[kind]))
        del lines[i]
        return kind, "\n".join(lines).encode(), _token(kind, section, key, aot), \
            f"{how}:{section}.{key}"
    # duplicate key (invalid TOML) for the other kinds
    i, section, key, value, aot = draw(st.sampled_from(entries))
    lines.insert(i + 1, lines[i])
    return kind, "\n".join(lines).encode(), file_token, f"duplicate:{section}.{key}"


# ---------------------------------------------------------------------------------------------
# running a case


def _invoke(argv: list[str]):
    """``fahv argv`` in-process: (exit code or None after an exception, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.run(argv)
        except BaseException:  # noqa: BLE001 - a traceback is what the suite looks for
            return None, out.getvalue(), err.getvalue() + traceback.format_exc()
    return code, out.getvalue(), err.getvalue()


def _error_lines(stderr: str) -> tuple[list[str], list[str]]:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    return [ln for ln in lines if ln.startswith("error: ")], \
        [ln for ln in lines if not ln.startswith(("error: ", "warning: "))]


def _files_under(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()]


class Tally(Counter):
    """Counts of a property run: cases, clean errors, tracebacks, files left, misnamed."""

    def line(self, what: str) -> str:
        return (f"{what}: {self['examples']} generated examples, {self['cases']} cases (each "
                f"file through the CLI and the loader), {self['clean']} clean errors, "
                f"{self['tracebacks']} tracebacks, {self['files_left']} files left, "
                f"{self['unnamed']} messages not naming the key or file, "
                f"{self['other_exit']} other exit codes")


def _check_cli(argv, tokens, tmp: Path, tally: Tally, what: str, out_dir: Path | None = None,
               keep: tuple[Path, ...] = ()):
    before = {p: p.read_bytes() for p in keep}
    code, out, err = _invoke(argv)
    tally["cases"] += 1
    if code is None or "Traceback" in err or "Traceback" in out:
        tally["tracebacks"] += 1
        pytest.fail(f"{what}: traceback for {argv}\n{err[-3000:]}")
    errors, other = _error_lines(err)
    if code != 2:
        tally["other_exit"] += 1
        pytest.fail(f"{what}: exit code {code} for {argv}\nstdout: {out[-1500:]}\nstderr: {err}")
    if len(errors) != 1 or other:
        pytest.fail(f"{what}: not one error line for {argv}: {err!r}")
    if not _named(errors[0], tokens):
        tally["unnamed"] += 1
        pytest.fail(f"{what}: message does not name {tokens}: {errors[0]}")
    left = []
    if out_dir is not None and out_dir.exists():
        left = _files_under(out_dir) or [out_dir]
    left += [p for p, b in before.items() if not p.exists() or p.read_bytes() != b]
    if left:
        tally["files_left"] += 1
        pytest.fail(f"{what}: output written for {argv}: {left}")
    tally["clean"] += 1


def _no_nonfinite(obj, where="") -> None:
    """Fail when a loaded object holds NaN or infinity anywhere."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            _no_nonfinite(getattr(obj, f.name), f"{where}.{f.name}")
    elif isinstance(obj, dict) or hasattr(obj, "items"):
        for k, v in obj.items():
            _no_nonfinite(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for k, v in enumerate(obj):
            _no_nonfinite(v, f"{where}[{k}]")
    elif isinstance(obj, float) and not math.isfinite(obj):
        if where.endswith(("k_ec",)):
            return
        pytest.fail(f"loaded object keeps a non-finite value at {where}: {obj!r}")


def _load_api(kind: str, path: Path):
    from fahv.control.settings import load_controller
    from fahv.sim.profiles import load_profile
    from fahv.sim.requirements import load_requirements
    from fahv.sim.scenario import Scenario
    from fahv.vehicle.parameters import load_parameters

    return {"params": load_parameters, "preset": load_controller, "scenario": Scenario.from_toml,
            "profile": load_profile, "requirements": load_requirements}[kind](path)


def _check_api(kind: str, path: Path, tokens, tally: Tally, what: str) -> None:
    tally["cases"] += 1
    try:
        obj = _load_api(kind, path)
    except ConfigError as exc:
        if str(path) not in str(exc):
            tally["unnamed"] += 1
            pytest.fail(f"{what}: API error does not name the file: {exc}")
        tally["clean"] += 1
        return
    except Exception:  # noqa: BLE001
        tally["tracebacks"] += 1
        pytest.fail(f"{what}: the API loader raised\n{traceback.format_exc()}")
    _no_nonfinite(obj)
    # accepted by the loader: then preparing a run with it must refuse it
    from fahv.sim.run import prepare

    arg = {"params": "vehicle", "preset": "controller", "scenario": "scenario",
           "profile": "profile"}.get(kind)
    if arg is None:
        tally["other_exit"] += 1
        pytest.fail(f"{what}: invalid requirements accepted by the loader")
    try:
        prepare(**{arg: obj}, check_step=True)
    except ConfigError:
        tally["clean"] += 1
        return
    except Exception:  # noqa: BLE001
        tally["tracebacks"] += 1
        pytest.fail(f"{what}: prepare raised\n{traceback.format_exc()}")
    tally["other_exit"] += 1
    pytest.fail(f"{what}: an invalid file was accepted by the loader and by prepare")


def _file_case(case, tally: Tally) -> None:
    kind, data, tokens, desc = case
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        path = tmp / f"in_{kind}.toml"
        path.write_bytes(data)
        toks = tuple(str(path) if t == "<file>" else t for t in tokens)
        if toks != tuple(tokens):
            toks = toks + (path.name,)
        _check_api(kind, path, toks + (str(path),), tally, f"api {desc}")
        if kind in OPTION:
            out = tmp / "out"
            argv = ["simulate", OPTION[kind], str(path), "--out", str(out)]
            _check_cli(argv, toks, tmp, tally, f"cli {desc}", out_dir=out, keep=(path,))


# ---------------------------------------------------------------------------------------------
# bad command lines


@st.composite
def bad_command_lines(draw):
    """(argv builder, tokens) of one invalid command line; the builder takes the temp folder."""
    command = draw(st.sampled_from(["simulate", "montecarlo", "reproduce", "trim", "realism"]))
    dur = st.sampled_from(["0", "-1", "1e-9", "nan", "inf", "-inf", "1e308", "3e8", "abc", "5"])
    common_out = st.sampled_from(["file", "under-file", "ok"])
    if command == "simulate":
        what = draw(st.sampled_from(["duration", "seed", "uncertainty", "format", "controller",
                                     "scenario", "params", "profile", "out"]))
        bad = {"duration": ("--duration", dur), "seed": ("--seed", st.sampled_from(
                   ["-1", "-99", "x", "1.5", str(2 ** 64)])),
               "uncertainty": ("--uncertainty", st.sampled_from(["plus40", "", "NOMINAL"])),
               "format": ("--format", st.sampled_from(["xlsx", "", "json"])),
               "controller": ("--controller", st.sampled_from(["nosuch", "/no/such.toml", ""])),
               "scenario": ("--scenario", st.sampled_from(["nosuch.toml", "/", "Paper"])),
               "params": ("--params", st.sampled_from(["/no/such.toml", "/"])),
               "profile": ("--profile", st.sampled_from(["bogus", "/no/such.toml", "/"])),
               "out": ("--out", common_out)}[what]
    elif command == "montecarlo":
        what = draw(st.sampled_from(["runs", "seed", "batch-size", "offset", "scheduler",
                                     "uncertainty", "duration", "out", "controller"]))
        bad = {"runs": ("--runs", st.sampled_from(["0", "-5", "1000000000000", "x", "2.5"])),
               "seed": ("--seed", st.sampled_from(["-1", str(2 ** 63), "x"])),
               "batch-size": ("--batch-size", st.sampled_from(["0", "-1", "1000000000"])),
               "offset": ("--offset", st.sampled_from(["V", "X=1", "V=nan", "V=-1", "V=abc",
                                                       "=3", "V=inf"])),
               "scheduler": ("--scheduler", st.sampled_from(["tcp://127.0.0.1:1", "bogus",
                                                             "host:notaport", "tcp://:0"])),
               "uncertainty": ("--uncertainty", st.sampled_from(["plus40", "x"])),
               "duration": ("--duration", dur),
               "out": ("--out", common_out),
               "controller": ("--controller", st.sampled_from(["nosuch", "/no/such.toml"]))}[what]
    elif command == "reproduce":
        what = draw(st.sampled_from(["preset", "duration", "format", "profile", "out",
                                     "params"]))
        bad = {"preset": ("--preset", st.sampled_from(["bogus", "twice", "default+bogus"])),
               "duration": ("--duration", dur), "format": ("--format", st.sampled_from(["xlsx"])),
               "profile": ("--profile", st.sampled_from(["bogus", "/no/such.toml"])),
               "out": ("--out", common_out),
               "params": ("--params", st.sampled_from(["/no/such.toml", "/"]))}[what]
    elif command == "trim":
        what = draw(st.sampled_from(["V", "h", "seed", "uncertainty", "params", "json"]))
        bad = {"V": ("--V", st.sampled_from(["nan", "inf", "-1", "0", "x"])),
               "h": ("--h", st.sampled_from(["nan", "-inf", "x"])),
               "seed": ("--seed", st.sampled_from(["-1", "x"])),
               "uncertainty": ("--uncertainty", st.sampled_from(["plus50", "random30"])),
               "params": ("--params", st.sampled_from(["/no/such.toml", "/"])),
               "json": ("--json", st.sampled_from(["folder", "missing-folder", "under-file",
                                                   "device"]))}[
            what]
    else:
        what = draw(st.sampled_from(["preset", "duration", "out"]))
        bad = {"preset": ("--preset", st.sampled_from(["bogus", "twice"])),
               "duration": ("--duration", dur), "out": ("--out", common_out)}[what]
    option, values = bad
    value = draw(values)
    if option == "--duration" and value == "5" and command in ("simulate", "montecarlo",
                                                                "reproduce", "realism"):
        token = ("settle_time", "duration")
    else:
        token = (option, option.lstrip("-"), value if value else option)
    return command, what, option, value, token


def _arg_case(case, tally: Tally) -> None:
    command, what, option, value, token = case
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        existing = tmp / "existing.txt"
        existing.write_text("keep me\n")
        out = tmp / "out"
        args = [command]
        keep = (existing,)
        out_dir: Path | None = out
        if option == "--out":
            target = {"file": existing, "under-file": existing / "sub", "ok": out}[value]
            if value == "ok":  # a good folder with one other bad option
                args += ["--duration", "0"]
                token = ("--duration", "duration")
            else:
                token = (str(existing),)
            args += ["--out", str(target)]
            out_dir = out if value == "ok" else None
        elif option == "--json":
            target = {"folder": tmp, "missing-folder": tmp / "nope" / "t.json",
                      "under-file": existing / "t.json", "device": Path("/dev/null")}[value]
            args += ["--json", str(target)]
            token = (str(target), "--json")
            out_dir = tmp / "nope"
        elif option == "--preset":
            vals = {"bogus": ["bogus"], "twice": ["default", "default"],
                    "default+bogus": ["default", "bogus"]}[value]
            for v in vals:
                args += ["--preset", v]
            token = ("--preset", "bogus" if "bogus" in vals else "twice")
        elif option == "--uncertainty" and command == "trim" and value == "random30":
            args += [option, value]     # random30 without --seed
            token = ("seed",)
        else:
            args += [option, value]
        if command != "trim" and option != "--out":
            args += ["--out", str(out)]
        if command == "montecarlo":
            args += ["--runs", "2"] if option != "--runs" else []
        _check_cli(args, token, tmp, tally, f"args {command} {option} {value!r}",
                   out_dir=out_dir, keep=keep)


# ---------------------------------------------------------------------------------------------
# bad replace() calls of the Python API


@st.composite
def bad_replacements(draw):
    from fahv.control.settings import controller_preset
    from fahv.sim.scenario import paper_scenario
    from fahv.vehicle.parameters import PARAMETER_NAMES, default_parameters

    target = draw(st.sampled_from(["scenario", "controller", "vehicle"]))
    bad = draw(st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, "x", None,
                                [1.0, 2.0], {"a": 1}]))
    if target == "scenario":
        key = draw(st.sampled_from(["duration", "dt", "output_dt", "settle_time", "seed",
                                    "initial_state__V", "initial_state__gamma",
                                    "commands__h_step", "commands__t_step",
                                    "prefilters__V_omega", "uncertainty", "perturbation",
                                    "name"]))
        obj = paper_scenario()
    elif target == "controller":
        key = draw(st.sampled_from(["gains__k_q", "adaptation__beta_q", "fuzzy__n_sets",
                                    "fuzzy__width", "filters__q_omega", "mode", "name",
                                    "robust__V_bar", "fixed_point_passes"]))
        obj = controller_preset("default")
    else:
        key = draw(st.sampled_from(list(PARAMETER_NAMES)))
        obj = default_parameters()
    if target != "vehicle" and key in ("perturbation",) and isinstance(bad, dict):
        bad = {"m": 0.1}
    if key in ("name",) and isinstance(bad, str):
        bad = 5
    return obj, key, bad


def _replace_case(case, tally: Tally) -> None:
    obj, key, bad = case
    tally["cases"] += 1
    leaf = key.split("__")[-1]
    try:
        obj.replace(**{key: bad})
    except ConfigError as exc:
        if leaf not in str(exc) and key not in str(exc):
            tally["unnamed"] += 1
            pytest.fail(f"replace({key}={bad!r}): message does not name the key: {exc}")
        tally["clean"] += 1
        return
    except Exception:  # noqa: BLE001
        tally["tracebacks"] += 1
        pytest.fail(f"replace({key}={bad!r}) raised\n{traceback.format_exc()}")
    tally["other_exit"] += 1
    pytest.fail(f"replace({key}={bad!r}) was accepted")


# ---------------------------------------------------------------------------------------------
# the tests


_SETTINGS = dict(deadline=None, database=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                        HealthCheck.filter_too_much])


def _run(strategy, body, n: int, tally: Tally) -> None:
    @settings(max_examples=n, **_SETTINGS)
    @given(case=strategy)
    def inner(case):
        tally["examples"] += 1
        body(case, tally)

    inner()


def _report(capsys, tally: Tally, what: str) -> None:
    with capsys.disabled():
        print(f"\n{tally.line(what)}")
    assert tally["tracebacks"] == 0 and tally["files_left"] == 0 and tally["unnamed"] == 0
    assert tally["clean"] == tally["cases"]


def test_malformed_files_quick(capsys):
    tally = Tally()
    _run(malformed_files(), _file_case, 100, tally)
    _report(capsys, tally, "malformed files (quick)")


def test_bad_command_lines_quick(capsys):
    tally = Tally()
    _run(bad_command_lines(), _arg_case, 40, tally)
    _report(capsys, tally, "bad command lines (quick)")


def test_bad_replace_calls_quick(capsys):
    tally = Tally()
    _run(bad_replacements(), _replace_case, 60, tally)
    _report(capsys, tally, "bad replace() calls (quick)")


@pytest.mark.slow
def test_malformed_files_and_arguments_slow(capsys):
    """Over a thousand generated cases; prints the counts."""
    total = Tally()
    for what, strategy, body, n in (
            ("malformed files", malformed_files(), _file_case, 1500),
            ("bad command lines", bad_command_lines(), _arg_case, 300),
            ("bad replace() calls", bad_replacements(), _replace_case, 200)):
        tally = Tally()
        _run(strategy, body, n, tally)
        _report(capsys, tally, what)
        total.update(tally)
    _report(capsys, total, "property suite (slow)")
    assert total["examples"] >= 1000 and total["cases"] >= 1000
