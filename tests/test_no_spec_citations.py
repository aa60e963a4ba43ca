"""The package, its data files, its docs, the README, the examples and the benchmarks cite no
document named "SPEC" that users do not have."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "fahv"
DOCS = ROOT / "docs"
USER_FACING = (PACKAGE, DOCS, ROOT / "examples", ROOT / "benchmarks")

_SUFFIXES = {".py", ".toml", ".md", ".json", ".csv", ".txt", ".rst"}


def _files():
    yield ROOT / "README.md"
    for base in USER_FACING:
        for path in sorted(base.rglob("*")):
            if (path.is_file() and path.suffix in _SUFFIXES and "__pycache__" not in path.parts
                    and "_build" not in path.parts):
                yield path


def test_the_file_walk_covers_sources_data_and_docs():
    names = {p.relative_to(ROOT).as_posix() for p in _files()}
    assert "src/fahv/plots.py" in names
    assert "src/fahv/data/scenarios/paper.toml" in names
    assert "docs/simulation.md" in names
    assert "src/fahv/fuzzy/kernels.py" in names
    assert "docs/fuzzy.md" in names
    assert {"README.md", "benchmarks/README.md", "examples/robust_study.py"} <= names


def test_no_file_cites_spec():
    hits = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
            for p in _files()
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
            if re.search(r"\bSPEC\b", line)]
    assert not hits, "\n".join(hits)


def test_the_figure_note_points_to_the_docs():
    from fahv.plots import SUBSTITUTE_NOTE

    assert "SPEC" not in SUBSTITUTE_NOTE
    assert "docs/provenance.md" in SUBSTITUTE_NOTE
