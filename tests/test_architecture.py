"""Layering: data flows one way, and a module imports only modules earlier in the flow.

model → failures → reconfiguration → commands → simulation / loop → methods → margins /
regions → coverage … → plots / report / cli.  Every ``import`` of every module is read with ``ast``
— at module level and inside functions (a deferred import is still a dependency) — and a
module that imports one standing later in :data:`ORDER` fails the test.  A new module must
be placed in :data:`ORDER`, so the test also fails until it is.

One exception, as python-control's response objects do it: a result class's ``.plot()``
method may import :mod:`aeroftc.plots` (that module only, only inside a method named
``plot`` of a class, only in the method's body), so that compute stays apart from plotting
and ``result.plot()`` still works — the import runs when the figure is asked for.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "aeroftc"
SRC = Path(__file__).resolve().parent.parent / "src" / PACKAGE

#: The data flow, earliest first; a module may import only modules before it.
ORDER: tuple[str, ...] = (
    "errors", "_validation", "_io", "_results", "_stability",
    "model", "jsbsim_model", "modes",
    "failures", "reconfiguration", "front", "constrained", "robust", "allocation",
    "controller",
    "commands", "simulation", "nonlinear",
    "lti", "loop", "stability", "margins", "regions",
    "closed_loop", "coverage", "envelope",
    "_log_labels", "plots", "report", "cli",
)
#: Free to import anything: the package's face and its ``python -m`` entry point.
FREE = ("__init__", "__main__")


def _modules() -> list[str]:
    """The package's modules: its ``.py`` files and its subpackages (a subpackage's private
    modules count as the subpackage, e.g. ``report/_render.py`` is ``report``)."""
    return sorted([p.stem for p in SRC.glob("*.py")]
                  + [p.parent.name for p in SRC.glob("*/__init__.py")])


def _files(name: str) -> list[tuple[Path, int]]:
    """(file, depth below the package) of module ``name``: one file, or a subpackage's all."""
    if (SRC / name).is_dir():
        return [(p, len(p.relative_to(SRC).parts) - 1)
                for p in sorted((SRC / name).rglob("*.py"))]
    return [(SRC / f"{name}.py", 0)]


def _imports(name: str) -> list[tuple[int, str]]:
    """(line, imported module) for every import of the package's own modules in ``name``
    (every file of it, for a subpackage; imports within the subpackage are its own)."""
    found: list[tuple[int, str]] = []
    for path, depth in _files(name):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    parts = alias.name.split(".")
                    if parts[0] == PACKAGE:
                        found.append((node.lineno, parts[1] if len(parts) > 1 else "__init__"))
            elif isinstance(node, ast.ImportFrom):
                if node.level == 0:
                    parts = (node.module or "").split(".")
                    if parts[0] != PACKAGE:
                        continue
                    rest = parts[1:]
                elif node.level == depth + 1:  # relative to the package itself
                    rest = node.module.split(".") if node.module else []
                else:  # within the subpackage (its own), or above the package (not ours)
                    continue
                if rest:
                    found.append((node.lineno, rest[0]))
                else:  # ``from . import x``: a module if x is one, else a name of the package
                    for alias in node.names:
                        mod = alias.name if ((SRC / f"{alias.name}.py").exists()
                                             or (SRC / alias.name / "__init__.py").exists()
                                             ) else "__init__"
                        found.append((node.lineno, mod))
    return [(line, mod) for line, mod in found if mod != name]


#: The one module a ``.plot`` method may import from below it in the flow (see above).
PLOT_MODULE = "plots"


def _plot_method_imports(name: str) -> set[int]:
    """Lines of imports of :data:`PLOT_MODULE` made inside a class's ``plot`` method."""
    if (SRC / name).is_dir():   # a subpackage (report/): its files import plots at top level
        return set()
    tree = ast.parse((SRC / f"{name}.py").read_text(encoding="utf-8"))
    lines: set[int] = set()
    for cls in ast.walk(tree):
        if not isinstance(cls, ast.ClassDef):
            continue
        for fn in cls.body:
            if not (isinstance(fn, ast.FunctionDef) and fn.name == "plot"):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and node.level == 1 \
                        and node.module == PLOT_MODULE:
                    lines.add(node.lineno)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 \
                        and node.module == f"{PACKAGE}.{PLOT_MODULE}":
                    lines.add(node.lineno)
    return lines


def test_every_module_is_placed_in_the_flow() -> None:
    missing = [m for m in _modules() if m not in ORDER and m not in FREE]
    stale = [m for m in ORDER if m not in _modules()]
    assert not missing, f"place these modules in tests/test_architecture.py ORDER: {missing}"
    assert not stale, f"ORDER names modules that no longer exist: {stale}"
    assert len(set(ORDER)) == len(ORDER)


#: Known violations being removed (issue 13); strict: the test fails once one is fixed.
PENDING: dict[str, str] = {}


@pytest.mark.parametrize("name", [
    pytest.param(m, marks=pytest.mark.xfail(strict=True, reason=PENDING[m])) if m in PENDING
    else m for m in ORDER])
def test_imports_only_earlier_modules(name: str) -> None:
    rank = ORDER.index(name)
    bad = []
    allowed = _plot_method_imports(name)
    for line, mod in _imports(name):
        if mod == "__init__" and name in ("report", "cli"):
            continue  # ``from . import __version__``: the package is loaded already
        if mod == PLOT_MODULE and line in allowed:
            continue  # a result's ``.plot()`` draws through plots (the one exception)
        if mod not in ORDER or ORDER.index(mod) >= rank:
            bad.append(f"{name}:{line} imports {mod}")
    assert not bad, ("a module may import only modules earlier in the data flow "
                     f"({' → '.join(ORDER)}): " + "; ".join(bad))


def test_the_reader_sees_every_kind_of_import(tmp_path: Path) -> None:
    """The checker itself: module-level, function-level, absolute and ``from . import``."""
    text = ("import numpy\nfrom .loop import Loop\nimport aeroftc.cli\n"
            "def f():\n    from . import plots, __version__\n    from aeroftc.report import x\n")
    global SRC
    old, SRC = SRC, tmp_path
    try:
        for m in ("probe", "plots"):
            (tmp_path / f"{m}.py").write_text(text if m == "probe" else "", encoding="utf-8")
        assert [m for _, m in _imports("probe")] == ["loop", "cli", "plots", "__init__",
                                                    "report"]
    finally:
        SRC = old


def test_the_reader_sees_a_subpackage_as_one_module(tmp_path: Path) -> None:
    """A subpackage (``report/``) is one module of the flow: its files' imports of the
    package's modules count, its imports among its own files do not."""
    global SRC
    old, SRC = SRC, tmp_path
    try:
        files = {"sub/__init__.py": "from ._a import f\nfrom .. import __version__\n",
                 "sub/_a.py": ("from ..model import Aircraft\nfrom . import _b\n"
                               "from aeroftc.sub._b import g\nimport aeroftc.loop\n"),
                 "sub/_b.py": "",
                 "sub/_inner/__init__.py": "from ...plots import p\nfrom .. import _a\n",
                 "model.py": "", "plots.py": ""}
        for rel, text in files.items():
            (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / rel).write_text(text, encoding="utf-8")
        assert _modules() == ["model", "plots", "sub"]
        assert sorted(m for _, m in _imports("sub")) == ["__init__", "loop", "model", "plots"]
    finally:
        SRC = old


def test_the_plot_exception_is_only_plots_only_in_plot_methods(tmp_path: Path) -> None:
    """The exception admits ``from .plots import ...`` in a class's ``plot`` method and
    nothing else: not another later module there, not plots in another method or function."""
    text = ("class R:\n"
            "    def plot(self):\n        from .plots import plot_x\n"
            "        from .report import y\n"
            "    def draw(self):\n        from .plots import plot_x\n"
            "def plot():\n    from .plots import plot_x\n")
    global SRC
    old, SRC = SRC, tmp_path
    try:
        for m in ("probe", "plots", "report"):
            (tmp_path / f"{m}.py").write_text(text if m == "probe" else "", encoding="utf-8")
        assert _plot_method_imports("probe") == {3}
        assert sorted(m for _, m in _imports("probe")) == ["plots", "plots", "plots", "report"]
    finally:
        SRC = old


def test_simulation_engines_are_named_not_imported() -> None:
    """``simulate(engine=...)`` reaches the engines later in the flow through a registry
    of ``"module:function"`` names; each must resolve to that module's function."""
    import importlib

    from aeroftc import simulation
    from aeroftc.errors import SimulationError

    assert simulation._ENGINES
    for name, target in simulation._ENGINES.items():
        fn = simulation._engine(name)
        module, _, function = target.partition(":")
        assert fn is getattr(importlib.import_module(module), function)
        assert name in importlib.import_module(module).ENGINES
    with pytest.raises(SimulationError, match="unknown simulation engine 'warp'"):
        simulation._engine("warp")
