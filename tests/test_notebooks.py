"""The example notebooks (examples/notebooks) run from top to bottom without an error.

Each is executed in a fresh Jupyter kernel (nbclient) that imports the same fahv as this test
process; their own ``assert`` cells check the results. They are shortened to keep this under a
minute once the compiled kernels are cached (each notebook says what it shortens).
"""

import os
from pathlib import Path

import pytest

import fahv

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "examples" / "notebooks")
                   .glob("*.ipynb"))


def test_the_three_notebooks_exist():
    assert {p.stem for p in NOTEBOOKS} == {"paper_reproduction", "trim_linearise_bode_lqr",
                                           "monte_carlo_walkthrough"}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    src = str(Path(fahv.__file__).resolve().parents[1])
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [src] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    book = nbformat.read(path, as_version=4)
    assert not any(c.get("outputs") for c in book.cells if c.cell_type == "code"), \
        f"{path.name} is stored with outputs; clear them"
    client = nbclient.NotebookClient(book, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in book.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
