"""The ``aeroftc`` command line: a thin layer that calls the library and formats results.

Every command exits 0 on success, 2 on bad input (one line on stderr, no
traceback) and 3 on an unexpected internal error (one line on stderr).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import sys
import threading
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
import typer
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from ._io import write_atomic
from .errors import AeroftcError
from .model import Aircraft, airliner, load_model
from .reconfiguration import reconfigure as _reconfigure


class _OneLineErrors(typer.core.TyperGroup):
    """The command group: every error of every subcommand ends as one line and an exit code.

    This is the one place the CLI's error contract lives, so a subcommand added with
    ``@app.command(...)`` gets it without doing anything: bad input (an
    :class:`~aeroftc.errors.AeroftcError`, ``ValueError``, ``OSError``, a usage error
    such as an unknown option or a value of the wrong type, or running out of memory)
    prints one ``error:`` line on stderr and exits 2; an unexpected exception prints one
    ``error: internal error ...`` line and exits 3; Ctrl-C exits 130.  Python warnings
    raised while a command runs are printed as one ``warning:`` line each.  ``--help``
    and a bare ``aeroftc`` still print the help.
    """

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             windows_expand_args: bool = True, **extra: Any) -> Any:
        from typer._click.exceptions import ClickException, NoArgsIsHelpError

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                words = [a for a in (sys.argv[1:] if args is None else list(args))
                         if not str(a).startswith("-")][:1]
                _busy.append(Busy(_spinner_console, f"aeroftc {' '.join(map(str, words))}: working…"
                                  ).start())
                rv = super().main(args=args, prog_name=prog_name, complete_var=complete_var,
                                  standalone_mode=False,
                                  windows_expand_args=windows_expand_args, **extra)
            except NoArgsIsHelpError as exc:
                exc.show()
                code = exc.exit_code
            except ClickException as exc:
                ctx = getattr(exc, "ctx", None)
                where = f"; see '{ctx.command_path} --help'" if ctx is not None else ""
                _print_error(f"{exc.format_message().rstrip('.')}{where}")
                code = 2
            except (typer.Abort, KeyboardInterrupt):
                _print_error("interrupted")
                code = 130
            except BaseException as exc:  # noqa: BLE001 - the CLI must never show a traceback
                if isinstance(exc, SystemExit):
                    raise
                code = _report_exception(exc)
            else:
                code = rv if isinstance(rv, int) else 0
        stop_busy()
        if code == 0:
            for w in dict.fromkeys(str(w.message) for w in caught):
                stderr.print(Text(f"warning: {' '.join(w.split())}"), highlight=False,
                             soft_wrap=True)
        if not standalone_mode:
            return code
        sys.exit(code)


def _report_exception(exc: BaseException) -> int:
    """Print ``exc`` as one ``error:`` line; the exit code (2 bad input, 3 internal error)."""
    if isinstance(exc, MemoryError | AeroftcError | ValueError | OSError):
        text = str(exc) or type(exc).__name__
        if isinstance(exc, MemoryError) and not isinstance(exc, AeroftcError):
            text = (f"out of memory ({text}); reduce the problem size (fewer surfaces, "
                    "failures, grid points or steps)")
        _print_error(text)
        return 2
    _print_error(f"internal error ({type(exc).__name__}): {exc}")
    return 3


app = typer.Typer(
    cls=_OneLineErrors,
    name="aeroftc",
    help="Fault-tolerant flight control: reconfiguration after actuator failures and "
         "multi-loop stability by frequency methods.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)



@app.callback()
def _root() -> None:
    """Fault-tolerant flight control: reconfiguration and multi-loop stability."""


# Nothing printed is ever parsed as rich markup or emoji codes: surface, model, loop and
# channel names, paths and values come from the user or from data, and ``[/b]`` or
# ``:smile:`` in a name must print as typed.  Styled output is built with rich.text.Text.
class Busy:
    """A "working…" spinner on stderr while a command computes silently.

    Started by the command group for every subcommand; it appears only after ``delay``
    seconds, only on a terminal, and disappears (``stop``) as soon as the command prints
    anything or opens its own progress bar (:func:`make_progress`), so a long run always
    shows that it is working and short runs and pipes see nothing.
    """

    def __init__(self, console: Console, label: str, delay: float = 1.0) -> None:
        self.console, self.label, self.delay = console, label, delay
        self._lock = threading.Lock()
        self._status: Any = None
        self._stopped = False
        self._timer: threading.Timer | None = None

    def start(self) -> Busy:
        if self.console.is_terminal:
            self._timer = threading.Timer(self.delay, self._show)
            self._timer.daemon = True
            self._timer.start()
        return self

    def _show(self) -> None:
        with self._lock:
            if self._stopped:
                return
            self._status = self.console.status(Text(self.label), spinner="dots")
            self._status.start()

    def stop(self) -> None:
        with self._lock:
            self._stopped = True
            if self._timer is not None:
                self._timer.cancel()
            if self._status is not None:
                self._status.stop()
                self._status = None


_busy: list[Busy] = []


def stop_busy() -> None:
    """Remove the working spinner (before printing or showing a progress bar)."""
    while _busy:
        _busy.pop().stop()


class _Console(Console):
    """A console that never reads markup or emoji codes and clears the spinner first."""

    def print(self, *args: Any, **kwargs: Any) -> None:  # noqa: A003 - rich's name
        stop_busy()
        super().print(*args, **kwargs)


stdout = _Console(markup=False, emoji=False)
stderr = _Console(stderr=True, markup=False, emoji=False)
_spinner_console = Console(stderr=True, markup=False, emoji=False)  # a plain one: see Busy

F = TypeVar("F", bound=Callable[..., Any])


def _print_error(message: str) -> None:
    """One ``error:`` line on stderr (the message's whitespace, newlines included, collapsed)."""
    first = " ".join(str(message).split())
    stderr.print(Text.assemble(("error:", "bold red"), " ", first), highlight=False,
                 soft_wrap=True)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print one error line on stderr and return the Exit to raise."""
    _print_error(message)
    return typer.Exit(code)


def handle_errors(func: F) -> F:
    """Turn library errors into one stderr line and a non-zero exit, never a traceback.

    The command group (:class:`_OneLineErrors`) already does this for every subcommand;
    the decorator lets a command function called directly (not through the app) keep the
    same contract.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit, KeyboardInterrupt):
            raise
        except BaseException as exc:  # noqa: BLE001 - the CLI must never show a traceback
            raise typer.Exit(_report_exception(exc)) from None

    return wrapper  # type: ignore[return-value]  # functools.wraps: the same signature as F


def make_progress(console: Console | None = None, *, spinner: bool = False,
                  transient: bool = False) -> Any:
    """A progress bar whose description is printed as plain text (never markup).

    Use ``progress.add_task(description, total=...)`` and ``progress.update``; the
    description may hold user names.  Defaults to stderr so ``--json`` stdout stays clean.
    """
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    stop_busy()
    cols: list[Any] = [SpinnerColumn()] if spinner else []
    cols += [TextColumn("{task.description}", markup=False), BarColumn(),
             TextColumn("{task.completed}/{task.total}", markup=False), TimeElapsedColumn()]
    return Progress(*cols, console=stderr if console is None else console,
                    transient=transient)


def load_aircraft(path: Path | None) -> Aircraft:
    """The model in ``path`` or the built-in airliner."""
    return airliner() if path is None else load_model(path)


def json_default(obj: object) -> object:
    """JSON encoder fallback: numpy arrays and scalars; non-finite floats become null."""
    if isinstance(obj, np.ndarray):
        return clean_json(obj.tolist())
    if isinstance(obj, np.generic):
        return clean_json(obj.item())
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def clean_json(obj: Any) -> Any:
    """Replace non-finite floats by None so the output is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: clean_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean_json(v) for v in obj]
    if isinstance(obj, np.ndarray | np.generic):
        return clean_json(obj.tolist())
    return obj


def print_json(obj: Any) -> None:
    """Write exactly one strict JSON object on stdout."""
    stop_busy()
    sys.stdout.write(json.dumps(clean_json(obj), default=json_default, allow_nan=False) + "\n")


def refuse_existing(force: bool, **paths: Path | None) -> None:
    """Before any work: stop if an output file exists and ``--overwrite`` was not given
    (``--force`` is its alias).

    Keyword names are the option names with ``_`` for ``-`` (``plot=...`` → ``--plot``).
    """
    for opt, path in paths.items():
        if path is None:
            continue
        name = f"--{opt.replace('_', '-')} {path}"
        if path.is_dir():
            raise fail(f"{name} is a directory; expected a file name")
        if path.exists() and not force:
            raise fail(f"{name}: file exists; pass --overwrite to replace it")
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise fail(f"{name}: the folder {folder} does not exist; create it first")


def save_figure(fig: Any, path: Path, *, force: bool, dpi: int = 120) -> str:
    """Save a matplotlib figure atomically (never a half-written or silently replaced file)."""
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".")
                                               or None),
                 overwrite=force)
    return str(path)


def fmt(x: float | None, digits: int = 5) -> str:
    """Compact number formatting for tables."""
    if x is None:
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, float) and math.isnan(x):
        return "—"
    if x != 0 and abs(x) < 1e-3:
        return f"{x:.1e}"
    return f"{x:.{digits}g}"


ModelOpt = Annotated[Path | None, typer.Option("--model", help="Aircraft model TOML file "
                                                "(default: the built-in airliner of paper 1).")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print exactly one JSON object on stdout.")]


@app.command("reconfigure")
@handle_errors
def reconfigure_cmd(
    fail_: Annotated[str, typer.Option("--fail", help="Failed surfaces, comma-separated names "
                                       "(NAME@F for partial effectiveness F in [0,1]).")],
    model: ModelOpt = None,
    mu_max: Annotated[float | None, typer.Option("--mu-max", help="Admissible power "
                                                 "(default ‖B‖_F).")] = None,
    eps_max: Annotated[float | None, typer.Option("--eps-max", help="Admissible error.")] = None,
    json_out: JsonOpt = False,
    method: Annotated[str, typer.Option("--method", help="tsvd: paper 1's family and selected "
                                        "law (default); front: the least-error law of power "
                                        "mu_max; within-limits: the least-error law that keeps "
                                        "every surface inside its limits over the envelope.")
                      ] = "tsvd",
    envelope: Annotated[float | None, typer.Option("--envelope", help="Command envelope: every "
                                                   "channel anywhere in X times its own limits "
                                                   "(default 1).")] = None,
    failed_envelope: Annotated[float | None, typer.Option(
        "--failed-envelope", help="Fraction of their own limits for the failed channels' "
                                  "commands (default: --envelope).")] = None,
) -> None:
    """Paper 1's family of reconfiguration laws for a failure set, and the selected law."""
    ac = load_aircraft(model)
    failed = parse_fail_option(fail_)
    env = _method_envelope(ac, failed, method, envelope, failed_envelope)
    rec = _reconfigure(ac, failed, mu_max=mu_max, eps_max=eps_max, envelope=env)
    law = _method_law(ac, failed, rec, method, env)
    if json_out:
        print_json({**rec.to_dict(), **_method_json(method, env, law)})
        return
    table = Table(box=box.SIMPLE_HEAD,
                  title=f"{ac.name}: failed {rec.failure.label()} — rank(B_f) = {rec.rank}, "
                        f"μ_max = {rec.mu_max:.5g}")
    for col in ("ξ", "μ = ‖K‖", "ε = ‖B−B_f H‖", "μ ≤ μ_max", "need/limit", "in limits", "note"):
        table.add_column(col, justify="right" if col != "note" else "left", no_wrap=True)
    for s in rec.steps:
        wc = s.worst_case
        note = []
        if s.duplicate_of is not None:
            note.append(f"= ξ={s.duplicate_of}")
        if rec.selected is s:
            note.append("selected")
        table.add_row(
            str(s.xi), fmt(s.mu), fmt(s.eps, 3),
            "yes" if s.admissible else "no",
            "—" if wc is None else fmt(wc.worst_ratio, 3),
            "—" if wc is None else ("yes" if wc.within_limits else "no"),
            ", ".join(note))
    stdout.print(table)
    stdout.print(rec.reason, highlight=False)
    if rec.selected is not None:
        sel = rec.selected
        hf = Table(box=box.SIMPLE_HEAD,
                   title=f"H (ξ = {sel.xi}): row = surface, column k = channel k command",
                   caption="μ = ‖K‖_F (power), ε = ‖B − B_f H‖_F (error), need/lim = worst-case "
                           "deflection over the command envelope / limit")
        hf.add_column("surface")
        for k in range(len(rec.surfaces)):
            hf.add_column(str(k), justify="right")
        for k, (name, row) in enumerate(zip(rec.surfaces, sel.H, strict=True)):
            hf.add_row(f"{k} {name}", *[f"{v:.4g}" if abs(v) > 1e-12 else "0" for v in row])
        stdout.print(hf)
    if law is not None:
        _print_method_law(method, rec, law)


def parse_fail_option(text: str) -> object:
    """``"a,b"`` → names; ``"a@0.5,b"`` → a {name: effectiveness} mapping."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise AeroftcError(f"--fail {text!r} names no surface; expected e.g. --fail stabilizer")
    if not any("@" in t for t in items):
        return items
    out: dict[str, float] = {}
    for t in items:
        name, _, val = t.partition("@")
        if name in out:
            raise AeroftcError(f"--fail names {name!r} twice; name each surface once")
        try:
            out[name] = float(val) if val else 0.0
        except ValueError:
            raise AeroftcError(f"--fail item {t!r}: effectiveness {val!r} is not a number; "
                               "expected NAME or NAME@F with F in [0, 1]") from None
    return out


@app.command("demo")
@handle_errors
def demo_cmd(
    out_text: Annotated[str, typer.Option("--out", help="Report directory (index.html, "
                                          "report.json, figures/, data/).")] = "aeroftc-report",
    force: Annotated[bool, typer.Option("--overwrite", "--force", help="Replace an existing report "
                                        "directory.")] = False,
    model: ModelOpt = None,
    fail_: Annotated[str | None, typer.Option(
        "--fail", help="Failed surfaces, comma-separated (NAME@F for partial effectiveness); "
        "default: stabilizer, paper 1's example. Required with --model.")] = None,
    loop: Annotated[Path | None, typer.Option(
        "--loop", help="Loop file (TOML) for the stability sections; default with the "
        "built-in airliner: paper 2's lateral loop. Without it, a --model report skips "
        "them.")] = None,
    svg: Annotated[bool, typer.Option("--svg", help="Also write every figure as SVG beside "
                                      "its PNG (about 40 % more time).")] = False,
) -> None:
    """Run everything on one aircraft and write a readable report beside the papers' numbers."""
    from .report import SECTIONS, build_report, write_report
    from .report._write import check_output_dir

    if not out_text.strip():
        raise fail(f"--out {out_text!r} is empty; expected a directory name, e.g. "
                   "--out aeroftc-report")
    out = Path(out_text)
    if model is not None and fail_ is None:
        raise fail("--model needs --fail NAMES (which surfaces failed on your aircraft), e.g. "
                   "--model my.toml --fail rudder")
    check_output_dir(out, force)            # refuse early, before minutes of work
    ac = None if model is None else load_model(model)
    failed = "stabilizer" if fail_ is None else parse_fail_option(fail_)
    lp = None
    if loop is not None:
        from .loop import load_loop

        lp = load_loop(loop)
    progress = make_progress(stdout, spinner=True)
    done: list[str] = []

    def on_step(event: str, spec: Any, sec: Any) -> None:
        if event == "start":
            progress.update(task, description=f"{spec.title}…")
        else:
            progress.advance(task)
            mark = "skipped" if sec.skipped else f"{sec.seconds:.1f} s"
            done.append(spec.id)
            progress.console.print(Text.assemble("  ", ("✓", "green"), f" {spec.title} ({mark})"),
                                   highlight=False)

    try:
        with progress:
            task = progress.add_task("starting…", total=len(SECTIONS) + 1)
            report = build_report(ac, failed, lp, on_step=on_step, _draw=True)  # drawn as built
            progress.update(task, description="writing the report…")
            files = write_report(report, out, overwrite=force, svg=svg)
            progress.advance(task)
            progress.update(task, description="done")
    except KeyboardInterrupt:
        raise fail(f"interrupted: {out} was not written (or was left as it was)",
                   code=130) from None
    table = Table(title=report.title)
    table.add_column("section")
    table.add_column("result", overflow="fold")
    table.add_column("s", justify="right")
    for sec in report.sections:
        table.add_row(sec.title, "skipped: " + sec.skipped if sec.skipped else sec.summary,
                      f"{sec.seconds:.1f}")
    stdout.print(table)
    stdout.print(f"Report: {files.html}", highlight=False, soft_wrap=True)
    stdout.print(f"Numbers: {files.json} and {len(files.csv)} CSV files in "
                 f"{files.directory / 'data'}; figures in {files.directory / 'figures'}",
                 highlight=False, soft_wrap=True)


SIMULATE_HELP = """Simulate the aircraft under pilot commands with actuator limits (paper 1, Fig. 2).

The linear part advances exactly (zero-order hold); position limits always, rate limits and actuator lags when the model has them. Prints per surface the peak demand over its limit and the time spent on a limit. Without --fail: the healthy aircraft.

SPEC (--command): comma-separated items CHANNEL:KIND:ARGS\\[@T0]; angles in deg, times in s, T0 = start time (default 0); several items on one channel add up:

  CHANNEL:step:A@T0          A from T0 on, e.g. stabilizer:step:-5@1

  CHANNEL:pulse:A:W@T0       A during W s

  CHANNEL:doublet:A:W@T0     +A for W s, then -A for W s

  CHANNEL:ramp:A:T@T0        0 to A linearly over T s, then held

  CHANNEL:sine:A:F\\[:D]@T0    A sin(2 pi F (t - T0)), F in Hz, for D s (default: to the end)

  CHANNEL:table:FILE         CSV of time,deg rows (linear interpolation, ends held)

  csv:FILE                   CSV with header t,CHANNEL,... (every column a table)

Example: aeroftc simulate --fail stabilizer --reconfig selected --command stabilizer:step:-7.5@1 --t-final 20 --plot run.png
"""  # noqa: E501 - help paragraphs are single lines so the terminal wraps them


@app.command("simulate", help=SIMULATE_HELP)
@handle_errors
def simulate_cmd(
    command: Annotated[list[str], typer.Option(
        "--command", "-c", help="Pilot command SPEC (syntax above); repeat or comma-separate "
        "for several channels.")],
    model: ModelOpt = None,
    fail_: Annotated[str | None, typer.Option(
        "--fail", help="Failed surfaces, comma-separated (NAME@F for partial effectiveness "
        "F in [0,1]); default none (the healthy aircraft).")] = None,
    reconfig: Annotated[str, typer.Option(
        "--reconfig", help="Reconfiguration law: none (the failed aircraft as is), pinv "
        "(paper 1's pseudo-inverse, xi=0), selected (first admissible law), or xi=N.")] = "none",
    t_final: Annotated[float, typer.Option("--t-final", help="End time (s).")] = 20.0,
    dt: Annotated[float | None, typer.Option("--dt", help="Step (s); default 0.01.")] = None,
    csv_out: Annotated[Path | None, typer.Option(
        "--csv", help="Write the time histories to this CSV file.")] = None,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="Save a figure of states and deflections (PNG, PDF or SVG).")] = None,
    force: Annotated[bool, typer.Option(
        "--overwrite", "--force", help="Replace existing --csv / --plot files.")] = False,
    json_out: JsonOpt = False,
    nonlinear: Annotated[bool, typer.Option(
        "--nonlinear", help="Fly the JSBSim model the --model file was made from (aeroftc "
        "model --jsbsim) instead of the linear model.")] = False,
) -> None:
    from .simulation import simulate as _simulate

    refuse_existing(force, csv=csv_out, plot=plot)
    if plot is not None and plot.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise fail(f"--plot {plot}: unknown figure type {plot.suffix!r}; expected a file "
                   "name ending in .png, .pdf or .svg")
    law = reconfig.strip().lower()
    if law not in ("none", "pinv", "selected") and not law.startswith("xi="):
        raise fail(f"--reconfig {reconfig!r} is unknown; expected none, pinv, selected or xi=N")
    ac = load_aircraft(model)
    failed = None if fail_ is None else parse_fail_option(fail_)
    flown = _law_flown(ac, failed, law)
    res = _simulate(ac, command, failed=failed, H=law, t_final=t_final, dt=dt,
                    label=("healthy" if failed is None else
                           f"{fail_} failed, reconfig {law}"),
                    engine="jsbsim" if nonlinear else "linear")
    written: dict[str, str] = {}
    if csv_out is not None:
        written["csv"] = str(res.to_csv(csv_out, overwrite=force))
    if plot is not None:
        from .plots import plot_simulation

        save_figure(plot_simulation(res), plot, force=force, dpi=110)
        written["plot"] = str(plot)
    if json_out:
        d = res.to_dict(series=False)
        d["command"] = ",".join(command)
        d["reconfig"] = law
        d["peaks"] = {n: float(np.max(np.abs(res.states[:, k])))
                      for k, n in enumerate(res.state_names)}
        d["files"] = written
        if flown is not None:
            d["law"] = flown
        print_json(d)
        return
    table = Table(title=f"{ac.name}: {res.label} — {','.join(command)}, "
                        f"{res.time[-1]:g} s at dt = {res.dt:g} s",
                  caption="demand/limit > 1: asked past the stop (inf: past a limit of 0); "
                          "surfaces never moved are not listed")
    rated = ac.rate_limits_deg_s is not None
    cols = ["surface", "limits (deg)", "demand (deg)", "demand/limit", "on limit (s)"]
    for col in cols + (["rate-limited (s)"] if rated else []):
        table.add_column(col, justify="left" if col == "surface" else "right",
                         no_wrap=col == "surface")
    for u in res.limit_use:
        if max(abs(u.max_demand_deg), abs(u.min_demand_deg)) < 1e-9:
            continue
        row = [u.surface, f"{fmt(u.lower_deg, 4)} … {fmt(u.upper_deg, 4)}",
               f"{fmt(u.min_demand_deg, 4)} … {fmt(u.max_demand_deg, 4)}",
               fmt(u.peak_ratio, 4), fmt(u.time_on_limit_s, 4)]
        table.add_row(*row, *([fmt(u.time_rate_limited_s, 4)] if rated else []))
    stdout.print(table)

    def peak(k: int) -> str:
        v = float(np.max(np.abs(res.states[:, k])))
        return fmt(v if v > 1e-9 else 0.0, 4)

    peaks = ", ".join(f"{n} {peak(k)}" for k, n in enumerate(res.state_names))
    stdout.print(f"peak |state|: {peaks}", highlight=False, soft_wrap=True)
    stdout.print("all surfaces inside their limits" if res.within_limits else
                 "some surface was asked past a limit", highlight=False)
    if flown is not None:
        stdout.print(flown["note"], highlight=False, soft_wrap=True)
    for key, path in written.items():
        stdout.print(f"{key}: {path}", highlight=False, soft_wrap=True)


# ---------------------------------------------------------------------------
# aeroftc model: linear models of JSBSim aircraft (issue 14)
# ---------------------------------------------------------------------------
@app.command("model")
@handle_errors
def model_cmd(
    jsbsim_name: Annotated[str, typer.Option(
        "--jsbsim", help="JSBSim aircraft to trim and linearise (737, MD11, f15, ...).")],
    altitude: Annotated[float, typer.Option("--altitude", help="Altitude (ft).")],
    mach: Annotated[float | None, typer.Option("--mach", help="Trim Mach number.")] = None,
    kcas: Annotated[float | None, typer.Option(
        "--kcas", help="Trim calibrated airspeed (kt), instead of --mach.")] = None,
    gamma: Annotated[float, typer.Option("--gamma", help="Flight-path angle (deg).")] = 0.0,
    flaps: Annotated[float | None, typer.Option("--flaps", help="Flap command 0..1.")] = None,
    augmented: Annotated[bool, typer.Option(
        "--augmented/--bare", help="With the model's own FCS feedback (e.g. the 737's yaw "
        "damper) or the bare airframe (default).")] = False,
    effectors: Annotated[str | None, typer.Option(
        "--effectors", help="Keep only these effectors, comma-separated.")] = None,
    aircraft_dir: Annotated[Path | None, typer.Option(
        "--aircraft-dir", help="A JSBSim aircraft directory of your own.")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Write the model TOML file (every --model option reads it).")] = None,
    force: Annotated[bool, typer.Option("--overwrite", "--force",
                                        help="Replace an existing --out file.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Trim a JSBSim aircraft and linearise it per effector; a summary, or a model file."""
    from .jsbsim_model import effector_units, from_jsbsim, jsbsim_condition
    from .model import save_model
    from .modes import flight_modes

    refuse_existing(force, out=out)
    ac = from_jsbsim(jsbsim_name, altitude_ft=altitude, mach=mach, kcas=kcas,
                     gamma_deg=gamma, flaps=flaps, augmented=augmented,
                     effectors=None if effectors is None else effectors.split(","),
                     aircraft_dir=aircraft_dir)
    written = None if out is None else str(save_model(ac, out, overwrite=force))
    modes = flight_modes(ac)
    cond = jsbsim_condition(ac)
    if json_out:
        print_json({"model": ac.to_dict(), "condition": cond.to_dict() if cond else None,
                    "modes": modes.to_dict(), "file": written})
        return
    if written is not None:
        stdout.print(f"{ac.name}: {len(ac.surfaces)} effectors, {ac.n_states} states; "
                     f"model: {written}", highlight=False, soft_wrap=True, markup=False)
        return
    stdout.print(ac.source.split("; aeroftc.jsbsim=")[0], highlight=False, soft_wrap=True,
                 markup=False)
    mt = Table(title="modes (from the eigenvectors of A)", box=box.SIMPLE)
    for col in ("mode", "eigenvalue (1/s)", "ωn (rad/s)", "ζ", "τ or period (s)"):
        mt.add_column(col, justify="left" if col == "mode" else "right")
    for row in modes.rows():
        mt.add_row(*row)
    stdout.print(mt)
    et = Table(title="effectors: travel around trim, rate, lag; B rows q, p, r per unit",
               box=box.SIMPLE)
    for col in ("effector", "limits", "rate (/s)", "lag (s)", "q'", "p'", "r'"):
        et.add_column(col, justify="left" if col == "effector" else "right")
    rq, rp, rr = (ac.state_index(s) for s in ("q", "p", "r"))
    units = effector_units(ac)

    def small(x: float, digits: int) -> str:  # finite-difference noise around an exact 0
        return fmt(float(x) if abs(x) > 1e-9 else 0.0, digits)

    for k, name in enumerate(ac.surfaces):
        unit = units.get(name, "")
        tau = 0.0 if ac.time_constants_s is None else float(ac.time_constants_s[k])
        rate = math.inf if ac.rate_limits_deg_s is None else float(ac.rate_limits_deg_s[k])
        et.add_row(name, f"{small(ac.lower_deg[k], 4)} … {small(ac.upper_deg[k], 4)} {unit}",
                   fmt(rate, 4), fmt(tau, 3), small(ac.B[rq, k], 3),
                   small(ac.B[rp, k], 3), small(ac.B[rr, k], 3))
    stdout.print(et)
    stdout.print("states: V (m/s), alpha, theta, beta, phi (deg), q, p, r (deg/s), increments "
                 "from trim", highlight=False, soft_wrap=True)


def _law_flown(ac: Aircraft, failed: object, law: str) -> dict[str, Any] | None:
    """Which law ``simulate --reconfig`` flies and how much of the failure it compensates.

    ``ε / ‖B − B_f‖_F`` is the share of the failed surfaces' effect left uncompensated
    (0 = fully compensated, 1 = as if not reconfigured).  None for ``--reconfig none``.
    """
    if failed is None or law == "none":
        return None
    from .failures import parse_failures

    fl = parse_failures(failed, ac.surfaces or ())
    if not fl.failed:
        return None
    rec = _reconfigure(ac, fl)
    if law == "selected":
        if rec.selected is None:
            raise AeroftcError(f"--reconfig selected: this failure is not compensable "
                               f"({rec.reason}); nothing was flown. Fly --reconfig pinv (paper "
                               f"1's pseudo-inverse) or --reconfig xi=N with N in "
                               f"0..{len(rec.steps) - 1} instead")
        step = rec.selected
        how = "the selected law (the first with μ ≤ μ_max)"
    elif law == "pinv":
        step, how = rec.steps[0], "paper 1's pseudo-inverse law"
    else:
        try:
            xi = int(law[3:])
        except ValueError:
            return None  # the library explains the bad xi=N
        if not 0 <= xi < len(rec.steps):
            return None
        step, how = rec.steps[xi], "the requested law"
    dB = float(np.linalg.norm(ac.B * (1.0 - fl.effectiveness)))
    share = step.eps / dB if dB > 0 else 0.0
    verdict = ("compensated" if share < 1e-6 else
               f"{100 * share:.3g} % of the failed surfaces' effect is left uncompensated")
    return {"flown": f"xi={step.xi}", "xi": step.xi, "mu": step.mu, "eps": step.eps,
            "delta_B": dB, "uncompensated_share": share,
            "note": f"flown: ξ = {step.xi}, {how}; μ = {step.mu:.4g}, ε = {step.eps:.4g} of "
                    f"‖B − B_f‖ = {dB:.4g}: {verdict}"}


RECONFIGURE_METHODS = ("tsvd", "front", "within-limits")


def _method_envelope(ac: Aircraft, failed: object, method: str, envelope: float | None,
                     failed_envelope: float | None) -> object:
    """The command box of ``reconfigure --envelope/--failed-envelope`` (None: the default)."""
    if method not in RECONFIGURE_METHODS:
        raise AeroftcError(f"--method {method!r} is unknown; expected one of "
                           f"{', '.join(RECONFIGURE_METHODS)}")
    if envelope is None and failed_envelope is None:
        return None
    from .constrained import failure_envelope

    healthy = 1.0 if envelope is None else envelope
    return failure_envelope(ac, failed, healthy,
                            failed_fraction=healthy if failed_envelope is None else failed_envelope)


def _method_law(ac: Aircraft, failed: object, rec: Any, method: str, env: object) -> Any:
    """The law of ``--method front`` (power mu_max) or ``within-limits``; None for tsvd."""
    if method == "front":
        from .front import pareto_front

        return pareto_front(ac, failed, envelope=env).at_power(rec.mu_max)
    if method == "within-limits":
        from .constrained import reconfigure_within_limits

        return reconfigure_within_limits(ac, failed, envelope=1.0 if env is None else env)
    return None


def _method_json(method: str, env: object, law: Any) -> dict[str, Any]:
    """Keys added to ``reconfigure --json`` (the paper-1 keys are kept unchanged)."""
    out: dict[str, Any] = {"method": method}
    if law is None:
        return out
    wc = law.worst_case
    d: dict[str, Any] = {"mu": law.mu, "eps": law.eps, "H": law.H.tolist()}
    if wc is not None:
        d.update(within_limits=wc.within_limits, worst_case_ratio=wc.worst_ratio,
                 worst_case_max_deg=wc.max_deg.tolist(), worst_case_min_deg=wc.min_deg.tolist())
    if method == "front":
        d.update(lam=law.lam, active=law.active)
    else:
        d.update(law.to_dict())
    out["law"] = d
    return out


def _print_method_law(method: str, rec: Any, law: Any) -> None:
    wc = law.worst_case
    what = (f"front law at power μ_max = {rec.mu_max:.5g} (λ = {law.lam:.4g})" if method == "front"
            else f"least-error law inside the limits ({law.solver}, {law.status})")
    stdout.print(f"{what}: μ = {law.mu:.5g}, ε = {law.eps:.4g}"
                 + ("" if wc is None else f", need/limit = {fmt(wc.worst_ratio, 4)}, "
                    f"in limits: {'yes' if wc.within_limits else 'no'}"), highlight=False)
    hf = Table(box=box.SIMPLE_HEAD, title=f"H ({method}): row = surface, column k = channel k")
    hf.add_column("surface")
    for k in range(len(rec.surfaces)):
        hf.add_column(str(k), justify="right")
    for k, (name, row) in enumerate(zip(rec.surfaces, law.H, strict=True)):
        hf.add_row(f"{k} {name}", *[f"{v:.4g}" if abs(v) > 1e-12 else "0" for v in row])
    stdout.print(hf)


@app.command("margins")
@handle_errors
def margins_cmd(
    loop: Annotated[Path | None, typer.Option(
        "--loop", help="Loop file (TOML, see aeroftc.load_loop); default: paper 2's lateral "
        "loop (aeroftc.lateral_example).")] = None,
    at: Annotated[str, typer.Option("--at", help="Where the perturbations sit: input, output "
                                    "or both.")] = "input",
    skew: Annotated[float, typer.Option("--skew", help="Disk skew σ: 0 balanced, 1 gain "
                                        "increase (S), -1 (T).")] = 0.0,
    json_out: JsonOpt = False,
) -> None:
    """Disk margins (Seiler, Packard & Gahinet 2020): each loop alone and all simultaneously."""
    from .loop import lateral_example, load_loop
    from .margins import disk_margins

    if not -1.0 <= skew <= 1.0:
        raise fail(f"--skew {skew:g} is outside the documented range; expected a number in "
                   "[-1, 1] (0 balanced, 1 gain increase only S, -1 T)")
    lp = lateral_example() if loop is None else load_loop(loop)
    dm = disk_margins(lp, at=at, skew=skew)
    if json_out:
        print_json(dm.to_dict())
        return
    table = Table(box=box.SIMPLE_HEAD, title=f"Disk margins of {lp.name} at the {at} "
                  f"(skew σ = {skew:g})" + ("" if dm.stable else " — NOMINAL LOOP UNSTABLE"),
                  caption="α: guaranteed disk margin (1/μ upper bound); α⁺: a destabilising "
                          "perturbation of this size exists (1/μ lower bound)")
    for col in ("kind", "channels", "α", "α⁺", "gain range", "±phase (deg)", "ω (rad/s)"):
        table.add_column(col, justify="left" if col in ("kind", "channels") else "right",
                         no_wrap=col == "kind")
    for r in dm.rows():
        kind = "one at a time" if r["kind"] == "loop-at-a-time" else "all at once"
        table.add_row(kind, r["channels"], fmt(r["alpha"], 4), fmt(r["alpha_upper"], 4),
                      f"[{fmt(r['gain_min'], 4)}, {fmt(r['gain_max'], 4)}]",
                      fmt(r["phase_margin_deg"], 4), fmt(r["frequency"], 4))
    stdout.print(table)


def _short_reason(reason: str) -> str:
    if "every surface" in reason:
        return "all surfaces failed"
    if "no effectiveness" in reason:
        return "rank(B_f) = 0"
    if "no law has power" in reason:
        return "μ > μ_max for every ξ"
    return "ε > ε_max within μ_max"


@app.command("coverage")
@handle_errors
def coverage_cmd(
    model: ModelOpt = None,
    max_failures: Annotated[int, typer.Option("--max-failures", help="Largest number of "
                                              "simultaneously failed surfaces.")] = 2,
    mu_max: Annotated[float | None, typer.Option("--mu-max", help="Admissible power "
                                                 "(default ‖B‖_F).")] = None,
    eps_max: Annotated[float | None, typer.Option("--eps-max", help="Admissible error "
                                                  "(absolute).")] = None,
    eps_max_rel: Annotated[float | None, typer.Option(
        "--eps-max-rel", help="Admissible error as a fraction of each set's ‖ΔB‖_F.")] = None,
    with_law: Annotated[bool, typer.Option(
        "--with-controller", help="Close every reconfigured aircraft with "
        "aeroftc.airliner_controller() and report stability and the multiloop disk margin "
        "(about a second per set).")] = False,
    csv_out: Annotated[Path | None, typer.Option("--csv", help="Write the table as CSV.")] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the heat map (PNG/SVG/PDF) "
                                              "of single and double failures.")] = None,
    value: Annotated[str, typer.Option("--value", help="Heat-map colour: worst_ratio, mu or "
                                       "eps.")] = "worst_ratio",
    max_memory: Annotated[float | None, typer.Option(
        "--max-memory", help="Refuse a run whose estimated memory exceeds this many GiB "
        "(default 4; the estimate is printed with the refusal).")] = None,
    force: Annotated[bool, typer.Option("--overwrite", "--force",
                                        help="Replace existing --csv / --plot files.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Reconfigure every combination of up to K failed surfaces: compensable? within limits?"""
    from .coverage import coverage

    refuse_existing(force, csv=csv_out, plot=plot)
    if value not in ("worst_ratio", "mu", "eps"):
        raise fail(f"--value {value!r}; expected worst_ratio, mu or eps")
    if max_memory is not None and not (0 < max_memory < 2.0**40):
        raise fail(f"--max-memory {max_memory!r}; expected a positive number of GiB (e.g. 8)")
    ac = load_aircraft(model)
    controller = None
    if with_law:
        from .closed_loop import airliner_controller

        try:
            controller = airliner_controller(ac)
        except AeroftcError as exc:
            raise fail(f"--with-controller: {exc}. --with-controller closes the built-in "
                       "airliner's controller, so the model needs the airliner's outputs and "
                       "surface names; run coverage without --with-controller, or close your "
                       "own in Python with aeroftc.coverage(model, k, "
                       "controller=aeroftc.Controller(...))") from None
    # a bar on a terminal only (rich's transient bar leaves a blank line on a pipe)
    progress = make_progress(stderr, transient=True) if stderr.is_terminal else None
    with progress or contextlib.nullcontext():
        task = None if progress is None else progress.add_task("reconfiguring the failure sets",
                                                               total=None)
        loops: list[bool] = []

        def step(done: int, total: int) -> None:
            if progress is None:
                return
            progress.update(task, completed=done, total=total)
            if controller is not None and not loops and done == total:   # then the loops
                loops.append(True)
                progress.update(task, description="closing the loops", completed=0, total=None)

        cov = coverage(ac, max_failures, mu_max=mu_max, eps_max=eps_max,
                       eps_max_rel=eps_max_rel, controller=controller, progress=step,
                       max_memory=None if max_memory is None else max_memory * 2**30)
    written: dict[str, str] = {}
    if csv_out is not None:
        cov.to_csv(csv_out, overwrite=force)
        written["csv"] = str(csv_out)
    if plot is not None:
        from .plots import plot_coverage

        written["plot"] = save_figure(plot_coverage(cov, value=value), plot, force=force)
    if json_out:
        d = cov.to_dict()
        d["written"] = written
        print_json(d)
        return
    table = Table(box=box.SIMPLE_HEAD, title=f"{ac.name}: {len(cov)} failure sets "
                  f"(up to {cov.max_failures} surfaces), μ_max = {cov.mu_max:.4g}")
    cols = ["failed", "rank", "ξ", "μ", "ε", "need/lim", "in lims"]
    if controller is not None:
        cols += ["stable", "α disk"]
    cols.append("note")
    for c in cols:
        table.add_column(c, justify="left" if c in ("failed", "note") else "right",
                         no_wrap=c == "failed")
    for e in cov.entries:
        row = ["+".join(e.failed), str(e.rank),
               "—" if e.selected_xi is None else str(e.selected_xi), fmt(e.mu, 4),
               fmt(e.eps, 3), fmt(e.worst_case_ratio, 3),
               "—" if e.within_limits is None else ("yes" if e.within_limits else "no")]
        if controller is not None:
            row += ["—" if e.stable is None else ("yes" if e.stable else "NO"),
                    fmt(e.disk_margin, 3)]
        row.append("" if e.compensable else _short_reason(e.reason))
        table.add_row(*row)
    stdout.print(table)
    s = cov.summary()
    parts = [f"{k} failed: {s[f'{k}_compensable']}/{s[f'{k}_sets']} compensable, "
             f"{s[f'{k}_within_limits']} within limits"
             + (f", {s[f'{k}_stable']} stable" if controller is not None else "")
             for k in range(1, cov.max_failures + 1)]
    stdout.print("; ".join(parts), highlight=False)
    for key, path in written.items():
        stdout.print(f"{key}: {path}", highlight=False)


def _gain_range(text: str, opt: str) -> tuple[float, float]:
    """``"LO:HI"`` → (lo, hi)."""
    lo, sep, hi = text.partition(":")
    try:
        if not sep:
            raise ValueError
        out = (float(lo), float(hi))
    except ValueError:
        raise AeroftcError(f"{opt} {text!r}: expected LO:HI with two numbers, "
                           f"e.g. {opt} 0:8") from None
    if not (math.isfinite(out[0]) and math.isfinite(out[1]) and out[0] < out[1]):
        raise AeroftcError(f"{opt} {text!r}: expected finite LO < HI, e.g. {opt} 0:8")
    return out


@app.command("region")
@handle_errors
def region_cmd(
    k1: Annotated[str, typer.Option("--k1", help="Range LO:HI of the first channel's gain "
                                    "(x axis).")],
    k2: Annotated[str, typer.Option("--k2", help="Range LO:HI of the second channel's gain.")],
    loop: Annotated[Path | None, typer.Option(
        "--loop", help="Loop file (TOML, see aeroftc.load_loop); default: paper 2's lateral "
        "loop (aeroftc.lateral_example).")] = None,
    channels: Annotated[str | None, typer.Option(
        "--channels", help="The two scaled channels, NAME,NAME or I,J (default the first "
                           "two).")] = None,
    n: Annotated[int, typer.Option("--n", help="Grid points per axis.")] = 201,
    methods: Annotated[str, typer.Option(
        "--methods", help="Paper 2's methods to run besides the exact D-decomposition: "
                          "none, all, or a comma list of loop_at_a_time, return_difference, "
                          "characteristic_loci, poles.")] = "none",
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the domain figure "
                                              "(paper 2, Fig. 3) to this file.")] = None,
    force: Annotated[bool, typer.Option("--overwrite", "--force", help="Replace an existing --plot "
                                        "file.")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Stability domain in the plane of two channel gains (paper 2, Fig. 3), exact."""
    from .loop import lateral_example, load_loop
    from .regions import METHODS, stability_region

    refuse_existing(force, plot=plot)
    r1, r2 = _gain_range(k1, "--k1"), _gain_range(k2, "--k2")
    lp = lateral_example() if loop is None else load_loop(loop)
    chans: list[int | str] = [0, 1]
    if channels is not None:
        items = [c.strip() for c in channels.split(",") if c.strip()]
        if len(items) != 2:
            raise AeroftcError(f"--channels {channels!r}: expected two channels NAME,NAME or "
                               f"I,J from {list(lp.channel_names)}")
        chans = [int(c) if c.lstrip("-").isdigit() else c for c in items]
    mtext = methods.strip().lower()
    mlist = [] if mtext == "none" else list(METHODS) if mtext == "all" else \
        [m.strip() for m in mtext.split(",") if m.strip()]
    reg = stability_region(lp, k1=r1, k2=r2, channels=tuple(chans), n=n, methods=mlist)
    written: dict[str, str] = {}
    if plot is not None:
        from .plots import plot_stability_region

        written["plot"] = save_figure(plot_stability_region(reg), plot, force=force)
    if json_out:
        d = reg.to_dict()
        d["loop"] = lp.name
        d["written"] = written
        print_json(d)
        return
    c1, c2 = reg.channel_names
    stdout.print(f"{lp.name}: gains of {c1} in [{r1[0]:g}, {r1[1]:g}] × {c2} in "
                 f"[{r2[0]:g}, {r2[1]:g}], {reg.k1.size} × {reg.k2.size} grid — "
                 f"{100 * reg.stable.mean():.1f} % stable, {reg.n_regions} regions, "
                 f"{reg.seconds:.3g} s", highlight=False)
    if reg.note:
        stdout.print(f"note: {reg.note}", highlight=False, soft_wrap=True)
    table = Table(box=box.SIMPLE_HEAD, title="Boundary curves (exact D-decomposition)")
    for col in ("kind", "points", f"{c1} range", f"{c2} range", "ω range (rad/s)"):
        table.add_column(col, justify="left" if col == "kind" else "right")
    def span(x: np.ndarray) -> str:
        return f"[{fmt(float(x.min()) + 0.0, 4)}, {fmt(float(x.max()) + 0.0, 4)}]"

    for c in reg.boundary:
        table.add_row(c.kind, str(c.k1.size), span(c.k1), span(c.k2), span(c.omega))
    stdout.print(table)
    if reg.methods:
        mt = Table(box=box.SIMPLE_HEAD, title="Paper 2's methods on the same grid",
                   caption="disagree: grid points farther than one cell from the exact "
                           "boundary where the method's verdict differs")
        for col in ("method", "stable %", "disagree", "time (s)"):
            mt.add_column(col, justify="left" if col == "method" else "right")
        for name, dom in reg.methods.items():
            mt.add_row(name, f"{100 * dom.stable.mean():.1f}",
                       str(reg.disagreement(name)),
                       f"{dom.seconds:.3g}")
        stdout.print(mt)
        for name, dom in reg.methods.items():
            if dom.note:
                stdout.print(f"note ({name}): {dom.note}", highlight=False, soft_wrap=True)
    from .stability import classify

    nominal = classify(lp, "poles").verdict
    stdout.print(f"nominal gains (1, 1): {'UNSTABLE' if nominal == 'unstable' else nominal} "
                 "(closed-loop poles)", highlight=False)
    for key, path in written.items():
        stdout.print(f"{key}: {path}", highlight=False)


def _parse_gains(text: str, n: int, names: tuple[str, ...]) -> list[float]:
    """``"1.5,0.8"`` → one gain per channel."""
    items = [s.strip() for s in text.split(",") if s.strip()]
    try:
        vals = [float(s) for s in items]
    except ValueError:
        raise AeroftcError(f"--gains {text!r}: expected {n} comma-separated numbers, one per "
                           f"channel {list(names)}, e.g. --gains {','.join(['1'] * n)}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise AeroftcError(f"--gains {text!r}: expected {n} finite numbers, one per channel "
                           f"{list(names)}")
    return vals


@app.command("stability")
@handle_errors
def stability_cmd(
    loop: Annotated[Path | None, typer.Option(
        "--loop", help="Loop file (TOML, see aeroftc.load_loop); default: paper 2's lateral "
        "loop (aeroftc.lateral_example).")] = None,
    gains: Annotated[str | None, typer.Option(
        "--gains", help="Channel gains, one per channel in order (lateral loop: "
                        "R_RUDDER,R_AILERON).")] = None,
    json_out: JsonOpt = False,
) -> None:
    """Paper 2's methods on a multi-loop system: loop-at-a-time margins and every verdict."""
    from .loop import lateral_example, load_loop
    from .stability import (
        METHODS,
        characteristic_loci,
        classify,
        closed_loop_poles,
        loop_margins,
        output_cut,
        return_difference,
    )

    lp = lateral_example() if loop is None else load_loop(loop)
    if gains is not None:
        lp = lp.with_gains(_parse_gains(gains, lp.n_channels, lp.channel_names))
    mg = loop_margins(lp)
    rd = return_difference(lp)
    cl = characteristic_loci(lp)
    oc = output_cut(lp)
    poles = closed_loop_poles(lp)
    # the shared classification (stable / marginal / unstable), one per method
    classes = {m: classify(lp, m) for m in METHODS}
    verdicts = {m: c.stable for m, c in classes.items()}
    warnings = list(dict.fromkeys([*mg.warnings, *rd.warnings, *cl.warnings, *oc.warnings]))
    if json_out:
        print_json({
            "loop": lp.name, "channels": list(lp.channel_names), "gains": lp.gains.tolist(),
            "delay_s": lp.delay.tolist(), "dt": lp.dt, "verdicts": verdicts,
            "classification": {m: c.verdict for m, c in classes.items()},
            "agree": len({c.verdict for c in classes.values()}) == 1,
            "margins": mg.to_dict()["channels"],
            "return_difference": rd.to_dict(), "characteristic_loci": cl.to_dict(),
            "output_cut": oc.to_dict(),
            "closed_loop_poles": [[p.real, p.imag] for p in poles],
            "warnings": warnings})
        return
    kind = "continuous" if lp.dt is None else f"discrete T0 = {lp.dt:g} s"
    gtxt = ", ".join(f"{n}={g:g}" for n, g in zip(lp.channel_names, lp.gains, strict=True))
    table = Table(title=f"{lp.name}: {lp.n_channels} loops ({kind}), gains {gtxt}",
                  caption="each loop broken at its plant input, the others closed "
                          "(paper 2, eqs. 7, 9-12); GM = smallest upward gain factor, "
                          "GM↓ = largest downward one")
    for col in ("loop", "GM", "at ω", "GM↓", "PM (deg)", "at ω", "DM (s)", "|1+l| min",
                "stable"):
        table.add_column(col, justify="left" if col == "loop" else "right")
    for c in mg:
        table.add_row(c.name, fmt(c.gain_margin, 4), fmt(c.gain_margin_frequency, 4),
                      fmt(c.lower_gain_margin, 4), fmt(c.phase_margin_deg, 4),
                      fmt(c.phase_margin_frequency, 4), fmt(c.delay_margin_s, 4),
                      fmt(c.stability_margin, 4), "yes" if c.stable else "no")
    stdout.print(table)
    vt = Table(title="Verdicts (every method must agree)")
    for col in ("method", "verdict", "detail"):
        vt.add_column(col)
    lead = poles[np.argmax(np.abs(poles) if lp.is_discrete else poles.real)] \
        if poles.size else None
    def word(method: str) -> str:
        v = classes[method].verdict
        return "UNSTABLE" if v == "unstable" else v

    vt.add_row("closed-loop poles", word("poles"),
               "—" if lead is None else f"least stable pole {lead.real:.4g}{lead.imag:+.4g}j")
    vt.add_row("return difference det(I+L)", word("return_difference"),
               f"P = {rd.open_loop_unstable}, N = {rd.encirclements}, "
               f"Z = {rd.closed_loop_unstable}")
    vt.add_row("loop at a time", word("loop_at_a_time"),
               ", ".join(f"{c.name}: Z = {c.closed_loop_unstable}" for c in mg))
    vt.add_row("characteristic loci", word("characteristic_loci"),
               f"N = {cl.encirclements}; deciding locus {cl.deciding} "
               f"(common gain factor {fmt(cl.deciding_gain, 4)})")
    vt.add_row("output cut P K", word("output_cut"),
               f"{oc.extra_zeros} extra zero eigenvalues (max {oc.extra_max:.1e}), "
               f"others equal to {oc.match_error:.1e}")
    stdout.print(vt)
    for w in warnings:
        stderr.print(f"warning: {w}", highlight=False, soft_wrap=True)


# -- aeroftc sweep (issue 15): the flight envelope, conditions × failure sets, on Dask ----------

def _grid_option(text: str, opt: str) -> list[float]:
    """``A:B:N`` (N values from A to B), ``a,b,c`` or one number."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            k = int(n)
            if k < 1:
                raise ValueError
            return [float(v) for v in np.linspace(float(a), float(b), k)]
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise fail(f"{opt} {text!r}; expected START:STOP:COUNT (e.g. 5000:40000:8), a "
                   "comma-separated list or one number") from None


def _sweep_manifest(path: Path) -> dict[tuple[float, float], str]:
    """``[[condition]]`` tables with altitude_ft, mach (or kcas) and model (a TOML path)."""
    import tomllib

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise fail(f"--model {path}: file not found") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise fail(f"--model {path}: cannot read the manifest ({exc})") from None
    rows = data.get("condition")
    if not isinstance(rows, list) or not rows:
        raise fail(f"--model {path}: expected [[condition]] tables with altitude_ft, mach (or "
                   "kcas) and model = \"FILE.toml\" (one model TOML per condition)")
    out: dict[tuple[float, float], str] = {}
    for k, row in enumerate(rows):
        speed = row.get("mach", row.get("kcas")) if isinstance(row, dict) else None
        if not isinstance(row, dict) or not isinstance(row.get("model"), str) or \
                not isinstance(row.get("altitude_ft"), int | float) or \
                not isinstance(speed, int | float):
            raise fail(f"--model {path}: condition {k + 1} is {row!r}; expected altitude_ft, "
                       "mach (or kcas) and model = \"FILE.toml\"")
        mp = Path(row["model"])
        out[(float(row["altitude_ft"]), float(speed))] = str(mp if mp.is_absolute()
                                                             else path.parent / mp)
    return out


@app.command("sweep")
@handle_errors
def sweep_cmd(
    jsbsim: Annotated[str | None, typer.Option("--jsbsim", help="JSBSim aircraft name (e.g. "
                                               "737): trimmed and linearised in the workers.")
                      ] = None,
    model: Annotated[Path | None, typer.Option(
        "--model", help="Manifest TOML: one 'condition' entry (an array of tables) per "
        "condition, with altitude_ft, mach (or kcas) and model = a model TOML file; see "
        "docs/envelope.md.")] = None,
    synthetic: Annotated[bool, typer.Option(
        "--synthetic", help="Paper 1's airliner scaled by dynamic pressure (a synthetic test "
        "family, aeroftc.scaled_airliner).")] = False,
    altitude: Annotated[str | None, typer.Option("--altitude", help="Altitudes (ft): "
                                                 "START:STOP:COUNT or a,b,c.")] = None,
    mach: Annotated[str | None, typer.Option("--mach", help="Mach numbers: START:STOP:COUNT "
                                             "or a,b,c.")] = None,
    kcas: Annotated[str | None, typer.Option("--kcas", help="Calibrated airspeeds (kt) instead "
                                             "of Mach.")] = None,
    failures: Annotated[str, typer.Option("--failures", help="single, double, triple, all, or "
                                          "sets like 'stabilizer;rudder+aileron_left'.")
                        ] = "single",
    out: Annotated[Path | None, typer.Option("--out", help="Zarr store (directory); an "
                                             "existing one from the same sweep is resumed.")
                   ] = None,
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="Address of a running "
                                                  "Dask scheduler (tcp://host:8786).")] = None,
    workers: Annotated[int | None, typer.Option("--workers", help="Workers of the local Dask "
                                                "cluster (default: one per core).")] = None,
    serial: Annotated[bool, typer.Option("--serial", help="No Dask: compute in this process.")
                      ] = False,
    with_law: Annotated[bool, typer.Option(
        "--with-controller", help="Close the loops with aeroftc.airliner_controller(): "
        "stability and disk margins (slower).")] = False,
    nonlinear: Annotated[bool, typer.Option(
        "--nonlinear", help="Also fly a short nonlinear JSBSim flight per condition and failure "
        "set (2° doublets on elevator, aileron, rudder; 7 s) with the law and healthy: peak "
        "deviation, time on limits, finite (--jsbsim only).")] = False,
    nonlinear_law: Annotated[str, typer.Option(
        "--nonlinear-law", help="The law of the --nonlinear flights: constrained (least error "
        "inside the limits) or selected (paper 1's).")] = "constrained",
    nonlinear_amplitude: Annotated[float, typer.Option(
        "--nonlinear-amplitude", help="Amplitude (deg) of the --nonlinear doublets.")] = 2.0,
    csv_out: Annotated[Path | None, typer.Option("--csv", help="Write one failure set's slice "
                                                 "as CSV (with --csv-failure).")] = None,
    csv_failure: Annotated[str | None, typer.Option("--csv-failure", help="The failure set of "
                                                    "--csv (default the first).")] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="Envelope maps of one failure set "
                                              "(--plot-failure) as PNG/SVG/PDF.")] = None,
    plot_failure: Annotated[str | None, typer.Option("--plot-failure", help="The failure set "
                                                     "of --plot (default the first).")] = None,
    force: Annotated[bool, typer.Option("--overwrite", "--force", help="Replace existing --csv "
                                        "/ --plot files (never the store).")] = False,
    json_out: JsonOpt = False,
) -> None:
    """Every failure set at every flight condition: compensable? inside the limits? stable?"""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from .envelope import scaled_airliner, sweep, sweep_csv

    refuse_existing(force, csv=csv_out, plot=plot)
    sources = [x for x in (jsbsim is not None, model is not None, synthetic) if x]
    if len(sources) != 1:
        raise fail("give exactly one model source: --jsbsim NAME, --model MANIFEST.toml or "
                   "--synthetic")
    if serial and scheduler is not None:
        raise fail("--serial and --scheduler exclude each other")
    if mach is not None and kcas is not None:
        raise fail("give --mach or --kcas, not both")
    aircraft: Any
    if jsbsim is not None:
        aircraft = jsbsim
    elif model is not None:
        aircraft = _sweep_manifest(model)
    else:
        aircraft = scaled_airliner
        if kcas is not None:
            raise fail("--synthetic is in Mach; use --mach")
    alt = None if altitude is None else _grid_option(altitude, "--altitude")
    mgrid = None if mach is None else _grid_option(mach, "--mach")
    kgrid = None if kcas is None else _grid_option(kcas, "--kcas")
    if model is None and (alt is None or (mgrid is None and kgrid is None)):
        raise fail("--altitude and --mach (or --kcas) are needed with --jsbsim / --synthetic")
    fsets: object = failures
    if failures not in ("single", "double", "triple", "all"):
        fsets = [t.strip() for t in failures.split(";") if t.strip()]
    law = None
    if with_law:
        from .closed_loop import airliner_controller

        law = airliner_controller()
    client: object = "serial" if serial else scheduler
    progress = Progress(TextColumn("conditions"), BarColumn(),
                        TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                        console=stderr, transient=True)
    with progress:
        task = progress.add_task("sweep", total=None)

        def step(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        def link(url: str) -> None:
            stderr.print(f"Dask dashboard: {url}", highlight=False, soft_wrap=True)

        extra: dict[str, Any] = ({"nonlinear": {"law": nonlinear_law,
                                                "amplitude_deg": nonlinear_amplitude}}
                                 if nonlinear else {})
        ds = sweep(aircraft, altitude_ft=alt, mach=mgrid, kcas=kgrid, failures=fsets,
                   controller=law, client=client, store=out, workers=workers, progress=step,
                   dashboard=link, **extra)
    written: dict[str, str] = {}
    fails = [str(f) for f in ds["failure"].values]
    if csv_out is not None:
        sweep_csv(ds, csv_out, overwrite=force, failure=csv_failure or fails[0])
        written["csv"] = str(csv_out)
    if plot is not None:
        from .plots import plot_envelope

        written["plot"] = save_figure(plot_envelope(ds, plot_failure or fails[0]), plot,
                                      force=force)
    if out is not None:
        written["store"] = str(out)
    trimmed = np.asarray(ds["trimmed"].values) == 1
    n_tr = int(trimmed.sum())
    rows = []
    for k, f in enumerate(fails):
        row: dict[str, Any] = {"failure": f}
        for var in ("compensable", "within_limits", "stable"):
            if var in ds:
                row[var] = int((np.asarray(ds[var].values)[..., k][trimmed] == 1).sum())
        if "constrained_eps" in ds:
            v = np.asarray(ds["constrained_eps"].values)[..., k][trimmed]
            row["constrained_eps_max"] = float(np.nanmax(v)) if np.isfinite(v).any() else None
        if "disk_margin" in ds:
            v = np.asarray(ds["disk_margin"].values)[..., k][trimmed]
            row["disk_margin_min"] = float(np.nanmin(v)) if np.isfinite(v).any() else None
        if "nl_finite" in ds:
            row["nl_finite"] = int((np.asarray(ds["nl_finite"].values)[..., k][trimmed] == 1)
                                   .sum())
            for var in ("nl_deviation", "nl_time_on_limit_s"):
                v = np.asarray(ds[var].values)[..., k][trimmed]
                row[f"{var}_max"] = float(np.nanmax(v)) if np.isfinite(v).any() else None
        rows.append(row)
    run = json.loads(ds.attrs.get("aeroftc_sweep_run", "{}"))
    if json_out:
        print_json({"conditions": int(trimmed.size), "trimmed": n_tr,
                    "untrimmable": int(trimmed.size - n_tr), "failures": rows, "run": run,
                    "written": written})
        return
    table = Table(box=box.SIMPLE_HEAD, title=f"{len(fails)} failure sets × {trimmed.size} "
                  f"conditions ({n_tr} trimmed): conditions where ...")
    cols = [c for c in rows[0] if c != "failure"]
    table.add_column("failed", no_wrap=True)
    for c in cols:
        table.add_column(c.replace("_", " "), justify="right")
    for row in rows:
        table.add_row(row["failure"], *[fmt(row[c], 3) if isinstance(row[c], float)
                                        else ("—" if row[c] is None else str(row[c]))
                                        for c in cols])
    stdout.print(table)
    stdout.print(f"computed {run.get('computed', 0)} of {run.get('conditions', 0)} conditions "
                 f"in {run.get('wall_seconds', 0.0):.1f} s ({run.get('mode', '')})",
                 highlight=False)
    for key, path in written.items():
        stdout.print(f"wrote {key}: {path}", highlight=False)



def main() -> None:  # pragma: no cover - console entry point convenience
    """Run the app (``python -m aeroftc``)."""
    app()
