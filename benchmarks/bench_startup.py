"""Benchmark: the main job — ``import aeroftc``, ``aeroftc --help`` and ``aeroftc demo``.

Each is a fresh process (as a user runs it), timed wall-clock from start to exit.  The
baseline is the floor every one of them pays: a Python process that imports numpy.
``demo`` writes the full report (every section, every figure rendered once as PNG;
two processes build the sections and render their figures on two usable cores) into a
temporary directory.

Bytecode: an installed aeroftc runs from compiled bytecode (``pip install`` compiles every
module), but a machine with ``PYTHONDONTWRITEBYTECODE=1`` (this project's do) would compile
the checkout's sources again in every process — several hundred ms of a demo that no user
pays.  So the children cache bytecode under a private ``PYTHONPYCACHEPREFIX`` (nothing is
written into the checkout) and the untimed warm-up run fills it; one more row times the demo
without a cache, every module compiled, for comparison.

Run: ``python benchmarks/bench_startup.py`` (or ``python -m benchmarks --only startup``).
"""

from __future__ import annotations

try:
    from . import _harness as H
except ImportError:
    import _harness as H

import os  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402

#: Where the children cache bytecode (set in main; None: no cache, every module compiled).
_PYCACHE: str | None = None


def _run(args: list[str]) -> None:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(H._SRC), env.get("PYTHONPATH")) if p)
    if _PYCACHE is None:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env.pop("PYTHONPYCACHEPREFIX", None)
    else:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = _PYCACHE
    subprocess.run([sys.executable, *args], check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)


def cpu_of_children() -> float:
    """User + system CPU seconds of finished child processes (robust to a loaded machine:
    the wall time of a process that waits for a core is not its cost)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main() -> None:
    global _PYCACHE
    rep = 3 if H.QUICK else 7
    cases = [("import aeroftc", ["-c", "import aeroftc"], rep),
             ("aeroftc --help", ["-m", "aeroftc", "--help"], rep)]
    with tempfile.TemporaryDirectory() as tmp:
        demo = ["-m", "aeroftc", "demo", "--out", os.path.join(tmp, "r"), "--overwrite"]
        cases.append(("aeroftc demo (full report)", demo, 2 if H.QUICK else 5))
        _PYCACHE = os.path.join(tmp, "pycache")
        for clock, what in ((None, "wall"), (cpu_of_children, "CPU")):
            kw = {} if clock is None else {"clock": clock}
            floor = H.measure(lambda: _run(["-c", "import numpy"]), repeat=rep, **kw)
            for name, args, r in cases:
                H.record("startup", f"{name} ({what} time)",
                         H.measure(lambda a=args: _run(a), repeat=r, **kw), floor,
                         baseline_name=f"python -c 'import numpy' ({what})")
        _PYCACHE = None   # no bytecode cache: every module of every process compiled
        floor = H.measure(lambda: _run(["-c", "import numpy"]), repeat=rep)
        H.record("startup", "aeroftc demo, no bytecode cache (wall time)",
                 H.measure(lambda: _run(demo), repeat=2 if H.QUICK else 3), floor,
                 baseline_name="python -c 'import numpy' (wall)",
                 note="PYTHONDONTWRITEBYTECODE=1: every module compiled in every run")


if __name__ == "__main__":
    main()
