"""The command line: --version, python -m fahv, a fast --help without numba, the compile
message, figure options of reproduce, insets of Fig. 3/4, units in the simulate table."""

import subprocess
import sys
from types import SimpleNamespace

import matplotlib
import pytest
from typer.testing import CliRunner

import fahv
from fahv import cli
from fahv.cli import app

runner = CliRunner()


def test_version_option_and_python_m():
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and res.output.strip() == f"fahv {fahv.__version__}"
    proc = subprocess.run([sys.executable, "-m", "fahv", "--version"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == f"fahv {fahv.__version__}"


def test_help_imports_no_numba_scipy_or_pandas():
    code = ("import sys, fahv.cli; heavy = [m for m in ('numba', 'scipy', 'pandas', 'matplotlib') "
            "if m in sys.modules]; print(heavy)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stdout + proc.stderr
    proc = subprocess.run([sys.executable, "-m", "fahv", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and "simulate" in proc.stdout


def test_package_names_still_load_on_use():
    from fahv.vehicle.parameters import VehicleParameters

    assert fahv.VehicleParameters is VehicleParameters
    assert callable(fahv.default_parameters) and callable(fahv.load_parameters)
    with pytest.raises(AttributeError):
        fahv.no_such_name


def test_loop_cache_detection(monkeypatch):
    from fahv.control.fuzzy_backstepping import fuzzy_backstepping_step
    from fahv.sim import loop as lp
    from fahv.sim.run import simulate
    from fahv.sim.scenario import paper_scenario

    simulate(scenario=paper_scenario(duration=12.0))         # compiled and cached on disk
    assert cli._loop_cached(fuzzy_backstepping_step)           # compiled in this process
    monkeypatch.setattr(lp, "_COMPILED", {})
    assert cli._loop_cached(fuzzy_backstepping_step)           # found by its index file
    monkeypatch.setattr(lp, "_kernel_tag", lambda k: ("fahv_never_compiled_0000000000", True))
    assert not cli._loop_cached(fuzzy_backstepping_step)
    # right after prepare() on a fresh install: bound to a loop that has not compiled yet
    monkeypatch.setattr(lp, "_COMPILED", {fuzzy_backstepping_step: SimpleNamespace(
        integrate=SimpleNamespace(signatures=[]))})
    assert not cli._loop_cached(fuzzy_backstepping_step)


def test_simulate_says_when_it_compiles_and_shows_units(monkeypatch):
    monkeypatch.setattr(cli, "_loop_cached", lambda kernel: False)
    res = runner.invoke(app, ["simulate", "--duration", "12"])
    assert res.exit_code == 0, res.output
    assert cli.COMPILE_MESSAGE in res.output
    assert "unit" in res.output
    line = next(ln for ln in res.output.splitlines() if "max_abs_e_h_settled" in ln)
    assert line.rstrip(" │|").endswith("ft")
    line = next(ln for ln in res.output.splitlines() if " q_min " in ln)
    assert "rad/s" in line
    monkeypatch.setattr(cli, "_loop_cached", lambda kernel: True)
    res = runner.invoke(app, ["simulate", "--duration", "12"])
    assert res.exit_code == 0 and cli.COMPILE_MESSAGE not in res.output


def test_figures_without_title_and_note_and_with_insets():
    matplotlib.use("Agg")
    from fahv.plots import SUBSTITUTE_NOTE, figure_states, figure_tracking
    from fahv.sim.run import simulate
    from fahv.sim.scenario import paper_scenario

    r = simulate(scenario=paper_scenario(duration=40.0))
    texts = lambda fig: [t.get_text() for t in fig.texts]          # noqa: E731
    fig = figure_tracking({"nominal": r}, title="T")
    assert SUBSTITUTE_NOTE in texts(fig) and fig._suptitle.get_text() == "T"
    insets = [c for a in fig.axes for c in a.child_axes]
    assert len(insets) == 4 and all(c.get_xlim() == (0.0, 20.0) for c in insets)
    fig = figure_tracking({"nominal": r}, note=False, zoom=None)
    assert texts(fig) == [] and fig._suptitle is None
    assert not [c for a in fig.axes for c in a.child_axes]
    fig = figure_states({"nominal": r}, note=False)
    assert len([c for a in fig.axes for c in a.child_axes]) == 8 and texts(fig) == []


def test_reproduce_no_title_no_note(tmp_path, monkeypatch):
    import fahv.plots as plots

    seen = []
    real = plots.figure_tracking

    def spy(results, **kw):
        seen.append(kw)
        return real(results, **kw)

    monkeypatch.setattr(plots, "figure_tracking", spy)
    res = runner.invoke(app, ["reproduce", "--out", str(tmp_path), "--duration", "12",
                              "--preset", "default", "--no-title", "--no-note"])
    assert res.exit_code == 0, res.output
    assert seen == [{"title": None, "note": False}]
    assert (tmp_path / "fig3.png").exists()
