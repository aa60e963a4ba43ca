"""The ``fahv`` command line.

Each command is a thin function here that calls library code and turns the library's own errors
into a one-line message and exit code 2 (:func:`_fail`). Add further commands (``reproduce``,
``simulate``, ``montecarlo``) with ``@app.command()`` in the same way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console

app = typer.Typer(
    name="fahv",
    help="Flexible air-breathing hypersonic vehicle: trim, simulation and adaptive IT2 fuzzy "
         "control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: Exit code of a handled user error (bad file, unknown option value, no trim).
EXIT_USER_ERROR = 2

_out = Console()
_err = Console(stderr=True)


def _fail(exc: BaseException) -> None:
    """Print a one-line error and exit with :data:`EXIT_USER_ERROR` (no traceback)."""
    msg = " ".join(str(exc).split())
    _err.print(f"error: {msg}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code=EXIT_USER_ERROR)


@app.callback()
def _root() -> None:
    """Flexible air-breathing hypersonic vehicle tools."""


@app.command()
def trim(
    V: float = typer.Option(7846.4, "--V", help="Velocity, ft/s."),
    h: float = typer.Option(85000.0, "--h", help="Altitude, ft."),
    params: Optional[Path] = typer.Option(
        None, "--params", help="TOML parameter file (default: the shipped set)."),
    uncertainty: str = typer.Option(
        "nominal", "--uncertainty",
        help="Aerodynamic uncertainty case: nominal, plus30, minus30 or random30."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of the random30 case."),
    json_path: Optional[Path] = typer.Option(
        None, "--json", help="Also write the trim and the poles to this JSON file."),
) -> None:
    """Level trim at V, h and the open-loop poles there."""
    from fahv.vehicle.parameters import ParameterError
    from fahv.vehicle.report import render_trim_report, trim_report, write_json
    from fahv.vehicle.trim import TrimError

    try:
        rep = trim_report(V, h, params, uncertainty=uncertainty, seed=seed)
    except (ParameterError, TrimError) as exc:
        _fail(exc)
    render_trim_report(rep, _out)
    if json_path is not None:
        try:
            write_json(rep, json_path)
        except OSError as exc:
            _fail(f"cannot write {json_path}: {exc.strerror or exc}")
        _out.print(f"wrote {json_path}", markup=False, highlight=False)


_FORMATS_HELP = "Time-history format: parquet, csv or mat (repeat for several)."


_PROFILE_HELP = ("Realism profile: 'ideal' (the paper's loop), 'realistic' (sampled flight computer, "
                 "noisy sensors, actuator dynamics) or a TOML file; default: the scenario's.")


def _user_errors():
    from fahv.config import ConfigError
    from fahv.vehicle.parameters import ParameterError
    from fahv.vehicle.trim import TrimError

    return (ConfigError, ParameterError, TrimError, ValueError)


@app.command()
def reproduce(
    out: Path = typer.Option(Path("results/paper"), "--out", help="Output folder."),
    preset: list[str] = typer.Option(
        ["default", "full-scaled", "paper", "nominal-backstepping"], "--preset",
        help="Controller preset(s) to run (repeat); the first is the headline figure. "
             "nominal-backstepping is our baseline without the fuzzy adaptation."),
    params: Optional[Path] = typer.Option(None, "--params", help="TOML parameter file."),
    duration: Optional[float] = typer.Option(
        None, "--duration", help="Override the scenario duration, s (default 300)."),
    fmt: list[str] = typer.Option(["parquet"], "--format", help=_FORMATS_HELP),
    profile: Optional[str] = typer.Option(None, "--profile", help=_PROFILE_HELP),
) -> None:
    """Reproduce the paper's simulation study: Fig. 3, Fig. 4, metrics table and report."""
    from fahv.reproduce import reproduce_paper
    from fahv.sim.scenario import paper_scenario
    from fahv.vehicle.parameters import load_parameters

    from fahv.sim.results import check_formats

    try:
        check_formats(fmt)
        vehicle = load_parameters(params) if params else None
        sc = paper_scenario(duration=duration) if duration else paper_scenario()
        _out.print(f"fahv reproduce -> {out}  (model data: public curve fit with SUBSTITUTE canard "
                   "and flexible-coupling coefficients)", markup=False, highlight=False,
                   soft_wrap=True)
        res = reproduce_paper(out, presets=preset, vehicle=vehicle, scenario=sc, formats=fmt,
                              profile=profile, progress=lambda line: _out.print(line, markup=False,
                                                               highlight=False,
                                                               soft_wrap=True))
    except _user_errors() as exc:
        _fail(exc)
    n_ok = sum(all(b["ok"] for b in r["requirements"]) for r in res["records"])
    _out.print(f"{n_ok}/{len(res['records'])} runs met every requirement; report: "
               f"{out / 'report.md'}", markup=False, highlight=False)


@app.command()
def simulate(
    controller: str = typer.Option("default", "--controller",
                                   help="Preset (default, full-scaled, paper, nominal-backstepping) or TOML file."),
    scenario: str = typer.Option("paper", "--scenario", help="'paper' or a scenario TOML file."),
    params: Optional[Path] = typer.Option(None, "--params", help="TOML parameter file."),
    uncertainty: Optional[str] = typer.Option(
        None, "--uncertainty", help="nominal, plus30, minus30 or random30 (overrides scenario)."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed (overrides scenario)."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Duration, s."),
    out: Optional[Path] = typer.Option(None, "--out", help="Save results into this folder."),
    fmt: list[str] = typer.Option(["parquet"], "--format", help=_FORMATS_HELP),
    profile: Optional[str] = typer.Option(None, "--profile", help=_PROFILE_HELP),
) -> None:
    """Run one closed-loop simulation and print its measures and requirement results."""
    from rich.table import Table

    from fahv.sim.run import simulate as _simulate
    from fahv.sim.scenario import load_scenario
    from fahv.vehicle.parameters import load_parameters

    from fahv.sim.results import check_formats

    try:
        check_formats(fmt)
        sc = load_scenario(scenario)
        changes = {k: v for k, v in (("uncertainty", uncertainty), ("seed", seed),
                                     ("duration", duration)) if v is not None}
        sc = sc.replace(**changes) if changes else sc
        vehicle = load_parameters(params) if params else None
        r = _simulate(vehicle, controller, sc, profile=profile)
        written = r.save(out, formats=fmt) if out else {}
    except _user_errors() as exc:
        _fail(exc)
    from fahv.sim.requirements import check_requirements

    table = Table(title=f"{r.config['controller']['name']} / {sc.uncertainty} / profile "
                        f"{r.config['profile']['name']}: {r.status}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    for k, v in r.metrics.items():
        table.add_row(k, f"{v:.6g}" if isinstance(v, float) else str(v))
    _out.print(table)
    req = Table(title="requirements")
    for col in ("requirement", "value", "limit", "unit", "met"):
        req.add_column(col)
    for c in check_requirements(r.metrics, sc.uncertainty):
        req.add_row(c["name"], f"{c['value']:.4g}", f"{c['kind']} {c['limit']:.4g}", c["unit"],
                    "yes" if c["ok"] else "NO")
    _out.print(req)
    if r.message:
        _err.print(f"run stopped: {r.message}", markup=False, highlight=False, soft_wrap=True)
    for kind, p in written.items():
        _out.print(f"wrote {p}", markup=False, highlight=False)
    if not r.completed:
        raise typer.Exit(code=1)


@app.command()
def montecarlo(
    runs: int = typer.Option(100, "--runs", help="Number of runs."),
    uncertainty: str = typer.Option("random30", "--uncertainty",
                                    help="random30 (default) or a fixed case."),
    seed: int = typer.Option(0, "--seed", help="Study seed."),
    out: Path = typer.Option(Path("results/montecarlo"), "--out",
                             help="Output folder (finished batches are kept there: resume)."),
    controller: str = typer.Option("default", "--controller", help="Preset or TOML file."),
    scenario: str = typer.Option("paper", "--scenario", help="'paper' or a scenario TOML file."),
    params: Optional[Path] = typer.Option(None, "--params", help="TOML parameter file."),
    offset: list[str] = typer.Option(
        [], "--offset", help="Initial-state offset half-width, NAME=VALUE (e.g. V=20, alpha=0.002)."),
    random_theta0: bool = typer.Option(False, "--random-theta0",
                                       help="Draw the initial adaptive weights per run."),
    batch_size: int = typer.Option(20, "--batch-size", help="Runs per compiled batch."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Duration, s."),
    scheduler: Optional[str] = typer.Option(
        None, "--scheduler", help="Dask scheduler address (default: this machine)."),
    no_worst: bool = typer.Option(False, "--no-worst", help="Skip the worst run's time history."),
    profile: Optional[str] = typer.Option(None, "--profile", help=_PROFILE_HELP),
) -> None:
    """Monte Carlo robustness study over seeded coefficient draws (resumable, Dask optional)."""
    from fahv.control.settings import load_controller
    from fahv.sim.montecarlo import run_monte_carlo, write_report
    from fahv.sim.scenario import load_scenario
    from fahv.vehicle.parameters import load_parameters

    try:
        offsets = {}
        for item in offset:
            if "=" not in item:
                raise ValueError(f"--offset {item!r} must be NAME=VALUE, e.g. V=20")
            k, v = item.split("=", 1)
            try:
                offsets[k.strip()] = float(v)
            except ValueError:
                raise ValueError(f"--offset {item!r}: {v!r} is not a number") from None
        sc = load_scenario(scenario)
        if duration is not None:
            sc = sc.replace(duration=duration)
        res = run_monte_carlo(runs, uncertainty=uncertainty, seed=seed,
                              vehicle=load_parameters(params) if params else None,
                              controller=load_controller(controller), scenario=sc,
                              profile=profile, initial_offsets=offsets,
                              random_theta0=random_theta0,
                              batch_size=batch_size, out_dir=out, scheduler=scheduler)
        write_report(res, out, worst_history=not no_worst)
    except _user_errors() as exc:
        _fail(exc)
    s = res.summary()
    _out.print(f"{runs} runs: success rate {100 * s['success_rate']:.1f} %, completed "
               f"{100 * s['completed_rate']:.1f} %, worst run {res.worst_run()}; "
               f"summary: {out / 'summary.md'}", markup=False, highlight=False)


@app.command()
def realism(
    out: Path = typer.Option(Path("results/realism"), "--out", help="Output folder."),
    preset: list[str] = typer.Option(["default", "nominal-backstepping"], "--preset",
                                     help="Controller preset(s) (repeat)."),
    duration: Optional[float] = typer.Option(
        None, "--duration", help="Override the scenario duration, s (default 300)."),
) -> None:
    """Realism study: each realism element alone and the whole 'realistic' profile, per preset and
    case of the paper scenario, against the requirements."""
    from fahv.realism import realism_study
    from fahv.sim.scenario import paper_scenario

    try:
        sc = paper_scenario(duration=duration) if duration else paper_scenario()
        res = realism_study(out, presets=preset, scenario=sc,
                            progress=lambda line: _out.print(line, markup=False,
                                                             highlight=False, soft_wrap=True))
    except _user_errors() as exc:
        _fail(exc)
    n_ok = sum(r["met"] for r in res["records"])
    _out.print(f"{n_ok}/{len(res['records'])} runs met every requirement; report: "
               f"{out / 'realism.md'}", markup=False, highlight=False)


def main() -> None:
    """Entry point of the ``fahv`` console script."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
