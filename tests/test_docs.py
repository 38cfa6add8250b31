"""The README's quick start and every docstring example run as doctests."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import aeroftc

ROOT = Path(__file__).resolve().parents[1]
#: Every module, the private modules of the subpackages (``aeroftc.report._render``) included.
MODULES = sorted(m.name for m in pkgutil.walk_packages(aeroftc.__path__, "aeroftc.")
                 if m.name not in ("aeroftc.__main__",))


def test_readme_quick_start() -> None:
    res = doctest.testfile(str(ROOT / "README.md"), module_relative=False,
                           optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0
    assert res.failed == 0


DOCS = sorted(p.name for p in (ROOT / "docs").glob("*.md"))


@pytest.mark.parametrize("page", DOCS)
def test_docs_pages_doctests(page: str) -> None:
    """Every ``>>>`` example in docs/*.md runs and prints what the page says."""
    res = doctest.testfile(str(ROOT / "docs" / page), module_relative=False,
                           optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.failed == 0


def test_docs_stand_on_the_project_alone() -> None:
    """Docs, tests and code cite the papers, never a file outside the repository."""
    for folder in ("docs", "src", "tests"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in {".md", ".py", ".toml"} and path.name != "test_docs.py":
                text = path.read_text(encoding="utf-8")
                assert "SEEDS.md" not in text and "shared/seeds" not in text, path


@pytest.mark.parametrize("name", MODULES)
def test_module_docstrings(name: str) -> None:
    mod = importlib.import_module(name)
    res = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0


def test_ci_runs_the_readme_test_command() -> None:
    text = (ROOT / "README.md").read_text()
    assert "<!-- test-command -->" in text and "<!-- main-command -->" in text
    assert "README.md" in (ROOT / ".ci" / "run").read_text()


PUBLIC_MODULES = {
    "allocation", "cli", "constrained", "coverage", "errors", "failures", "front", "loop", "lti",
    "margins", "stability", "model", "plots", "reconfiguration", "closed_loop", "regions",
    "report", "simulation",
    "commands",                               # issue 13: the command language apart from the engine
    "jsbsim_model", "modes", "nonlinear",     # issue 14: JSBSim models, modes, nonlinear flight

    "envelope", "robust",
    "controller",                             # issue 13: one controller class
}


def test_public_api_is_explicit() -> None:
    for name in aeroftc.__all__:
        assert hasattr(aeroftc, name), name
    assert len(set(aeroftc.__all__)) == len(aeroftc.__all__)
    # like scipy's test_public_api: a new public module is a decision, not an accident
    found = {m.name for m in pkgutil.iter_modules(aeroftc.__path__)
             if not m.name.startswith("_")}
    assert found == PUBLIC_MODULES


def test_module_all_lists_only_public_names() -> None:
    """Each public module's ``__all__`` names only its own documented public objects (or
    ones of a private ``aeroftc._module``, the scipy pattern); helpers stay out of it."""
    import importlib
    import inspect

    for mod_name in sorted(PUBLIC_MODULES - {"cli"}):
        mod = importlib.import_module(f"aeroftc.{mod_name}")
        for name in mod.__all__:
            obj = getattr(mod, name)
            assert not name.startswith("_"), f"{mod_name}.{name}"
            assert not name.startswith("resolve_"), f"{mod_name}.{name}: an internal front end"
            if inspect.isfunction(obj) or inspect.isclass(obj):
                home = obj.__module__
                assert (home == mod.__name__ or home.startswith("aeroftc._")
                        or home.startswith(f"{mod.__name__}._")), \
                    f"{mod_name}.{name} is {home}'s; export it there"
                assert (obj.__doc__ or "").strip(), f"{mod_name}.{name} has no docstring"


#: Internals that stay importable (tests, benchmarks, the CLI use them) but are not public: not
#: in their module's ``__all__`` nor on docs/api.md (issue 13).
INTERNAL = {
    "reconfiguration": ("worst_case_many", "resolve_problem", "resolve_envelope"),
    "simulation": ("resolve_law",),
    "lti": ("as_state_space", "evaluate", "pade_delay", "sample_delay", "zoh_discretize",
            "series", "block_diagonal", "static_gain"),
    "plots": ("new_figure",),
}


def test_internal_helpers_are_not_public() -> None:
    import importlib

    for mod_name, names in INTERNAL.items():
        mod = importlib.import_module(f"aeroftc.{mod_name}")
        for name in names:
            assert hasattr(mod, name), f"{mod_name}.{name}"
            assert name not in mod.__all__, f"{mod_name}.{name} is internal"
            assert name not in aeroftc.__all__, name


def test_report_face_is_its_all_and_the_replaceable_steps() -> None:
    """``aeroftc.report`` holds its ``__all__`` and the four steps the build looks up there at
    run time (so that a test or a user can replace them) — no other helper re-exported."""
    import types

    import aeroftc.report as face

    names = {n for n, v in vars(face).items()
             if not n.startswith("__") and n != "annotations"
             and not isinstance(v, types.ModuleType)}
    assert names == set(face.__all__) | {"_figure_bytes", "_render_pngs",
                                         "_render_workers", "_wait_child"}


def test_api_page_lists_the_whole_public_api() -> None:
    """docs/api.md names every ``aeroftc.__all__`` entry, and every ``aeroftc.X`` it names
    exists (a dotted path resolved through the package's modules)."""
    import importlib
    import re

    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    named = set(re.findall(r"\baeroftc\.([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)", text))
    missing = [n for n in aeroftc.__all__ if n not in {p.split(".")[0] for p in named}]
    assert not missing, f"docs/api.md does not list {missing}"
    for path in sorted(named):
        obj: object = aeroftc
        for k, part in enumerate(path.split(".")):
            if not hasattr(obj, part):
                obj = importlib.import_module("aeroftc." + ".".join(path.split(".")[:k + 1]))
            else:
                obj = getattr(obj, part)
    # and every name there is one of the public face or a public module
    for path in named:
        head = path.split(".")[0]
        assert head in aeroftc.__all__ or head in PUBLIC_MODULES or head == "__all__", \
            f"aeroftc.{path}"


def test_lazy_names_match_the_type_checking_imports() -> None:
    """``aeroftc.__init__`` lists each public name twice — in ``_LAZY`` (name → module, what
    runs) and in the ``TYPE_CHECKING`` imports (what type checkers see): the two must agree."""
    import ast

    tree = ast.parse((ROOT / "src" / "aeroftc" / "__init__.py").read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If)
                 and getattr(n.test, "id", "") == "TYPE_CHECKING")
    typed = {a.name: node.module for node in ast.walk(block)
             if isinstance(node, ast.ImportFrom) for a in node.names}
    assert typed == aeroftc._LAZY
