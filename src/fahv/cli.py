"""The ``fahv`` command line.

Each command is a thin function here that calls library code. Every user or environment error
(a bad file, option or value, an output folder that is a file or not writable, a full disk, not
enough memory, an unreachable Dask scheduler) becomes a one-line message on stderr and exit code 2
(:data:`EXIT_USER_ERROR`), the same for errors of the option parser when run as ``fahv``
(:func:`run`); a lost vehicle in ``simulate`` exits with 1 (:data:`EXIT_LOST`); Ctrl-C exits
with 130 (:data:`EXIT_INTERRUPTED`) and keeps what was finished. Inputs are checked, and the
output folder is checked writable, before anything is computed. Add further commands with
``@app.command()`` in the same way: the body inside ``with _user_errors():``.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import warnings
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

#: Exit code of a handled user or environment error (bad file or option, no trim, disk full).
EXIT_USER_ERROR = 2
#: Exit code of ``simulate`` when the vehicle was lost (left the envelope or went non-finite).
EXIT_LOST = 1
#: Exit code after Ctrl-C (finished runs are kept).
EXIT_INTERRUPTED = 130

_out = Console()
_err = Console(stderr=True)


def _line(text) -> str:
    return " ".join(str(text).split())


def _fail(exc: BaseException | str) -> None:
    """Print a one-line error and exit with :data:`EXIT_USER_ERROR` (no traceback)."""
    _err.print(f"error: {_line(exc)}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(code=EXIT_USER_ERROR)


def _os_error_text(exc: OSError) -> str:
    import errno

    reason = exc.strerror or _line(exc) or type(exc).__name__
    verb = "write" if exc.errno in (errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EFBIG,
                                    errno.EACCES, errno.EPERM) else "access"
    if exc.filename:
        return f"cannot {verb} {exc.filename}: {reason}"
    return f"input/output error: {reason}"


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _err.print(f"warning: {_line(message)}", markup=False, highlight=False, soft_wrap=True)


@contextlib.contextmanager
def _user_errors(interrupted: str = "nothing was saved"):
    """Turn the library's input errors and the environment's errors into one line, exit code 2.

    Parameters
    ----------
    interrupted : str
        What Ctrl-C leaves behind, for its message.
    """
    from fahv.config import ConfigError, ConfigWarning
    from fahv.vehicle.trim import TrimError

    with warnings.catch_warnings():
        warnings.simplefilter("always", ConfigWarning)
        warnings.showwarning = _show_warning
        try:
            yield
        except typer.Exit:
            raise
        except KeyboardInterrupt:
            _err.print(f"interrupted: {interrupted}", markup=False, highlight=False,
                       soft_wrap=True)
            raise typer.Exit(code=EXIT_INTERRUPTED) from None
        except (ConfigError, TrimError) as exc:
            _fail(exc)
        except MemoryError:
            _fail("not enough memory: shorten the duration, raise output_dt or run fewer runs")
        except OSError as exc:
            _fail(_os_error_text(exc))
        except ValueError as exc:
            _fail(exc)


def _option(name: str, exc: BaseException) -> "Exception":
    from fahv.config import ConfigError

    return ConfigError(f"{name}: {exc}")


def _check_int_option(name: str, value: int, lo: int, hi: int) -> None:
    from fahv.config import ConfigError

    if not lo <= value <= hi:
        raise ConfigError(f"{name} {value} is outside the allowed range [{lo}, {hi}]")


def _scenario_with(sc, **changes):
    """``sc.replace`` with the options that are given, errors naming the option."""
    from fahv.config import ConfigError

    for key, value in changes.items():
        if value is None:
            continue
        try:
            sc = sc.replace(**{key: value})
        except ConfigError as exc:
            raise _option(f"--{key}", exc) from None
    return sc


def _check_file_target(path: Path, option: str) -> None:
    """A file option (``--json``): its folder exists and is writable, and it is no folder."""
    from fahv.config import ConfigError

    if path.is_dir():
        raise ConfigError(f"cannot write {option} {path}: it is a folder")
    if os.path.lexists(path) and not path.is_file():
        raise ConfigError(f"cannot write {option} {path}: it exists and is not a regular file")
    parent = path.parent
    if not parent.is_dir():
        raise ConfigError(f"cannot write {path}: the folder {parent} does not exist")
    try:
        fd, probe = tempfile.mkstemp(prefix=".fahv-probe.", suffix=".part", dir=parent)
        os.close(fd)
        with contextlib.suppress(FileNotFoundError):  # swept by a study writing that folder
            os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f"cannot write {path}: {exc.strerror or exc}") from None


def _print_version(value: bool) -> None:
    if value:
        from fahv import __version__

        _out.print(f"fahv {__version__}", markup=False, highlight=False)
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """Flexible air-breathing hypersonic vehicle tools."""


def _loop_cached(kernel) -> bool:
    """Whether numba's disk cache holds the compiled loop of a controller kernel.

    Looks for the cache index ``loop.integrate__<tag>-*.nbi`` that
    :func:`fahv.sim.loop.compile_loop` writes (beside ``loop.py``, or under ``NUMBA_CACHE_DIR``);
    an index that numba finds stale still means compiling, so ``True`` is a good guess, not a
    promise.
    """
    import numba

    from fahv.sim import loop as lp

    loop = lp._COMPILED.get(kernel)     # set by prepare(), compiled only on the first run
    if loop is not None and loop.integrate.signatures:
        return True
    tag, cacheable = lp._kernel_tag(kernel)
    if not cacheable:
        return False
    pattern = f"loop.integrate__{tag}-*.nbi"
    folders = [Path(lp.__file__).parent / "__pycache__"]
    if getattr(numba.config, "CACHE_DIR", ""):
        folders.append(Path(numba.config.CACHE_DIR))
    return any(next(f.rglob(pattern), None) is not None for f in folders if f.is_dir())


#: Printed before the first run when the compiled loop is not cached yet.
COMPILE_MESSAGE = "compiling the simulation kernels (first use, a few minutes)..."


def _announce_compile(controllers) -> None:
    """Print :data:`COMPILE_MESSAGE` once when a controller's compiled loop is not cached."""
    from fahv.sim.run import as_controller_block

    kernels = {as_controller_block(c).kernel for c in controllers}
    if not all(_loop_cached(k) for k in kernels):
        _err.print(COMPILE_MESSAGE, markup=False, highlight=False)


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
    from fahv.vehicle.report import render_trim_report, trim_report, write_json

    with _user_errors():
        if json_path is not None:
            _check_file_target(json_path, "--json")
        try:
            rep = trim_report(V, h, params, uncertainty=uncertainty, seed=seed)
        except ValueError as exc:
            if "'seed'" in str(exc):
                raise _option("--seed", exc) from None
            raise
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
    title: bool = typer.Option(True, "--title/--no-title",
                               help="Title the figures with the controller preset."),
    note: bool = typer.Option(True, "--note/--no-note",
                              help="Footer the figures with the substitute-data note."),
) -> None:
    """Reproduce the paper's simulation study: Fig. 3, Fig. 4, metrics table and report."""
    from fahv.reproduce import check_presets, reproduce_paper
    from fahv.sim.results import check_formats
    from fahv.sim.scenario import paper_scenario
    from fahv.vehicle.parameters import load_parameters

    with _user_errors(f"the runs finished so far are kept in {out / 'runs'}"):
        try:
            check_formats(fmt)
            check_presets(preset)
        except ValueError as exc:
            raise _option("--format" if "format" in str(exc) else "--preset", exc) from None
        vehicle = load_parameters(params) if params else None
        sc = _scenario_with(paper_scenario(), duration=duration)
        _out.print(f"fahv reproduce -> {out}  (model data: public curve fit with SUBSTITUTE canard "
                   "and flexible-coupling coefficients)", markup=False, highlight=False,
                   soft_wrap=True)
        _announce_compile(preset)
        res = reproduce_paper(out, presets=preset, vehicle=vehicle, scenario=sc, formats=fmt,
                              profile=profile, title=title, note=note,
                              progress=lambda line: _out.print(
                                  line, markup=False, highlight=False, soft_wrap=True))
    n_ok = sum(all(b["ok"] for b in r["requirements"]) for r in res["records"])
    _out.print(f"{n_ok}/{len(res['records'])} runs met every requirement; report: "
               f"{out / 'report.md'}", markup=False, highlight=False)


@app.command()
def simulate(
    controller: str = typer.Option("default", "--controller",
                                   help="Preset (default, full-scaled, paper, nominal-backstepping, "
                                        "type1, state-feedback, lqr-scheduled, robust, robust-ins) "
                                        "or TOML file."),
    scenario: str = typer.Option("paper", "--scenario", help="'paper' or a scenario TOML file."),
    params: Optional[Path] = typer.Option(None, "--params", help="TOML parameter file."),
    uncertainty: Optional[str] = typer.Option(
        None, "--uncertainty", help="nominal, plus30, minus30 or random30 (overrides scenario)."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed (overrides scenario)."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Duration, s."),
    out: Optional[Path] = typer.Option(None, "--out", help="Save results into this folder."),
    fmt: list[str] = typer.Option(["parquet"], "--format", help=_FORMATS_HELP),
    profile: Optional[str] = typer.Option(None, "--profile", help=_PROFILE_HELP),
    from_run: Optional[Path] = typer.Option(
        None, "--from", help="Re-run a saved run from its run.json (or its folder), bit-identically; "
                             "reports any signal that differs from the saved files."),
    weights: bool = typer.Option(False, "--weights",
                                 help="Also store the adaptive weights (signals theta_V, theta_gamma, ... "
                                      "with an index each; off by default)."),
) -> None:
    """Run one closed-loop simulation and print its measures and requirement results."""
    from rich.table import Table

    from fahv.sim.requirements import check_requirements
    from fahv.sim.results import check_formats, check_output_folder, metric_unit
    from fahv.sim.run import load_run, prepare, run_prepared
    from fahv.sim.scenario import load_scenario
    from fahv.vehicle.parameters import load_parameters

    saved = None
    with _user_errors():
        try:
            check_formats(fmt)
        except ValueError as exc:
            raise _option("--format", exc) from None
        if from_run is not None:
            given = [o for o, v in (("--controller", controller != "default"),
                                    ("--scenario", scenario != "paper"), ("--params", params),
                                    ("--uncertainty", uncertainty), ("--seed", seed),
                                    ("--duration", duration), ("--profile", profile)) if v]
            if given:
                raise _option("--from", f"re-runs the saved run as recorded; drop {given}")
            saved = load_run(from_run)
            run = saved.prepare(record_weights=True if weights else None)
            sc = run.scenario
        else:
            sc = _scenario_with(load_scenario(scenario), uncertainty=uncertainty, seed=seed,
                                duration=duration)
            vehicle = load_parameters(params) if params else None
            run = prepare(vehicle, controller, sc, profile=profile, record_weights=weights)
        if out is not None:
            check_output_folder(out, what="--out")
        _announce_compile([run.controller])
        r = run_prepared(run)
        differs = saved.differences(r) if saved is not None else []   # before --out overwrites
        written = r.save(out, formats=fmt) if out else {}

    table = Table(title=f"{r.config['controller']['name']} / {sc.uncertainty} / profile "
                        f"{r.config['profile']['name']}: {r.status}")
    table.add_column("measure")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for k, v in r.metrics.items():
        table.add_row(k, f"{v:.6g}" if isinstance(v, float) else str(v), metric_unit(k))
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
    if saved is not None:
        if differs:
            _err.print(f"the re-run differs from {saved.path}: " + "; ".join(differs[:5])
                       + (f" and {len(differs) - 5} more" if len(differs) > 5 else ""),
                       markup=False, highlight=False, soft_wrap=True)
            raise typer.Exit(code=EXIT_LOST)
        _out.print(f"bit-identical to the saved run {saved.path} (every saved signal and "
                   "measure)", markup=False, highlight=False)
    if not r.completed:
        raise typer.Exit(code=EXIT_LOST)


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
    from fahv.config import ConfigError
    from fahv.control.presets import block_preset
    from fahv.control.settings import load_controller
    from fahv.sim.montecarlo import (MAX_BATCH_SIZE, MAX_RUNS, check_scheduler, run_monte_carlo,
                                     write_report)
    from fahv.sim.results import check_output_folder
    from fahv.sim.scenario import SEED_MAX, load_scenario
    from fahv.vehicle.eom import STATE_NAMES
    from fahv.vehicle.parameters import load_parameters
    from fahv.vehicle.uncertainty import UNCERTAINTY_CASES

    with _user_errors(f"the finished batches are kept in {out / 'batches'}; run the same "
                      "command again to continue"):
        _check_int_option("--runs", runs, 1, MAX_RUNS)
        _check_int_option("--seed", seed, 0, SEED_MAX)
        _check_int_option("--batch-size", batch_size, 1, MAX_BATCH_SIZE)
        if uncertainty not in UNCERTAINTY_CASES:
            raise ConfigError(f"--uncertainty {uncertainty!r}; allowed: {list(UNCERTAINTY_CASES)}")
        offsets = {}
        for item in offset:
            if "=" not in item:
                raise ConfigError(f"--offset {item!r} must be NAME=VALUE, e.g. V=20")
            k, v = (x.strip() for x in item.split("=", 1))
            if k not in STATE_NAMES:
                raise ConfigError(f"--offset {item!r}: unknown state {k!r}; allowed: "
                                  f"{list(STATE_NAMES)}")
            try:
                offsets[k] = float(v)
            except ValueError:
                raise ConfigError(f"--offset {item!r}: {v!r} is not a number") from None
            if not (math.isfinite(offsets[k]) and offsets[k] >= 0):
                raise ConfigError(f"--offset {item!r}: the half-width must be a finite number "
                                  ">= 0")
        if scheduler is not None:
            check_scheduler(scheduler)
        sc = _scenario_with(load_scenario(scenario), duration=duration)
        kw = dict(uncertainty=uncertainty, seed=seed,
                  vehicle=load_parameters(params) if params else None,
                  controller=block_preset(controller) or load_controller(controller),
                  scenario=sc, profile=profile,
                  initial_offsets=offsets, random_theta0=random_theta0, batch_size=batch_size,
                  out_dir=out, scheduler=scheduler)
        run_monte_carlo(runs, dry_run=True, **kw)          # every input checked first
        check_output_folder(out, what="--out")
        _announce_compile([kw["controller"]])
        res = run_monte_carlo(runs, **kw)
        write_report(res, out, worst_history=not no_worst)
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
    from fahv.reproduce import check_presets
    from fahv.sim.scenario import paper_scenario

    with _user_errors():
        try:
            check_presets(preset, allow_blocks=True)
        except ValueError as exc:
            raise _option("--preset", exc) from None
        sc = _scenario_with(paper_scenario(), duration=duration)
        _announce_compile(preset)
        res = realism_study(out, presets=preset, scenario=sc,
                            progress=lambda line: _out.print(line, markup=False,
                                                             highlight=False, soft_wrap=True))
    n_ok = sum(r["met"] for r in res["records"])
    _out.print(f"{n_ok}/{len(res['records'])} runs met every requirement; report: "
               f"{out / 'realism.md'}", markup=False, highlight=False)


def run(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: the process arguments); return the exit code.

    Errors of the option parser (an unknown option, a value that is not a number) are reported
    on one line with exit code 2, like every other user error.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``fahv``.

    Returns
    -------
    int
        The exit code.
    """
    try:  # typer >= 0.20 vendors click
        from typer._click import exceptions as ce
    except ImportError:  # pragma: no cover - older typer on click
        from click import exceptions as ce

    no_args = getattr(ce, "NoArgsIsHelpError", ())
    try:
        rv = app(args=argv, prog_name="fahv", standalone_mode=False)
    except no_args as exc:
        _out.print(exc.ctx.get_help(), markup=False, highlight=False)
        return EXIT_USER_ERROR
    except ce.UsageError as exc:
        where = f" (fahv {exc.ctx.info_name} --help)" if exc.ctx is not None and \
            exc.ctx.info_name != "fahv" else " (fahv --help)"
        _err.print(f"error: {_line(exc.format_message())}{where}", markup=False,
                   highlight=False, soft_wrap=True)
        return exc.exit_code
    except ce.ClickException as exc:
        _err.print(f"error: {_line(exc.format_message())}", markup=False, highlight=False,
                   soft_wrap=True)
        return exc.exit_code
    except getattr(ce, "Abort", ()):    # not in typer's vendored click
        _err.print("interrupted", markup=False, highlight=False)
        return EXIT_INTERRUPTED
    return rv if isinstance(rv, int) else 0


def main() -> None:
    """Entry point of the ``fahv`` console script."""
    sys.exit(run())




@app.command("check-design")
def check_design_command(
    controller: list[str] = typer.Option(
        [], "--controller", help="Preset name (repeat); default: every shipped preset (default, "
                                 "full-scaled, paper, nominal-backstepping, robust, robust-ins)."),
    json_path: Optional[Path] = typer.Option(None, "--json", help="Also write the results as JSON."),
) -> None:
    """Check presets against the stability theorem of Section VI: g_gamma bounds, the gain
    conditions, c, lambda and the ultimate bound of the tracking errors."""
    import json

    from fahv.design_check import check_design, render_design_check, to_jsonable
    from fahv.sim.results import atomic_write

    names = controller or ["default", "full-scaled", "paper", "nominal-backstepping", "robust",
                           "robust-ins"]
    results = []
    with _user_errors():
        for name in names:
            res = check_design(name)
            results.append(res)
            _out.print(render_design_check(res), markup=False, highlight=False, soft_wrap=True)
        if json_path is not None:
            with atomic_write(json_path, "w") as fh:
                json.dump(to_jsonable([r.as_dict() for r in results]), fh, indent=2)
            _out.print(f"wrote {json_path}", markup=False, highlight=False)


def _split_names(values: list[str]) -> list[str]:
    """Names given repeated or comma-separated (``--controllers default,type1``)."""
    return [v.strip() for item in values for v in item.split(",") if v.strip()]


@app.command()
def compare(
    controllers: list[str] = typer.Option(
        [], "--controllers", help="Controllers to compare (repeat or comma-separate); default: "
                                  "default, type1, nominal-backstepping, state-feedback, "
                                  "lqr-scheduled, robust."),
    scenarios: list[str] = typer.Option(
        [], "--scenarios", help="Single-run scenarios (repeat or comma-separate); 'paper' flies "
                                "nominal, plus30 and minus30; default: paper and the manoeuvre "
                                "library."),
    runs: int = typer.Option(500, "--runs", help="Paired random30 draws per controller."),
    seed: int = typer.Option(0, "--seed", help="Study seed of the draws and the bootstrap."),
    profile: str = typer.Option("ideal", "--profile",
                                help="Realism profile of every run: 'ideal', 'realistic' or a "
                                     "TOML file."),
    out: Path = typer.Option(Path("results/compare"), "--out",
                             help="Output folder (finished runs are kept there: resume)."),
    scheduler: Optional[str] = typer.Option(
        None, "--scheduler", help="Dask scheduler address for the draws (default: this machine)."),
    duration: Optional[float] = typer.Option(None, "--duration",
                                             help="Override every scenario's duration, s."),
    batch_size: int = typer.Option(20, "--batch-size", help="Draws per compiled batch."),
) -> None:
    """Compare controllers on the paper cases, the manoeuvre library and paired random30 draws:
    table, paired tests, figures and report (resumable, Dask optional)."""
    from fahv.sim.compare import (DEFAULT_CONTROLLERS, DEFAULT_SCENARIOS, check_controllers,
                                  run_comparison, write_comparison)
    from fahv.sim.montecarlo import MAX_BATCH_SIZE, MAX_RUNS, check_scheduler
    from fahv.sim.results import check_output_folder
    from fahv.sim.scenario import SEED_MAX

    with _user_errors(f"the finished runs are kept in {out}; run the same command again to "
                      "continue"):
        _check_int_option("--runs", runs, 0, MAX_RUNS)
        _check_int_option("--seed", seed, 0, SEED_MAX)
        _check_int_option("--batch-size", batch_size, 1, MAX_BATCH_SIZE)
        names = check_controllers(_split_names(controllers) or list(DEFAULT_CONTROLLERS))
        scs = _split_names(scenarios) or list(DEFAULT_SCENARIOS)
        if scheduler is not None:
            check_scheduler(scheduler)
        check_output_folder(out, what="--out")
        _announce_compile(names)
        res = run_comparison(names, scs, n_runs=runs, seed=seed, profile=profile, out_dir=out,
                             scheduler=scheduler, duration=duration, batch_size=batch_size)
        write_comparison(res, out)
    from fahv.compare_report import ranking

    order = ranking(res.summary(n_boot=200))
    _out.print(f"{len(names)} controllers, {runs} paired draws, {res.wall_time:.0f} s; ranking: "
               f"{', '.join(order)}; report: {out / 'report.md'}", markup=False, highlight=False,
               soft_wrap=True)


if __name__ == "__main__":  # pragma: no cover
    main()
