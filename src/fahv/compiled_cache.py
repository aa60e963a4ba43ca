"""Keep numba's on-disk cache of the package's kernels consistent with their sources.

numba keys the cache of an ``@njit(cache=True)`` function on its own file only: a kernel whose
callee (in another module) changed is loaded from the cache with the old callee compiled in
(numba pull requests 8396 and 9563 would extend the check; neither is merged). In an editable
install this silently runs old equations after an edit. :func:`purge_stale_caches` compares a
fingerprint of every module that compiled code can see with the one stored beside the caches, and
on a change deletes the package's cache files (numba's ``.nbi`` index and ``.nbc`` object files
in the ``__pycache__`` folders), so every kernel is compiled afresh once.

An installed package is not affected (a reinstall rewrites every file, which numba does see), and
caches kept elsewhere through ``NUMBA_CACHE_DIR`` are left to the user.
"""

from __future__ import annotations

import hashlib
import os
import re
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent
STAMP_NAME = "numba-sources.sha1"
CACHE_SUFFIXES = (".nbi", ".nbc")


def package_fingerprint() -> str:
    """Hash of the package's sources compiled code can see (10 hex digits): :func:`fingerprint`."""
    return fingerprint(ROOT)


@lru_cache(maxsize=8)
def fingerprint(root: Path) -> str:
    """Hash of the sources under the package folder ``root`` that compiled code can see.

    Parameters
    ----------
    root : Path
        The package folder; imports are read as ``from fahv.<module> import``.

    Notes
    -----
    These are the modules that define compiled functions and the package modules they import from
    (whose constants compiled code freezes); a change elsewhere (the command line, plots, results)
    keeps the caches.
    """
    sources = {p: p.read_text(encoding="utf-8") for p in root.rglob("*.py")}
    seen = set()
    for p, text in sources.items():
        if "njit" not in text:
            continue
        seen.add(p)
        for mod in re.findall(r"^\s*from fahv\.([\w.]+) import", text, flags=re.M):
            base = root.joinpath(*mod.split("."))
            seen.update(q for q in (base.with_suffix(".py"), base / "__init__.py") if q in sources)
    h = hashlib.sha1()
    for p in sorted(seen):
        h.update(str(p.relative_to(root)).encode() + sources[p].encode())
    return h.hexdigest()[:10]


def cache_files(root: Path = ROOT) -> list[Path]:
    """numba's cache files (``.nbi``, ``.nbc``) in the ``__pycache__`` folders under ``root``.

    Parameters
    ----------
    root : Path
        The package folder (default: this package's).
    """
    return [p for d in root.rglob("__pycache__") for p in d.iterdir()
            if p.suffix in CACHE_SUFFIXES]


@contextmanager
def _locked(path: Path):
    """An exclusive lock on ``path`` where the platform has one (parallel test workers)."""
    try:
        import fcntl
    except ImportError:                 # Windows: no lock; a race only costs a recompilation
        yield
        return
    with open(path, "a+") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def purge_stale_caches(root: Path = ROOT) -> int:
    """Delete the package's numba cache files if the compiled sources changed since they were made.

    Parameters
    ----------
    root : Path
        The package folder (default: this package's); its ``__pycache__`` keeps the stamp.

    Returns
    -------
    int
        The number of files deleted: 0 when the stored fingerprint matches, or when the folder is
        not writable (then numba keeps its caches elsewhere and a reinstall refreshes them).
    """
    folder = root / "__pycache__"
    try:
        folder.mkdir(exist_ok=True)
        lock = folder / (STAMP_NAME + ".lock")
        with _locked(lock):
            stamp = folder / STAMP_NAME
            now = fingerprint(root)
            if stamp.exists() and stamp.read_text().strip() == now:
                return 0
            stale = cache_files(root)
            for p in stale:
                p.unlink(missing_ok=True)
            tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(now + "\n")
            os.replace(tmp, stamp)
            return len(stale)
    except OSError:
        return 0

