"""The ``aeroftc`` command line: a thin layer that calls the library and formats results.

Every command exits 0 on success, 2 on bad input (one line on stderr, no
traceback) and 3 on an unexpected internal error (one line on stderr).
"""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
import typer
from rich import box
from rich.console import Console
from rich.table import Table

from .errors import AeroftcError
from .model import Aircraft, airliner, load_model
from .reconfiguration import reconfigure as _reconfigure

app = typer.Typer(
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


stdout = Console()
stderr = Console(stderr=True)

F = TypeVar("F", bound=Callable[..., Any])


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print one error line on stderr and return the Exit to raise."""
    first = " ".join(str(message).split())
    stderr.print(f"[bold red]error:[/] {first}", markup=True, highlight=False, soft_wrap=True)
    return typer.Exit(code)


def handle_errors(func: F) -> F:
    """Turn library errors into one stderr line and a non-zero exit, never a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except (AeroftcError, ValueError, OSError) as exc:
            raise fail(str(exc)) from None
        except Exception as exc:  # noqa: BLE001 - the CLI must never show a traceback
            raise fail(f"internal error ({type(exc).__name__}): {exc}", code=3) from None

    return wrapper  # type: ignore[return-value]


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
    sys.stdout.write(json.dumps(clean_json(obj), default=json_default, allow_nan=False) + "\n")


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
) -> None:
    """Paper 1's family of reconfiguration laws for a failure set, and the selected law."""
    ac = load_aircraft(model)
    failed = parse_fail_option(fail_)
    rec = _reconfigure(ac, failed, mu_max=mu_max, eps_max=eps_max)
    if json_out:
        print_json(rec.to_dict())
        return
    table = Table(box=box.SIMPLE_HEAD, title=f"{ac.name}: failed {rec.failure.label()} — rank(B_f) = {rec.rank}, "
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
        hf = Table(box=box.SIMPLE_HEAD, title=f"H (ξ = {sel.xi}): row = surface, column k = channel k command",
                   caption="μ = ‖K‖_F (power), ε = ‖B − B_f H‖_F (error), need/lim = worst-case "
                           "deflection over the command envelope / limit")
        hf.add_column("surface")
        for k in range(len(rec.surfaces)):
            hf.add_column(str(k), justify="right")
        for k, (name, row) in enumerate(zip(rec.surfaces, sel.H, strict=True)):
            hf.add_row(f"{k} {name}", *[f"{v:.4g}" if abs(v) > 1e-12 else "0" for v in row])
        stdout.print(hf)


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


def main() -> None:  # pragma: no cover - console entry point convenience
    """Run the app (``python -m aeroftc``)."""
    app()
