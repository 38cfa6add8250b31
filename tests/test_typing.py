"""The package type-checks: ``mypy`` (configured in pyproject's [tool.mypy]) finds no error.

Run by ``python -m pytest``, hence by CI: a change that breaks the annotations fails here
with mypy's own report.  mypy keeps its cache in ``.mypy_cache`` at the repository root,
so a re-run only re-checks the changed modules (a few seconds); the first run checks all
of ``src/aeroftc`` (about 15-30 s).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "aeroftc"

# `# type: ignore[code]` followed, on the same line, by `# why`
_IGNORE = re.compile(r"#\s*type:\s*ignore(?P<codes>\[[^\]]*\])?(?P<rest>.*)$")


@pytest.mark.slow
def test_mypy_finds_no_error() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml")],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )
    if "No module named mypy" in proc.stderr:
        pytest.fail("mypy is not installed; it is part of the test extra: "
                    "pip install -e '.[test]'")
    assert proc.returncode == 0, (
        f"mypy found type errors (exit {proc.returncode}):\n{proc.stdout}{proc.stderr}")
    assert "Success: no issues found" in proc.stdout, proc.stdout + proc.stderr


def test_every_type_ignore_names_its_code_and_says_why() -> None:
    """mypy checks the codes (ignore-without-code) and that each is needed
    (warn_unused_ignores); the reason is the team's rule, checked here."""
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            m = _IGNORE.search(line)
            if m is None:
                continue
            rest = m.group("rest").strip()
            if m.group("codes") is None or not rest.startswith("#") or len(rest) < 4:
                bad.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not bad, ("each `type: ignore` needs its error code and a reason on the same line, "
                     "e.g. `# type: ignore[attr-defined]  # jsbsim has no stubs`:\n"
                     + "\n".join(bad))


def test_the_reason_check_can_fail() -> None:
    """The pattern above tells a bare or unexplained ignore from an explained one."""
    def ok(line: str) -> bool:
        m = _IGNORE.search(line)
        assert m is not None
        rest = m.group("rest").strip()
        return m.group("codes") is not None and rest.startswith("#") and len(rest) >= 4

    assert ok("x = f(y)  # type: ignore[arg-type]  # f takes any path")
    assert not ok("x = f(y)  # type: ignore[arg-type]")
    assert not ok("x = f(y)  # type: ignore")
    assert not ok("x = f(y)  # type: ignore  # no code")
