"""Simulation results: labelled time histories, the run measures, and export.

Files are written to a temporary name in the target folder and renamed into place, so an
interrupted save never leaves a truncated file that looks complete; the files of one save are
renamed together after every one of them is written (:class:`FileGroup`), so a full disk leaves
none of them rather than a table without its summary. Saved files get the permissions of the
process's umask (0644 normally), as files created with ``open`` would. Result folders are
locked while a study writes them (:func:`folder_lock`), cleared of the previous study's files
(:func:`remove_stale`) and of leftover temporaries (:func:`sweep_partial`), and described by a
manifest written last (:func:`write_manifest`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import json
import math
import os
import re
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from fahv.config import ConfigError, to_mapping
from fahv.sim import loop as lp
from fahv.vehicle.eom import STATE_NAMES

__all__ = ["SimulationResult", "atomic_write", "atomic_write_via", "jsonable", "check_formats",
           "md_escape", "md_code", "FileGroup", "folder_lock", "sweep_partial", "remove_stale",
           "write_manifest", "read_manifest", "check_output_folder", "file_mode",
           "STATUS_TEXT", "metrics_from_raw", "MANIFEST", "LOCK_FILE", "SIGNAL_UNITS",
           "signal_unit", "metric_unit", "environment_versions", "vehicle_values_sha256",
           "MAT_STRUCT"]

STATUS_TEXT = {lp.STATUS_OK: "completed", lp.STATUS_NONFINITE: "non-finite",
               lp.STATUS_ENVELOPE: "left envelope"}
RAD2DEG = 180.0 / math.pi
#: The manifest of a result folder (written last).
MANIFEST = "manifest.json"
#: The lock file of a result folder (held while a study or reproduction writes it).
LOCK_FILE = ".fahv.lock"
_PART = ".part"
#: The name of the struct a ``.mat`` file holds (``S = load("run.mat"); S.fahv_run.t``); not
#: ``run``, which is a MATLAB function like ``alpha`` and ``gamma``.
MAT_STRUCT = "fahv_run"

#: Units of the signals whose names are fixed: plant states, actuator and reference states, the
#: paper controller's states and the loop's diagnostics. ``1`` is dimensionless (flags, the fuel
#: equivalence ratio, weight norms); ``modal`` is a generalized bending coordinate. Other names
#: (a controller's own diagnostics) are resolved by :func:`signal_unit` from their pattern.
SIGNAL_UNITS: dict[str, str] = {
    "t": "s",
    # plant states
    "V": "ft/s", "h": "ft", "gamma": "rad", "alpha": "rad", "q": "rad/s",
    "eta1": "modal", "eta1dot": "modal/s", "eta2": "modal", "eta2dot": "modal/s",
    "eta3": "modal", "eta3dot": "modal/s",
    # actuator states
    "delta_e_act": "rad", "delta_e_rate_act": "rad/s", "phi_act": "1",
    # reference states
    "V_d": "ft/s", "Vdot_d": "ft/s^2", "h_d": "ft", "hdot_d": "ft/s",
    # the paper controller's states
    "h_f": "ft", "hdot_f": "ft/s", "gamma_hat": "rad", "alpha_hat": "rad",
    "gamma_c": "rad", "gammadot_c": "rad/s", "alpha_c": "rad", "alphadot_c": "rad/s",
    "q_c": "rad/s", "qdot_c": "rad/s^2",
    # loop diagnostics
    "e_V": "ft/s", "e_h": "ft", "y_V": "ft/s", "y_h": "ft", "y_q": "rad/s", "y_hdot": "ft/s",
    "phi_cmd": "1", "delta_e_cmd": "rad", "phi": "1", "delta_e": "rad", "delta_c": "rad",
    "sat_phi": "1", "sat_delta_e": "1", "rate_limit_delta_e": "1", "w_gust": "ft/s",
    "alpha_error": "rad", "gamma_error": "rad",
    # control gains of (12)-(16): g_V multiplies phi, g_gamma alpha, g_q delta_e
    "g_V": "ft/s^2", "g_gamma": "1/s", "g_q": "1/s^2",
}
_DERIVATIVE = {"ft": "ft/s", "ft/s": "ft/s^2", "rad": "rad/s", "rad/s": "rad/s^2", "1": "1/s",
               "modal": "modal/s"}
_FLAG_PREFIXES = ("sat_", "rate_limit_")
_WEIGHT = re.compile(r"theta_(\w+?)\[(\d+)\]")
_AFFIXES = ("e_", "y_", "_d", "_c", "_hat", "_f", "_g", "_error", "_est", "_cmd", "_act", "_qs",
            "_ref", "_0", "_fb")


def signal_unit(name: str) -> str:
    """The unit of a signal, from :data:`SIGNAL_UNITS` or the pattern of its name.

    Patterns: ``sat_*`` and ``rate_limit_*`` flags and ``theta_norm_*`` weight norms are ``1``;
    an adaptive weight ``theta_X[i]`` has the unit of the derivative of ``X`` (like ``fuzzy_X``);
    ``F_hat_X`` and ``fuzzy_X`` (estimates of the unknown part of ``Xdot``) have the unit of the
    derivative of ``X``; ``Xdot`` that of the derivative of ``X``; ``e_X``, ``y_X``, ``X_d``,
    ``X_c``, ``X_hat``, ``X_f``, ``X_g``, ``X_error``, ``X_est``, ``X_cmd``, ``X_act``, ``X_qs``,
    ``X_ref``, ``X_0``, ``X_fb`` the unit of ``X``.

    Parameters
    ----------
    name : str
        The signal (a column of :class:`SimulationResult`).

    Returns
    -------
    str
        The unit, or ``""`` when the name matches no known signal or pattern.
    """
    if name in SIGNAL_UNITS:
        return SIGNAL_UNITS[name]
    if name.startswith(_FLAG_PREFIXES) or name.startswith("theta_norm_"):
        return "1"
    w = _WEIGHT.fullmatch(name)
    if w:     # fuzzy_X = theta_X^T xi with dimensionless basis functions xi
        return _DERIVATIVE.get(signal_unit(w.group(1)), "")
    for prefix in ("F_hat_", "fuzzy_"):
        if name.startswith(prefix):
            return _DERIVATIVE.get(signal_unit(name[len(prefix):]), "")
    for affix in _AFFIXES:
        if affix.startswith("_") and name.endswith(affix) and len(name) > len(affix):
            unit = signal_unit(name[:-len(affix)])
        elif affix.endswith("_") and name.startswith(affix) and len(name) > len(affix):
            unit = signal_unit(name[len(affix):])
        else:
            continue
        if unit:
            return unit
    if name.endswith("dot") and len(name) > 3:
        return _DERIVATIVE.get(signal_unit(name[:-3]), "")
    return ""


_METRIC_UNITS = {"status": "", "in_envelope": "1", "completed": "1", "simulated_time": "s",
                 "wall_time": "s", "max_abs_eta": "modal", "rms_q_hp_final_deg": "deg/s",
                 "rms_delta_e_rate_final_deg": "deg/s", "max_abs_delta_e_rate": "rad/s",
                 "max_abs_delta_e_rate_deg": "deg/s"}


def metric_unit(name: str) -> str:
    """The unit of a run measure (:func:`metrics_from_raw`).

    ``time_*`` are s; ``*_deg`` the degree version of the radian measure; the others have the unit
    of the signal they measure (``max_abs_e_h_settled``: ft, ``q_min``: rad/s, ``phi_max``: 1).

    Parameters
    ----------
    name : str
        The measure.

    Returns
    -------
    str
        The unit (``""`` for ``status`` and unknown names).
    """
    if name in _METRIC_UNITS:
        return _METRIC_UNITS[name]
    if name.startswith("time_"):
        return "s"
    if name.endswith("_deg"):
        return metric_unit(name[:-4]).replace("rad", "deg")
    base = name
    for prefix in ("max_abs_", "rms_", "final_"):
        if base.startswith(prefix):
            base = base[len(prefix):]
            break
    for suffix in ("_settled", "_final", "_min", "_max"):
        if base.endswith(suffix):
            base = base[:-len(suffix)]
    return signal_unit(base)


def environment_versions() -> dict[str, str]:
    """Versions of fahv, numpy, numba, scipy, Python and the platform (for ``run.json``)."""
    import platform
    import sys

    import numba
    import scipy

    from fahv import __version__

    return {"fahv": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "scipy": scipy.__version__, "python": sys.version.split()[0],
            "platform": platform.platform()}


def vehicle_values_sha256(values: dict) -> str:
    """SHA-256 of a vehicle's parameter values (keys sorted, floats as exact ``repr``).

    Two runs share the hash exactly when every coefficient is the same number, whatever file,
    formatting or comments they came from.

    Parameters
    ----------
    values : dict
        ``VehicleParameters.as_dict()`` (name -> number or list of numbers).

    Returns
    -------
    str
        The hex digest.
    """
    text = json.dumps(jsonable(values), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _umask() -> int:
    """The process's umask (read from /proc where possible: setting it is not thread-safe)."""
    try:
        with open("/proc/self/status", "rb") as fh:
            for line in fh:
                if line.startswith(b"Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # pragma: no cover - without /proc
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Permission bits of a new file: ``0o666`` less the umask (0644 with the usual 022)."""
    return 0o666 & ~_umask()


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - a folder that cannot be opened
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems without directory fsync
        pass
    finally:
        os.close(fd)


def _fsync_file(path: str | Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _named(exc: OSError, path: Path) -> OSError:
    """The error with the final file's name when the writer did not give one (pyarrow, savefig)."""
    if exc.filename:
        return exc
    err = OSError(exc.errno, exc.strerror or " ".join(str(exc).split()), str(path))
    err.__cause__ = exc
    return err


def _temp_beside(path: Path, suffix: str = "") -> str:
    if os.path.lexists(path) and not path.is_file():
        # a folder, device or pipe under the target name would be replaced by the rename
        raise OSError(errno.EEXIST, "exists and is not a regular file", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=_PART + suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, file_mode())
    return tmp


@contextlib.contextmanager
def _removed_on_error(tmp: str, path: Path):
    """Remove the temporary file ``tmp`` if the block fails; an OSError names ``path``."""
    try:
        yield
    except OSError as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise _named(exc, path) from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb"):
    """Open a temporary file beside ``path`` and rename it to ``path`` only on success.

    Parameters
    ----------
    path : str or Path
        The final file.
    mode : str
        ``open`` mode (``"w"`` or ``"wb"``).
    """
    path = Path(path)
    tmp = _temp_beside(path)
    with _removed_on_error(tmp, path):
        with open(tmp, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)


def atomic_write_via(path: str | Path, writer: Callable[[str], Any]) -> None:
    """Call ``writer(tmp_path)`` for a library that writes by file name, then rename into place.

    Parameters
    ----------
    path : str or Path
        The final file.
    writer : callable
        Writes the file at the path it is given.
    """
    path = Path(path)
    tmp = _temp_beside(path, path.suffix)
    with _removed_on_error(tmp, path):
        writer(tmp)
        os.chmod(tmp, file_mode())
        _fsync_file(tmp)
        os.replace(tmp, path)
        _fsync_dir(path.parent)


class FileGroup:
    """Several files written as one: each to a temporary name, all renamed into place at the end.

    Use as a context manager; :meth:`commit` renames the files in the order they were written
    (write the summary or manifest last). Leaving the block without committing, or with an
    exception, deletes the temporaries.

    Parameters
    ----------
    folder : str or Path
        Where the files go (created if needed).
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self._pending: list[tuple[str, Path]] = []

    def __enter__(self) -> "FileGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.discard()

    def write_via(self, name: str, writer: Callable[[str], Any]) -> Path:
        """Write the file ``name`` with ``writer(tmp_path)``; returns its final path."""
        final = self.folder / name
        tmp = _temp_beside(final, final.suffix)
        self._pending.append((tmp, final))
        try:
            writer(tmp)
            os.chmod(tmp, file_mode())
            _fsync_file(tmp)
        except OSError as exc:
            raise _named(exc, final) from None
        return final

    def write_text(self, name: str, text: str) -> Path:
        """Write the text file ``name``; returns its final path."""
        def write(tmp):
            with open(tmp, "w") as fh:
                fh.write(text)
        return self.write_via(name, write)

    def commit(self) -> list[Path]:
        """Rename every file into place (in order); returns the final paths."""
        done = []
        for tmp, final in self._pending:
            os.replace(tmp, final)
            done.append(final)
        self._pending = []
        if done:
            _fsync_dir(self.folder)
        return done

    def discard(self) -> None:
        """Delete the temporaries not yet committed."""
        for tmp, _ in self._pending:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        self._pending = []


def sweep_partial(folder: str | Path, *, recursive: bool = True) -> list[Path]:
    """Delete the temporaries (``.<name>.<random>.part*``) an interrupted write left in a folder.

    Call it only on a folder no other process is writing (under :func:`folder_lock`).

    Parameters
    ----------
    folder : str or Path
        The folder.
    recursive : bool
        Also its sub-folders.

    Returns
    -------
    list of Path
        The files deleted.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    pattern = f"**/.*{_PART}*" if recursive else f".*{_PART}*"
    gone = []
    for p in folder.glob(pattern):
        if p.is_file() and not p.is_symlink():
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                gone.append(p)
    return gone


_HELD: dict[str, list] = {}
_HELD_LOCK = threading.Lock()


@contextlib.contextmanager
def folder_lock(folder: str | Path, what: str = "fahv"):
    """Hold the lock of a result folder: refuse a second process writing the same folder.

    The lock is an advisory ``flock`` on ``<folder>/.fahv.lock`` (released by the system when
    the process ends, also when it is killed). It is re-entrant within one process.

    Parameters
    ----------
    folder : str or Path
        The result folder (created if needed).
    what : str
        What holds the lock, written into the lock file and shown to a refused process.

    Raises
    ------
    ConfigError
        When another process holds the folder.
    """
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    key = os.path.realpath(folder)
    with _HELD_LOCK:
        held = _HELD.get(key)
        if held is not None:
            held[1] += 1
    if held is None:
        fd = os.open(folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            try:
                holder = os.pread(fd, 200, 0).decode(errors="replace").strip()
            except OSError:  # pragma: no cover
                holder = ""
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise ConfigError(f"{folder} is in use by another fahv process"
                                  f"{' (' + holder + ')' if holder else ''}; wait for it to "
                                  "finish or use another output folder") from None
            raise
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{what}, pid {os.getpid()}, since {time.strftime('%Y-%m-%d %H:%M:%S')}"
                  .encode(), 0)
        with _HELD_LOCK:
            _HELD[key] = [fd, 1]
    try:
        yield folder
    finally:
        with _HELD_LOCK:
            entry = _HELD[key]
            entry[1] -= 1
            if entry[1] == 0:
                del _HELD[key]
                fcntl.flock(entry[0], fcntl.LOCK_UN)
                os.close(entry[0])


def check_output_folder(folder: str | Path, *, what: str = "output folder") -> Path:
    """Make sure results can be written into ``folder`` before any compute.

    Creates the folder if needed and writes, syncs and deletes a small probe file; a folder that
    had to be created is removed again when the probe fails.

    Parameters
    ----------
    folder : str or Path
        The folder.
    what : str
        Its name in messages (e.g. ``"--out"``).

    Raises
    ------
    ConfigError
        When the path is a file, the folder cannot be created, or it is not writable (read-only,
        full, no permission); the message names the folder and the reason.
    """
    folder = Path(folder)
    try:
        if folder.exists() and not folder.is_dir():
            raise ConfigError(f"{what} {folder} exists and is not a folder")
        missing = []
        p = folder
        while not p.exists():
            missing.append(p)
            if p.parent == p:
                break
            p = p.parent
        if p.exists() and not p.is_dir():
            raise ConfigError(f"{what} {folder}: {p} is a file, not a folder")
        folder.mkdir(parents=True, exist_ok=True)
    except ConfigError:
        raise
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot create the {what} {folder}: "
                          f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".fahv-probe.", suffix=_PART, dir=folder)
        try:
            os.write(fd, b"\0" * 4096)
            os.fsync(fd)
        finally:
            os.close(fd)
            # the lock holder of a shared folder may sweep the probe as a stale temporary
            with contextlib.suppress(FileNotFoundError):
                os.unlink(probe)
    except OSError as exc:
        for m in missing:
            with contextlib.suppress(OSError):
                m.rmdir()
        raise ConfigError(f"cannot write into the {what} {folder}: "
                          f"{exc.strerror or exc}") from None
    return folder


def _inside(folder: Path, rel: str) -> Path | None:
    """``folder / rel`` when it stays inside ``folder`` (a manifest entry), else None."""
    if not isinstance(rel, str) or not rel or os.path.isabs(rel):
        return None
    p = (folder / rel)
    try:
        p.resolve().relative_to(folder.resolve())
    except (ValueError, OSError):
        return None
    return p


def read_manifest(folder: str | Path) -> dict | None:
    """The manifest of a result folder, or None when there is none or it is unreadable."""
    p = Path(folder) / MANIFEST
    try:
        data = json.loads(p.read_bytes())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def remove_stale(folder: str | Path, patterns: Sequence[str] = (), *,
                 owner: str | None = None, keep: Sequence[str] = ()) -> list[Path]:
    """Delete the files of a previous study or reproduction in a folder.

    Removes the files the old manifest lists (only inside the folder), the manifest itself, and
    the files matching ``patterns`` (the names the study writes, e.g. ``"fig3*.png"``); other
    files are left alone. Call it under :func:`folder_lock`.

    Parameters
    ----------
    folder : str or Path
        The result folder.
    patterns : sequence of str
        Glob patterns relative to the folder.
    owner : str, optional
        The command about to write the folder (e.g. ``"fahv reproduce"``): a folder whose
        manifest says another command wrote it is refused, not cleared.
    keep : sequence of str
        Paths (relative, or folder prefixes ending in ``/``) that are never removed (a study's
        finished batches and its ``study.json``).

    Returns
    -------
    list of Path
        The files deleted.

    Raises
    ------
    ConfigError
        When the folder holds the results of another command.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    targets: list[Path] = []
    man = read_manifest(folder)
    if man is not None and owner is not None and man.get("written_by") not in (None, owner):
        raise ConfigError(f"{folder} holds the results of '{man.get('written_by')}' "
                          f"({MANIFEST}); use another output folder for '{owner}'")
    if man is not None and isinstance(man.get("files"), list):
        for entry in man["files"]:
            rel = entry.get("path") if isinstance(entry, dict) else None
            p = _inside(folder, rel)
            if p is not None and not any(rel == k or (k.endswith("/") and rel.startswith(k))
                                         for k in keep):
                targets.append(p)
    targets.append(folder / MANIFEST)
    for pat in patterns:
        targets.extend(folder.glob(pat))
    gone = []
    for p in targets:
        if p.is_file() or p.is_symlink():
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                gone.append(p)
    return gone


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_manifest(folder: str | Path, files: Iterable[str | Path], **info: Any) -> Path:
    """Write ``manifest.json`` (last): every file of the folder's result with size and SHA-256.

    Parameters
    ----------
    folder : str or Path
        The result folder.
    files : iterable of path
        The files written (inside the folder).
    **info
        Further entries (what wrote the folder, study hash, ...).

    Returns
    -------
    Path
        The manifest.
    """
    from fahv import __version__

    folder = Path(folder)
    entries = []
    seen = set()
    for f in files:
        p = Path(f)
        try:
            rel = p.resolve().relative_to(folder.resolve()).as_posix()
        except ValueError:
            continue
        if rel in seen or rel == MANIFEST:
            continue
        seen.add(rel)
        entries.append({"path": rel, "bytes": p.stat().st_size, "sha256": _sha256(p)})
    data = {"fahv_version": __version__, "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            **jsonable(info), "files": entries}
    p = folder / MANIFEST
    with atomic_write(p, "w") as fh:
        json.dump(data, fh, indent=2)
    return p


def metrics_from_raw(m: np.ndarray, dt: float, final_diag: np.ndarray | None,
                     status: int, wall_time: float | None = None) -> dict[str, float | bool | str]:
    """The run measures from the accumulator array of the compiled loop.

    Internal units (ft, ft/s, rad, rad/s), plus the derived measures the requirements use:
    ``*_deg`` angles in degrees, ``time_at_limit_settled`` (s), ``max_abs_eta``,
    ``rms_q_hp_final_deg`` (deg/s, the oscillation measure), ``rms_delta_e_rate_final_deg``
    (deg/s) and ``completed`` (1 or 0).
    """
    idx = {n: i for i, n in enumerate(lp.METRIC_NAMES)}
    n_all = max(m[idx["n_steps"]], 1.0)
    n_set = m[idx["n_steps_settled"]]
    n_fin = m[idx["n_steps_final"]]
    out: dict[str, Any] = {}
    for name in lp.METRIC_NAMES:
        if name.startswith("sum_sq") or name.startswith("n_steps"):
            continue
        out[name] = float(m[idx[name]])
    out["rms_e_V"] = math.sqrt(m[idx["sum_sq_e_V"]] / n_all)
    out["rms_e_h"] = math.sqrt(m[idx["sum_sq_e_h"]] / n_all)
    out["rms_e_V_settled"] = math.sqrt(m[idx["sum_sq_e_V_settled"]] / n_set) if n_set else math.nan
    out["rms_e_h_settled"] = math.sqrt(m[idx["sum_sq_e_h_settled"]] / n_set) if n_set else math.nan
    if n_set == 0:
        for name in list(out):
            if name.endswith("_settled") and not name.startswith("time_"):
                out[name] = math.nan
    fin = (lambda k: math.sqrt(m[idx[k]] / n_fin) * RAD2DEG) if n_fin else (lambda k: math.nan)
    out["rms_q_hp_final_deg"] = fin("sum_sq_q_hp_final")
    out["rms_delta_e_rate_final_deg"] = fin("sum_sq_delta_e_rate_final")
    out["max_abs_delta_e_rate_deg"] = out["max_abs_delta_e_rate"] * RAD2DEG
    out["max_abs_alpha_error_settled_deg"] = out["max_abs_alpha_error_settled"] * RAD2DEG
    out["max_abs_gamma_error_settled_deg"] = out["max_abs_gamma_error_settled"] * RAD2DEG
    out["time_at_limit_settled"] = out["time_sat_phi_settled"] + out["time_sat_delta_e_settled"]
    out["max_abs_eta"] = max(abs(out[f"eta{i}_{b}"]) for i in (1, 2, 3) for b in ("min", "max"))
    out["simulated_time"] = float(m[idx["n_steps"]] * dt)
    if final_diag is not None and final_diag.size:
        out["final_e_V"] = float(final_diag[lp.D_E_V])
        out["final_e_h"] = float(final_diag[lp.D_E_H])
    out["in_envelope"] = bool(status == lp.STATUS_OK)
    out["completed"] = 1.0 if status == lp.STATUS_OK else 0.0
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
    states : ndarray (n, k)
        Plant, actuator, reference and controller states, columns ``state_columns``.
    diagnostics : ndarray (n, m)
        The loop's diagnostics (truth tracking errors, measurements, commands, applied inputs,
        limits, gust, observer errors) then the controller's, columns ``diag_columns``.
    metrics : dict
        The run measures (:func:`metrics_from_raw`).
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
    state_columns: tuple = ()
    diag_columns: tuple = ()

    @classmethod
    def from_arrays(cls, *, t, states, diagnostics, metrics_raw, status, steps_done, message,
                    final_state, wall_time, run, last_state=None) -> "SimulationResult":
        """Wrap the outputs of the compiled loop (``last_state``: ``(t, x)`` of the last plant
        state inside the envelope, reported in the message of a stopped run)."""
        final_diag = diagnostics[-1] if len(diagnostics) else None
        metrics = metrics_from_raw(metrics_raw, run.scenario.dt, final_diag, status, wall_time)
        for name, key in (("alpha_hat", "alpha"), ("gamma_hat", "gamma")):
            if name not in run.controller.estimates:   # no estimate: no estimation error
                for m in [k for k in metrics if k.startswith(f"max_abs_{key}_error")]:
                    metrics[m] = math.nan
        config = run_config(run)
        if message and last_state is not None:
            t_last, x_last = last_state
            message = (f"{message}; last state inside the envelope (t = {t_last:.3f} s): "
                       + ", ".join(f"{k} = {float(v):.6g}" for k, v in zip(STATE_NAMES, x_last)))
        elif message:
            message += "; no state inside the envelope (stopped at the initial state)"
        return cls(t=t, states=states, diagnostics=diagnostics, metrics=metrics,
                   status=STATUS_TEXT[int(status)], message=message,
                   final_state=final_state.copy(), config=config, wall_time=wall_time,
                   state_columns=tuple(run.state_columns), diag_columns=tuple(run.diag_columns))

    # -- access ---------------------------------------------------------------------------
    @property
    def columns(self) -> tuple[str, ...]:
        """Names of every stored signal (states, then diagnostics)."""
        return self.state_columns + self.diag_columns

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name in self.state_columns:
            return self.states[:, self.state_columns.index(name)]
        if name in self.diag_columns:
            return self.diagnostics[:, self.diag_columns.index(name)]
        raise KeyError(f"unknown signal {name!r}; available: t, {', '.join(self.columns)}")

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def units(self) -> dict[str, str]:
        """The unit of ``t`` and of every signal (:func:`signal_unit`; ``""`` when unknown)."""
        return {name: signal_unit(name) for name in ("t", *self.columns)}

    def weights(self) -> dict[str, np.ndarray]:
        """The recorded adaptive weights as one labelled 2-D array per group.

        Present when the run was made with ``record_weights=True`` (``fahv simulate
        --weights``): signals ``theta_<group>[i]``.

        Returns
        -------
        dict
            Group name (``"V"``, ``"gamma"``, ``"alpha"``, ``"q"`` for the paper's controller)
            -> array (n samples, M weights), column ``i`` the signal ``theta_<group>[i]``; empty
            when no weights were recorded.
        """
        return {g: self.states[:, idx] for g, idx in _weight_groups(self.state_columns).items()}

    def __repr__(self) -> str:
        ctrl = self.config.get("controller", {}).get("name", "?")
        prof = self.config.get("profile", {}).get("name", "?")
        dur = float(self.t[-1] - self.t[0]) if len(self.t) else 0.0
        return (f"<SimulationResult {self.status}: {dur:g} s, {len(self.t)} samples, "
                f"{len(self.columns)} signals, controller {ctrl!r}, profile {prof!r}>")

    def _repr_html_(self) -> str:
        import html

        keys = ("max_abs_e_V_settled", "max_abs_e_h_settled", "rms_e_V", "rms_e_h")
        rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{self.metrics[k]:.6g}</td></tr>"
                       for k in keys if isinstance(self.metrics.get(k), float))
        msg = f"<br>{html.escape(self.message)}" if self.message else ""
        return (f"<div><b>{html.escape(repr(self))}</b>{msg}"
                f"<table><tr><th>measure</th><th>value</th></tr>{rows}</table></div>")

    def to_dataframe(self):
        """Time histories as a pandas DataFrame indexed by time ``t`` (s), one column a signal."""
        import pandas as pd

        data = np.hstack([self.states, self.diagnostics])
        return pd.DataFrame(data, columns=list(self.columns),
                            index=pd.Index(self.t, name="t"))

    def plot(self, signals: Sequence[str] = ("V", "h", "alpha", "delta_e"), *, ax=None):
        """Plot signals against time, one axis per signal, each labelled with its unit.

        Parameters
        ----------
        signals : sequence of str
            Signal names (:attr:`columns`).
        ax : sequence of matplotlib Axes, optional
            One axis per signal to draw into; a new figure when omitted.

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        import matplotlib.pyplot as plt

        signals = [signals] if isinstance(signals, str) else list(signals)
        for name in signals:
            self[name]        # unknown names fail here, listing the available ones
        if ax is None:
            fig, axes = plt.subplots(len(signals), 1, sharex=True, squeeze=False,
                                     figsize=(6.0, 1.6 * len(signals) + 0.6))
            axes = axes[:, 0]
        else:
            axes = list(ax)
            if len(axes) != len(signals):
                raise ValueError(f"{len(signals)} signals need {len(signals)} axes, "
                                 f"got {len(axes)}")
            fig = axes[0].figure
        for a, name in zip(axes, signals):
            a.plot(self.t, self[name])
            unit = signal_unit(name)
            a.set_ylabel(f"{name} ({unit})" if unit else name)
        axes[-1].set_xlabel("t (s)")
        return fig

    def to_timeresponse(self, outputs: Sequence[str] = ("y_V", "y_h", "y_q")):
        """The run as python-control's ``TimeResponseData``.

        States are the 11 plant states, inputs the applied ``phi`` and ``delta_e``.

        Parameters
        ----------
        outputs : sequence of str
            The output signals (default: the measured V, h, q).

        Returns
        -------
        control.TimeResponseData
            With labelled outputs, states and inputs; ``success`` is False for a stopped run.
        """
        import control

        outputs = list(outputs)
        inputs = ["phi", "delta_e"]
        return control.TimeResponseData(
            self.t, np.array([self[n] for n in outputs]),
            np.array([self[n] for n in STATE_NAMES]), np.array([self[n] for n in inputs]),
            output_labels=outputs, state_labels=list(STATE_NAMES), input_labels=inputs,
            sysname="fahv", title=f"fahv run ({self.status})",
            success=self.completed, message=self.message or None)

    def summary(self) -> dict:
        """JSON-serialisable summary: status, message, measures and their units, signal units,
        versions, configuration.

        ``versions`` are those of the running environment; ``vehicle_values_sha256`` is
        :func:`vehicle_values_sha256` of the vehicle's values.
        """
        values = self.config.get("vehicle", {}).get("values")
        return {"status": self.status, "message": self.message, "metrics": self.metrics,
                "metric_units": {k: metric_unit(k) for k in self.metrics},
                "units": self.units, "versions": environment_versions(),
                "vehicle_values_sha256": (vehicle_values_sha256(values)
                                          if values is not None else None),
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
        out_dir.mkdir(parents=True, exist_ok=True)
        written: dict[str, Path] = {}
        df = self.to_dataframe().reset_index()
        summary = jsonable(self.summary())
        with FileGroup(out_dir) as group:
            if "parquet" in formats:
                written["parquet"] = group.write_via(
                    f"{stem}.parquet", lambda tmp: _write_parquet(df, tmp, summary))
            if "csv" in formats:
                written["csv"] = group.write_via(f"{stem}.csv",
                                                 lambda tmp: df.to_csv(tmp, index=False))
            if "mat" in formats:
                from scipy.io import savemat

                mdict = {MAT_STRUCT: self._mat_struct(df, summary)}
                written["mat"] = group.write_via(
                    f"{stem}.mat", lambda tmp: savemat(tmp, mdict, do_compression=True,
                                                       oned_as="column"))
            written["json"] = group.write_text(f"{stem}.json", json.dumps(summary, indent=2))
            group.commit()     # the JSON summary is renamed last
        return written


    def _mat_struct(self, df, summary: dict) -> dict:
        """One struct: column vectors per signal, ``units``, ``metrics``, ``versions`` and the
        configuration as a JSON string (its keys are not all MATLAB field names)."""
        # weights theta_X[i] (not MATLAB field names) become one matrix theta_X, a column per i
        groups = _weight_groups(list(df.columns))
        grouped = {c for idx in groups.values() for c in np.asarray(df.columns)[idx]}
        s: dict[str, Any] = {k: df[k].to_numpy().reshape(-1, 1) for k in df.columns
                             if k not in grouped}
        units = {k: v for k, v in summary["units"].items() if k not in grouped}
        for g, idx in groups.items():
            cols = list(np.asarray(df.columns)[idx])
            s[f"theta_{g}"] = df[cols].to_numpy()
            units[f"theta_{g}"] = summary["units"].get(cols[0], "")
        s["units"] = units
        s["metrics"] = {k: (int(v) if isinstance(v, bool) else (math.nan if v is None else v))
                        for k, v in summary["metrics"].items()}
        s["status"] = self.status
        s["message"] = self.message
        s["versions"] = summary["versions"]
        s["vehicle_values_sha256"] = summary["vehicle_values_sha256"] or ""
        s["config_json"] = json.dumps(summary["config"])
        return s


def _weight_groups(columns: Sequence[str]) -> dict[str, np.ndarray]:
    """Group -> column indices of the signals ``theta_<group>[i]``, ordered by ``i``."""
    found: dict[str, list[tuple[int, int]]] = {}
    for j, c in enumerate(columns):
        w = _WEIGHT.fullmatch(str(c))
        if w:
            found.setdefault(w.group(1), []).append((int(w.group(2)), j))
    return {g: np.array([j for _, j in sorted(v)], dtype=int) for g, v in found.items()}


def _write_parquet(df, path: str, summary: dict) -> None:
    """A Parquet file whose fields carry their ``unit`` and whose schema carries ``fahv`` (the
    JSON summary without the configuration: units, versions, status)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    units = summary["units"]
    fields = [f.with_metadata({"unit": units.get(f.name, "")}) for f in table.schema]
    meta = dict(table.schema.metadata or {})
    meta[b"fahv"] = json.dumps({k: summary[k] for k in ("status", "units", "versions",
                                                        "vehicle_values_sha256")}).encode()
    table = table.cast(pa.schema(fields, metadata=meta))
    pq.write_table(table, path)


RESULT_FORMATS = ("parquet", "csv", "mat")


def check_formats(formats: Iterable[str]) -> list[str]:
    """Validate time-history format names (before a long run, not after it)."""
    formats = list(formats)
    bad = [f for f in formats if f not in RESULT_FORMATS]
    if bad:
        raise ValueError(f"unknown result format(s) {bad}; allowed: {list(RESULT_FORMATS)}")
    return formats


def md_escape(text: Any) -> str:
    """A user-supplied name made safe as Markdown text: one line, every markup character escaped.

    Parameters
    ----------
    text : object
        The name (any characters, newlines included).

    Returns
    -------
    str
        Whitespace runs (newlines included) collapsed to one space; ``\\ ` * _ | [ ] < > # ! ~ $``
        escaped with a backslash, so the text cannot start a line, a table cell, a heading, a
        link, HTML or emphasis.
    """
    out = " ".join(str(text).split())
    for ch in "\\`*_|[]<>#!~$":
        out = out.replace(ch, "\\" + ch)
    return out


def md_code(text: Any) -> str:
    """A user-supplied name as a Markdown code span, safe in text and in table cells.

    Parameters
    ----------
    text : object
        The name.

    Returns
    -------
    str
        ```name``` on one line; backticks inside become ``'`` (a code span cannot escape them)
        and ``|`` becomes ``\\|`` (GitHub tables split cells at ``|`` even inside code).
    """
    out = " ".join(str(text).split()).replace("`", "'").replace("|", "\\|")
    return f"`{out or ' '}`"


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

    cfg = {
        "vehicle": {"name": run.vehicle.name, "source": run.vehicle.source,
                    "provenance": dict(run.vehicle.provenance), "values": run.vehicle.as_dict()},
        "truth": {"perturbation": {k: (list(v) if isinstance(v, tuple) else v)
                                   for k, v in run.truth.perturbation.items()},
                  "net_direct_lift_CL_de_plus_k_ec_CL_dc": net_direct_lift(run.truth),
                  "name": run.truth.name, "values": run.truth.as_dict(),
                  "values_sha256": vehicle_values_sha256(run.truth.as_dict())},
        "controller": run.controller.describe(),
        "controller_class": f"{type(run.controller).__module__}.{type(run.controller).__qualname__}",
        "scenario": to_mapping(run.scenario),
        "profile": to_mapping(run.profile),
        "requirements": to_mapping(run.requirements),
        "envelope": to_mapping(run.envelope),
        "noise_key": [int(k) for k in run.key],
        "initial_offset": dict(getattr(run, "initial_offset", {}) or {}),
        "initial_plant_state": [float(v) for v in run.z0[:lp.N_PLANT]],
        "record_weights": bool(getattr(run, "record_weights", False)),
        "substitute_data_note": ("canard and flexible-coupling coefficients of the default set are "
                                 "SUBSTITUTES (docs/provenance.md), not the published values"),
    }
    sizes = getattr(run.controller, "theta_sizes", None)
    stored = run.controller.stored_states
    if sizes is not None and stored is not None:
        o = lp.Z_CTRL + stored    # the weights follow the stored controller states
        cfg["theta0"] = [run.z0[o + sum(sizes[:k]):o + sum(sizes[:k + 1])].tolist()
                         for k in range(len(sizes))]
    return cfg
