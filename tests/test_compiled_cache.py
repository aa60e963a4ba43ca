"""fahv.compiled_cache: numba caches made from other sources are dropped, and only then."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import fahv
from fahv import compiled_cache
from fahv.compiled_cache import STAMP_NAME, cache_files, fingerprint, purge_stale_caches


def _tree(root: Path) -> Path:
    """A package folder: a kernel module, the helper it imports from, and a module without njit."""
    pkg = root / "fahv"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "kernels.py").write_text("from numba import njit\nfrom fahv.helpers import K\n")
    (pkg / "helpers.py").write_text("K = 1.0\n")
    (pkg / "cli.py").write_text("print('hello')\n")
    return pkg


def _fake_caches(pkg: Path) -> list[Path]:
    cache = pkg / "__pycache__"
    files = [cache / "kernels.f-2.py311.nbi", cache / "kernels.f-2.py311.1.nbc"]
    for p in files:
        p.write_bytes(b"x")
    return files


def _edit(path: Path, text: str) -> None:
    path.write_text(text)
    fingerprint.cache_clear()


def test_purge_drops_caches_only_when_compiled_sources_change(tmp_path):
    pkg = _tree(tmp_path)
    _fake_caches(pkg)
    assert purge_stale_caches(pkg) == 2                 # no stamp yet: caches of unknown make
    assert cache_files(pkg) == []
    assert (pkg / "__pycache__" / STAMP_NAME).read_text().strip() == fingerprint(pkg)
    _fake_caches(pkg)
    assert purge_stale_caches(pkg) == 0                 # same sources: kept
    _edit(pkg / "cli.py", "print('changed')\n")         # no compiled code sees it
    assert purge_stale_caches(pkg) == 0
    assert len(cache_files(pkg)) == 2
    _edit(pkg / "helpers.py", "K = 2.0\n")              # a callee's module: the caches are stale
    assert purge_stale_caches(pkg) == 2
    assert cache_files(pkg) == []


def test_fingerprint_follows_kernel_modules_and_their_imports(tmp_path):
    pkg = _tree(tmp_path)
    base = fingerprint(pkg)
    _edit(pkg / "cli.py", "x = 1\n")
    assert fingerprint(pkg) == base
    _edit(pkg / "kernels.py", "from numba import njit\nfrom fahv.helpers import K  # edited\n")
    assert fingerprint(pkg) != base


def test_unwritable_folder_is_left_alone(tmp_path, monkeypatch):
    pkg = _tree(tmp_path)

    def refuse(*args, **kwargs):
        raise PermissionError("read-only")

    monkeypatch.setattr(Path, "mkdir", refuse)
    assert purge_stale_caches(pkg) == 0


def test_the_package_stamp_is_current():
    """Importing fahv has checked its own caches: the stamp holds the current fingerprint."""
    stamp = Path(fahv.__file__).parent / "__pycache__" / STAMP_NAME
    if not os.access(stamp.parent, os.W_OK):
        pytest.skip("package folder not writable: numba keeps its caches elsewhere")
    assert stamp.read_text().strip() == compiled_cache.package_fingerprint()


_KERNEL = """
from numba import njit
from fahv.helpers import twice

@njit(cache=True)
def f(x):
    return twice(x) + 1.0
"""


def _run(root: Path) -> str:
    code = "from fahv.kernels import f; print(f(1.0))"
    env = dict(os.environ, PYTHONPATH=str(root), NUMBA_CACHE_DIR="")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True,
                         text=True, timeout=300, check=True)
    return out.stdout.strip()


@pytest.mark.parametrize("purge", [False, True])
def test_a_changed_callee_reaches_a_cached_kernel(tmp_path, purge):
    """numba alone serves the old callee from the kernel's cache; with the purge, the new one."""
    pkg = tmp_path / "fahv"
    pkg.mkdir()
    shutil.copy(compiled_cache.__file__, pkg / "compiled_cache.py")
    (pkg / "__init__.py").write_text(textwrap.dedent("""
        from fahv.compiled_cache import purge_stale_caches
        purge_stale_caches()
    """) if purge else "")
    (pkg / "kernels.py").write_text(_KERNEL)
    (pkg / "helpers.py").write_text("from numba import njit\n\n@njit(cache=True)\n"
                                    "def twice(x):\n    return 2.0 * x\n")
    assert _run(tmp_path) == "3.0"
    (pkg / "helpers.py").write_text("from numba import njit\n\n@njit(cache=True)\n"
                                    "def twice(x):\n    return 20.0 * x\n")
    assert _run(tmp_path) == ("21.0" if purge else "3.0")
