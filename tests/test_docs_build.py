"""The documentation site builds with Sphinx with warnings as errors, and the reference cites
``docs/`` pages, never an engineering document the users do not have."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

#: Pages of the site (``docs/<name>.md``) and the API pages built from the docstrings.
PAGES = ["index", "vehicle", "controller", "fuzzy", "simulation", "provenance", "realism",
         "requirements", "examples", "api/index", "api/vehicle", "api/fuzzy", "api/control",
         "api/sim", "api/plots", "api/config"]

_MISSING = [m for m in ("sphinx", "myst_parser") if importlib.util.find_spec(m) is None]


@pytest.mark.skipif(bool(_MISSING), reason=f"{' and '.join(_MISSING)} not installed; "
                    "install the test extra: pip install '.[test]'")
def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(DOCS), str(out)],
        capture_output=True, text=True, timeout=300, cwd=ROOT)
    elapsed = time.perf_counter() - t0
    assert proc.returncode == 0, f"sphinx-build -W failed:\n{proc.stderr[-6000:]}"
    assert proc.stderr.strip() == "", proc.stderr[-6000:]
    for page in PAGES:
        assert (out / f"{page}.html").is_file(), f"page {page} was not built"
    # equations are rendered by MathJax, the API pages hold the documented objects
    vehicle = (out / "vehicle.html").read_text()
    assert vehicle.count('class="math') > 20 and "mathjax" in vehicle.lower()
    api = (out / "api" / "vehicle.html").read_text()
    for obj in ("fahv.vehicle.iosys.plant_iosys", "fahv.vehicle.parameters.VehicleParameters",
                "fahv.vehicle.trim.trim_level"):
        assert f'id="{obj}"' in api, obj
    # every example is in the gallery, with its source
    gallery = (out / "examples.html").read_text()
    for path in sorted((ROOT / "examples").glob("*.py")):
        assert path.name in gallery
    assert elapsed < 120, f"docs build took {elapsed:.0f} s"


# pages owned here; docs/fuzzy.md and docs/simulation.md are maintained with their packages
_REFERENCE_PAGES = sorted(p for p in DOCS.rglob("*.md") if p.name not in {"fuzzy.md",
                                                                        "simulation.md"})
_VEHICLE = ["__init__", "parameters", "forces", "eom", "trim", "linearise", "uncertainty",
            "envelope", "iosys", "report"]
_SOURCES = sorted([*(ROOT / "src" / "fahv" / "vehicle" / f"{m}.py" for m in _VEHICLE),
                   ROOT / "src" / "fahv" / "config.py",
                   ROOT / "src" / "fahv" / "control" / "settings.py",
                   ROOT / "src" / "fahv" / "data" / "fahv-parameters.toml",
                   *(ROOT / "src" / "fahv" / "data" / "presets").glob("*.toml")])


@pytest.mark.parametrize("path", _REFERENCE_PAGES + _SOURCES,
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_no_citation_of_an_unpublished_spec(path):
    text = path.read_text()
    hits = [line.strip() for line in text.splitlines() if re.search(r"\bSPEC\b", line)]
    assert not hits, f"{path.relative_to(ROOT)} cites SPEC: {hits[:3]}"
