"""Command line: ``bemdem run | check | calibrate | examples | show | lab | sweep``, a thin
wrapper of the Python API (:func:`bemdem.run`, :func:`bemdem.load_model`,
:func:`bemdem.sweep`).

Errors that are the user's (:class:`bemdem.errors.BemdemError`) are printed in red on
stderr without a traceback and exit with code 2; anything else is an internal error
(exit code 1, traceback only with ``BEMDEM_DEBUG=1``).  A coupled run that does not
converge within ``max_iterations`` writes its results and exits with code 3; Ctrl-C writes
the summary (``status: interrupted``) and exits with code 130 after one line.
"""

from __future__ import annotations

import functools
import os
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from bemdem import __version__
from bemdem.errors import BemdemError

__all__ = ["app", "main"]

EXIT_FAILED = 1
EXIT_NOT_CONVERGED = 3
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report Ctrl-C

app = typer.Typer(
    name="bemdem",
    help="2D geotechnical simulation: boundary elements for the far field, bonded discrete "
    "elements near the opening, coupled through an overlapping FEM zone.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Consoles look up sys.stdout / sys.stderr at each write, so test runners can capture them.
out = Console(highlight=False)
err = Console(stderr=True, highlight=False)

F = TypeVar("F", bound=Callable[..., Any])


def _error(message: str) -> None:
    err.print(Text(message, style="red"), soft_wrap=True)


def _guarded(func: F) -> F:
    """Turn exceptions into messages and exit codes (see module docstring)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (typer.Exit, typer.Abort, typer.TyperException):
            raise
        except KeyboardInterrupt:
            _error("interrupted (Ctrl-C)")
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except BemdemError as exc:
            _error(f"error: {exc}")
            raise typer.Exit(EXIT_USER_ERROR) from None
        except Exception as exc:
            _error(f"internal error: {type(exc).__name__}: {exc}")
            if os.environ.get("BEMDEM_DEBUG") == "1":
                err.print(Text(traceback.format_exc().rstrip()), soft_wrap=True)
            else:
                err.print(
                    Text("(set BEMDEM_DEBUG=1 for the traceback)", style="dim"), soft_wrap=True
                )
            raise typer.Exit(EXIT_FAILED) from None

    return wrapper  # type: ignore[return-value]


def _version(value: bool) -> None:
    if value:
        out.print(f"bemdem {__version__}", markup=False)
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", help="Show the version and exit.", callback=_version, is_eager=True
        ),
    ] = False,
) -> None:
    """2D geotechnical simulation: boundary elements for the far field, bonded discrete
    elements near the opening, coupled through an overlapping FEM zone."""


ModelArg = Annotated[
    str | None,
    typer.Argument(
        metavar="MODEL",
        help="Model YAML file or built-in example name (default: the compression example, "
        "the paper's compression test).",
        show_default=False,
    ),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="Override a value, e.g. --set subdomains.rock.boundary.0.size=0.1 (repeatable).",
        show_default=False,
    ),
]


ForceOpt = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Go on when the model is estimated to need more memory than the machine has "
        "available (otherwise refused before anything is built).",
    ),
]


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, str | int | float | bool)


@app.command()
@_guarded
def run(
    model: ModelArg = None,
    out_dir: Annotated[
        Path | None,
        typer.Option(
            "--out",
            metavar="DIR",
            help="Output folder (default: ./bemdem-out/<model name>).",
            show_default=False,
        ),
    ] = None,
    set_: SetOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing on success.")] = False,
    resume: Annotated[
        Path | None,
        typer.Option(
            "--resume",
            metavar="DIR",
            help="Continue the staged excavation saved in DIR (an earlier run's output "
            "folder) from its last completed stage; the model is the one saved there.",
            show_default=False,
        ),
    ] = None,
    overwrite: Annotated[
        bool,
        typer.Option(
            "--overwrite",
            help="Replace another run's results in the output folder (only the files its "
            "summary.json lists, the summary and state/ are removed).",
        ),
    ] = False,
    force: ForceOpt = False,
) -> None:
    """Run a model and write its outputs."""
    from bemdem.model.load import load_model

    if resume is not None:
        from bemdem.runner.state import saved_model

        if out_dir is not None and Path(out_dir) != Path(resume):
            raise BemdemError("--resume DIR writes into DIR; leave out --out or give the same")
        if model is None and set_:
            raise BemdemError("--set changes the model: with --resume give the model too (the "
                              "same file and --set options as the run being resumed)")
        m = saved_model(resume) if model is None else load_model(model, set_ or ())
        target = Path(resume)
    else:
        m = load_model(model, set_ or ())
        target = out_dir if out_dir is not None else Path("bemdem-out") / m.name
    from bemdem.runner import run_model

    extra: dict[str, bool] = {"overwrite": True} if overwrite else {}
    if force:
        extra["force"] = True
    try:
        summary = run_model(m, out_dir=target, quiet=quiet, resume=resume is not None,
                            **extra)
    except KeyboardInterrupt:
        _error(_interrupted(target))
        raise typer.Exit(EXIT_INTERRUPTED) from None
    status = summary.get("status", "ok")
    if not quiet:
        _print_summary(summary, target, m.name)
    if status == "failed":
        _error(f"run failed: {summary.get('message', 'no message')}")
        raise typer.Exit(EXIT_FAILED)
    if status == "not_converged" or summary.get("converged") is False:
        _error(f"not converged: {summary.get('message') or 'the coupling did not converge'}"
               "; results so far are written")
        raise typer.Exit(EXIT_NOT_CONVERGED)


def _interrupted(target: Path) -> str:
    """The one line a run stopped by Ctrl-C ends with."""
    import json

    try:
        status = json.loads((Path(target) / "summary.json").read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        status = None
    if status != "interrupted":  # stopped before the run had begun writing
        return "interrupted (Ctrl-C) before the run started"
    line = f"interrupted (Ctrl-C): results so far in {target} (summary.json status interrupted)"
    if (Path(target) / "state" / "stages.json").is_file():
        line += f"; continue with: bemdem run --resume {target}"
    return line


def _print_summary(summary: dict, target: Path, name: str) -> None:
    """The run's scalars, its validation and an excavation's stages as tables."""
    out.print(Text(f"outputs in {target}"), soft_wrap=True)
    table = Table(title=f"summary of {name}", show_header=True)
    table.add_column("key")
    table.add_column("value")
    for key, value in summary.items():
        if _scalar(value):
            table.add_row(Text(str(key)), Text("null" if value is None else str(value)))
    out.print(table)
    validation = summary.get("validation")
    if isinstance(validation, dict) and validation.get("kind") == "uniaxial":
        out.print(Text(f"against the uniaxial solution: mean relative error of u_y "
                       f"{validation['mean_relative_error']:.3g}, max "
                       f"{validation['max_relative_error']:.3g} "
                       f"({validation['points']} probes)"))
    elif isinstance(validation, dict):
        vt = Table(title=f"against the {validation.get('kind', 'reference')} solution "
                   "(max error / max analytic value)")
        vt.add_column("sample")
        for col in ("u_r", "sigma_tt", "sigma_rr"):
            vt.add_column(col)
        for sample, errs in validation.items():
            if isinstance(errs, dict) and any(
                    f"{c}_max_rel_error" in errs for c in ("u_r", "sigma_tt", "sigma_rr")):
                vt.add_row(Text(sample), *(Text(f"{errs[f'{c}_max_rel_error']:.2e}")
                                           if f"{c}_max_rel_error" in errs else Text("-")
                                           for c in ("u_r", "sigma_tt", "sigma_rr")))
        out.print(vt)
    exc = summary.get("excavation")
    if isinstance(exc, dict) and exc.get("stages"):
        st = Table(title="excavation: wall u_r (mm) and bonds broken so far")
        for col in ("stage", "support", "its", "crown", "spring", "invert", "tens.",
                    "shear"):
            st.add_column(col)
        for rec in exc["stages"]:
            w, b = rec.get("wall", {}), rec.get("bonds", {})
            st.add_row(*(Text(str(v)) for v in (
                rec["stage"], f"{rec['support']:g}", rec.get("iterations"),
                *(f"{1e3 * w.get(p, float('nan')):.3f}"
                  for p in ("crown", "springline_right", "invert")),
                b.get("broken_tension"), b.get("broken_shear"))))
        out.print(st)


@app.command()
@_guarded
def check(
    model: Annotated[
        str, typer.Argument(metavar="MODEL", help="Model YAML file or built-in example name.")
    ],
    set_: SetOpt = None,
    force: ForceOpt = False,
) -> None:
    """Validate a model without running it."""
    from bemdem.model.load import load_model
    m = load_model(model, set_ or ())
    from bemdem.runner.build import check_model

    notes = check_model(m, **({"force": True} if force else {}))
    for note in notes:
        out.print(Text(f"note: {note}"), soft_wrap=True)
    n_cond = sum(len(getattr(s, "conditions", [])) for s in m.subdomains.values())
    out.print(
        Text(
            f"ok: {m.name}: {len(m.materials)} material(s), {len(m.subdomains)} subdomain(s), "
            f"{n_cond} condition(s), {len(m.interfaces)} interface(s), {len(notes)} note(s)",
            style="green",
        ),
        soft_wrap=True,
    )


@app.command()
@_guarded
def examples() -> None:
    """List the built-in examples."""
    from bemdem.model import load

    items = load.list_examples()
    if not items:
        out.print(Text(f"no built-in examples in {load.EXAMPLES_DIR}"), soft_wrap=True)
        return
    table = Table(title="built-in examples")
    table.add_column("name")
    table.add_column("description")
    for name, description in items:
        table.add_row(Text(name), Text(description))
    out.print(table)
    out.print(Text("run one with: bemdem run NAME; see it with: bemdem show NAME"), soft_wrap=True)


@app.command()
@_guarded
def show(
    name: Annotated[str, typer.Argument(metavar="NAME", help="Built-in example name.")],
) -> None:
    """Print the YAML text of a built-in example."""
    from bemdem.model.load import example_text

    text = example_text(name)
    typer.echo(text, nl=not text.endswith("\n"))


def _calibrate_strengths(model: str, subdomain: str, sets, seeds: int, width: float,
                         out_dir: Path | None) -> None:
    """``bemdem calibrate MODEL --subdomain NAME``: target against achieved, the bonds."""
    import yaml

    from bemdem.errors import ModelError
    from bemdem.laboratory import calibrate_strengths
    from bemdem.model.load import load_model

    if seeds < 1:
        raise ModelError(f"--seeds must be at least 1 (got {seeds})")
    m = load_model(model, sets)
    c = calibrate_strengths(m, subdomain, seeds=tuple(range(1, seeds + 1)), width=width,
                            out=out_dir)
    table = Table(title=f"strength calibration of '{subdomain}' ({c.law}, range {c.range:g}, "
                  f"{len(c.seeds)} seed(s), {c.lab_runs} lab tests, {c.seconds:.0f} s)")
    for col in ("quantity", "target (MPa)", "achieved (MPa)", "scatter (MPa)", "error"):
        table.add_column(col)
    for key, label in (("ucs", "UCS"), ("tensile", "Brazilian")):
        a = c.achieved[key]
        table.add_row(Text(label), Text(f"{c.target[key] / 1e6:.4g}"),
                      Text(f"{a['mean'] / 1e6:.4g}"), Text(f"{a['std'] / 1e6:.3g}"),
                      Text(f"{100 * a['error']:+.1f}%"))
    out.print(table)
    for note in c.notes:
        out.print(Text(f"note: {note}"), soft_wrap=True)
    out.print(Text("bonds (paste into the subdomain):"), soft_wrap=True)
    out.print(Text(yaml.safe_dump({"bonds": c.bonds}, sort_keys=False).rstrip()),
              soft_wrap=True)
    if not c.converged:
        _error(f"the calibration did not meet the targets within {100 * c.tolerance:g}% in "
               f"{c.evaluations} evaluations; the best parameters found are above")
        raise typer.Exit(EXIT_NOT_CONVERGED)


@app.command()
@_guarded
def calibrate(
    model: Annotated[
        str | None,
        typer.Argument(metavar="[MODEL]", help="With --subdomain: calibrate that subdomain's "
                       "bond strengths to its material's strength block (UCS, Brazilian) on "
                       "the virtual laboratory.", show_default=False),
    ] = None,
    subdomain: Annotated[str | None, typer.Option(
        "--subdomain", metavar="NAME", help="The dem or dem_fem subdomain (with MODEL).",
        show_default=False)] = None,
    set_: SetOpt = None,
    seeds: Annotated[int, typer.Option(help="With MODEL: packing seeds averaged.")] = 1,
    width: Annotated[float, typer.Option(help="With MODEL: specimen width, diameters.")] = 20.0,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", metavar="DIR", help="With MODEL: write calibration.json there.",
        show_default=False)] = None,
    packing: Annotated[str, typer.Option(help="square, hexagonal or random.")] = "hexagonal",
    E: Annotated[float, typer.Option("--E", help="Target Young's modulus, Pa.")] = 1.0e10,
    nu: Annotated[float, typer.Option("--nu", help="Target Poisson's ratio.")] = 0.2,
    plane: Annotated[str, typer.Option(help="strain or stress.")] = "strain",
    thickness: Annotated[float, typer.Option(help="Disc thickness, m.")] = 1.0,
    r_min: Annotated[float | None, typer.Option(help="Random packing: smallest radius, m.")] = None,
    r_max: Annotated[float | None, typer.Option(help="Random packing: largest radius, m.")] = None,
    seed: Annotated[int, typer.Option(help="Random packing: seed.")] = 0,
    generator: Annotated[str, typer.Option(
        help="Random packing: front (advancing front) or compaction.")] = "front",
) -> None:
    """Bond stiffnesses kn, kt for a target E and nu (lattice formulas or a virtual test);
    with MODEL --subdomain NAME, the bond strengths for the material's UCS and Brazilian
    strength."""
    from bemdem.dem.calibrate import calibrate as run_calibration
    from bemdem.errors import ModelError

    if model is not None or subdomain is not None:
        if model is None or subdomain is None:
            raise ModelError("calibrate: give MODEL and --subdomain NAME together")
        _calibrate_strengths(model, subdomain, set_ or (), seeds, width, out_dir)
        return
    if plane not in ("strain", "stress"):
        raise ModelError(f"--plane must be strain or stress (got {plane!r})")
    from bemdem.dem.packing import GENERATORS

    if generator not in GENERATORS:
        raise ModelError(f"--generator must be one of {', '.join(GENERATORS)} "
                         f"(got {generator!r})")
    c = run_calibration(packing, E, nu, thickness, plane, r_min, r_max, seed,
                        generator=generator)
    table = Table(title=f"calibration of a {packing} packing ({c.method}, plane {plane})")
    table.add_column("quantity")
    table.add_column("value")
    for key, val in (("kn (N/m)", f"{c.kn:.6g}"), ("kt (N/m)", f"{c.kt:.6g}"),
                     ("kt / kn", f"{c.kt / c.kn:.6g}"),
                     ("achieved E (Pa)", f"{c.achieved[0]:.6g}"),
                     ("achieved nu", f"{c.achieved[1]:.6g}"),
                     ("reachable nu", f"{c.nu_range[0]:.4g} .. {c.nu_range[1]:.4g}")):
        table.add_row(Text(key), Text(val))
    out.print(table)


@app.command()
@_guarded
def lab(
    test: Annotated[str, typer.Argument(metavar="TEST",
                                        help="ucs, brazilian, tension or biaxial.")],
    model: Annotated[str, typer.Argument(metavar="MODEL",
                                         help="Model YAML file or built-in example name.")],
    subdomain: Annotated[str, typer.Option(
        "--subdomain", metavar="NAME",
        help="The dem or dem_fem subdomain whose material, packing and bonds make the "
        "specimen.")],
    out_dir: Annotated[Path | None, typer.Option(
        "--out", metavar="DIR",
        help="Output folder (default: ./bemdem-out/<model name>-lab-<TEST>).",
        show_default=False)] = None,
    set_: SetOpt = None,
    width: Annotated[float, typer.Option(
        "--width", metavar="DIAMETERS",
        help="Specimen width (a disc's diameter) in mean particle diameters; the "
        "rectangle is twice as high.")] = 30.0,
    confinement: Annotated[float | None, typer.Option(
        "--confinement", metavar="PA",
        help="Biaxial test: lateral pressure, Pa (compressive).", show_default=False)] = None,
    seed: Annotated[int | None, typer.Option(
        "--seed", metavar="N", help="Random packing seed (default: the subdomain's).",
        show_default=False)] = None,
    velocity: Annotated[float | None, typer.Option(
        "--velocity", metavar="M/S",
        help="Speed of each platen (default: quasi-static, from the P-wave transit time).",
        show_default=False)] = None,
    threads: Annotated[int | None, typer.Option(
        "--threads", metavar="N", help="Numba threads (default: 1 on a busy machine).",
        show_default=False)] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing on success.")] = False,
) -> None:
    """Run a virtual laboratory test (UCS, Brazilian, direct tension, biaxial) on a
    subdomain's bonded material: lab.json, lab.csv, lab.png, lab_damage.png."""
    from bemdem.laboratory import run_lab
    from bemdem.model.load import load_model

    m = load_model(model, set_ or ())
    target = out_dir if out_dir is not None else Path("bemdem-out") / f"{m.name}-lab-{test}"
    res = run_lab(test, m, subdomain, out=target, width=width, confinement=confinement,
                  seed=seed, velocity=velocity, threads=threads)
    s = res.summary
    if not quiet:
        table = Table(title=f"{test} test of {subdomain!r} ({s['specimen']['discs']} discs, "
                      f"{s['steps']} steps, {s['seconds']:.1f} s)")
        table.add_column("quantity")
        table.add_column("value")
        fit = s["elastic_fit"]

        def num(v, fmt="{:.4g}"):
            return "-" if v is None else fmt.format(v + 0.0)  # no "-0"

        ci = s["crack_initiation"]["stress"]
        rows = [("peak stress (MPa)", num(s["peak_stress"] / 1e6)),
                ("peak found", str(s["peak_found"])),
                ("E (GPa), target", f"{num(None if s['E'] is None else s['E'] / 1e9)}, "
                                    f"{s['target']['E'] / 1e9:.4g}"),
                ("nu, target", f"{num(s['nu'])}, {s['target']['nu']:.4g}"),
                ("E', nu' in plane", f"{num(fit.get('E_plane'))}, {num(fit.get('nu_plane'))}"),
                ("crack initiation (MPa)", num(None if ci is None else ci / 1e6)),
                ("broken at peak (tension, shear)",
                 "{tension}, {shear}".format(**s["bonds_broken"]["at_peak"])),
                ("broken at end (tension, shear)",
                 "{tension}, {shear}".format(**s["bonds_broken"]["at_end"])),
                ("platens' difference at peak",
                 f"{100 * s['loading_rate']['relative_difference_at_peak']:.2f}%")]
        if s["confinement"] is not None:
            rows.insert(1, ("confinement (MPa)", num(s["confinement"] / 1e6)))
        for key, val in rows:
            table.add_row(Text(key), Text(val))
        out.print(table)
        out.print(Text(f"outputs in {target}"), soft_wrap=True)
    if res.status == "unbalanced":
        _error(f"test flagged: {res.message}")
        raise typer.Exit(EXIT_FAILED)
    if res.status == "no_peak" and not quiet:
        out.print(Text(res.message, style="yellow"), soft_wrap=True)


@app.command()
@_guarded
def envelope(
    model: Annotated[str, typer.Argument(metavar="MODEL",
                                         help="Model YAML file or built-in example name.")],
    subdomain: Annotated[str, typer.Option(
        "--subdomain", metavar="NAME", help="The dem or dem_fem subdomain tested.")],
    confinements: Annotated[str | None, typer.Option(
        "--confinements", metavar="P1,P2,...",
        help="Confinements sigma_3, Pa (default 5%, 10% and 20% of the measured UCS).",
        show_default=False)] = None,
    seeds: Annotated[int, typer.Option(help="Packing seeds 1..N, each tested.")] = 1,
    width: Annotated[float, typer.Option(help="Specimen width, diameters.")] = 20.0,
    set_: SetOpt = None,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", metavar="DIR", help="Output folder (default: ./bemdem-out/<model "
        "name>-envelope).", show_default=False)] = None,
) -> None:
    """Biaxial tests at several confinements: the Mohr-Coulomb friction angle and
    cohesion and the Hoek-Brown m_i of a subdomain's bonded material (envelope.json,
    envelope.png)."""
    from bemdem.errors import ModelError
    from bemdem.laboratory import strength_envelope
    from bemdem.model.load import load_model

    levels = None
    if confinements is not None:
        try:
            levels = [float(v) for v in confinements.split(",") if v.strip()]
        except ValueError:
            raise ModelError(f"--confinements: comma-separated pressures in Pa (got "
                             f"{confinements!r})") from None
    if seeds < 1:
        raise ModelError(f"--seeds must be at least 1 (got {seeds})")
    m = load_model(model, set_ or ())
    target = out_dir if out_dir is not None else Path("bemdem-out") / f"{m.name}-envelope"
    env = strength_envelope(m, subdomain, confinements=levels,
                            seeds=tuple(range(1, seeds + 1)), width=width, out=target)
    table = Table(title=f"strength envelope of {subdomain!r} ({len(env.sigma_3)} tests)")
    table.add_column("sigma_3 (MPa)")
    table.add_column("sigma_1 (MPa)")
    table.add_column("seed")
    table.add_column("status")
    for s3, s1, seed, st in zip(env.sigma_3, env.sigma_1, env.seeds, env.statuses,
                                strict=True):
        table.add_row(Text(f"{s3 / 1e6:.4g}"), Text(f"{s1 / 1e6:.4g}"), Text(str(seed)),
                      Text(st))
    out.print(table)
    out.print(Text(f"Mohr-Coulomb: friction angle {env.friction_angle:.1f} degrees, cohesion "
                   f"{env.cohesion / 1e6:.4g} MPa; Hoek-Brown: m_i {env.m_i:.3g}, sigma_ci "
                   f"{env.sigma_ci / 1e6:.4g} MPa"), soft_wrap=True)
    out.print(Text(f"outputs in {target}"), soft_wrap=True)


@app.command()
@_guarded
def sweep(
    model: Annotated[str | None, typer.Argument(
        metavar="MODEL", help="Model YAML file or built-in example name (not with "
        "--resume).", show_default=False)] = None,
    vary: Annotated[list[str] | None, typer.Option(
        "--vary", metavar="KEY=[V1, V2, ...]",
        help="Vary a value over a list, e.g. --vary insitu_stress.sxx=[-5e6,-1e7] "
        "(repeatable: the cases are the product of the lists).", show_default=False)] = None,
    zip_: Annotated[bool, typer.Option(
        "--zip", help="Take the --vary lists side by side (same lengths) instead of their "
        "product.")] = False,
    seeds: Annotated[int | None, typer.Option(
        "--seeds", metavar="N", help="Repeat every case with N seeds of the model's random "
        "packings (offsets 0..N-1 added to their seeds).", show_default=False)] = None,
    set_: SetOpt = None,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", metavar="DIR",
        help="The sweep's folder (default: ./bemdem-out/<model name>-sweep).",
        show_default=False)] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", metavar="ADDRESS", help="Run on an existing Dask cluster "
        "(tcp://HOST:PORT) instead of an embedded one.", show_default=False)] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", metavar="N", help="Worker processes of the embedded cluster (default: "
        "one per core).", show_default=False)] = None,
    resume: Annotated[Path | None, typer.Option(
        "--resume", metavar="DIR", help="Continue the sweep in DIR: run only its cases not "
        "finished.", show_default=False)] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing on success.")] = False,
) -> None:
    """Run a parameter study or an ensemble on Dask: DIR/cases/<id>/, sweep.csv, sweep.png.

    Exits with code 1 when a case failed or was lost, 3 when one did not converge."""
    from bemdem.errors import ModelError
    from bemdem.sweep.cases import parse_vary
    from bemdem.sweep.study import sweep as run_sweep

    if resume is not None:
        if out_dir is not None and Path(out_dir) != Path(resume):
            raise ModelError("--resume DIR writes into DIR; leave out --out or give the same")
        target = Path(resume)
    elif out_dir is not None:
        target = Path(out_dir)
    else:
        from bemdem.model.load import load_model

        target = Path("bemdem-out") / f"{load_model(model, set_ or ()).name}-sweep"
    try:
        df = run_sweep(model, parse_vary(vary or ()), seeds, zip=zip_, overrides=set_ or (),
                       out=target, scheduler=scheduler, workers=workers,
                       resume=resume is not None, quiet=quiet)
    except KeyboardInterrupt:
        _error(f"interrupted (Ctrl-C): the finished cases are kept in {target}; continue "
               f"with: bemdem sweep --resume {target}")
        raise typer.Exit(EXIT_INTERRUPTED) from None
    counts = df["status"].value_counts()
    if not quiet:
        text = ", ".join(f"{n} {status}" for status, n in counts.items())
        out.print(Text(f"{len(df)} cases: {text}; table in {target / 'sweep.csv'}, figure "
                       f"{target / 'sweep.png'}"), soft_wrap=True)
    bad = df[df["status"].isin(["failed", "lost"])]
    for row in bad.itertuples(index=False):
        _error(f"case {row.index} ({row.case}) {row.status}: {row.message}")
    if len(bad):
        raise typer.Exit(EXIT_FAILED)
    if counts.get("not_converged", 0):
        _error(f"{counts['not_converged']} case(s) did not converge; see the message column")
        raise typer.Exit(EXIT_NOT_CONVERGED)


def main() -> None:
    """Console-script entry point."""
    app(prog_name="bemdem")


if __name__ == "__main__":  # pragma: no cover
    main()
