"""Benchmark: the main job — ``import aeroftc``, ``aeroftc --help`` and ``aeroftc demo``.

Each is a fresh process (as a user runs it), timed wall-clock from start to exit.  The
baseline is the floor every one of them pays: a Python process that imports numpy.
``demo`` writes the full report (every section, every figure rendered once as PNG;
two processes build the sections and render their figures on two usable cores) into a
temporary directory.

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


def _run(args: list[str]) -> None:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(H._SRC), env.get("PYTHONPATH")) if p)
    subprocess.run([sys.executable, *args], check=True, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)


def cpu_of_children() -> float:
    """User + system CPU seconds of finished child processes (robust to a loaded machine:
    the wall time of a process that waits for a core is not its cost)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main() -> None:
    rep = 3 if H.QUICK else 7
    cases = [("import aeroftc", ["-c", "import aeroftc"], rep),
             ("aeroftc --help", ["-m", "aeroftc", "--help"], rep)]
    with tempfile.TemporaryDirectory() as tmp:
        cases.append(("aeroftc demo (full report)",
                      ["-m", "aeroftc", "demo", "--out", os.path.join(tmp, "r"), "--overwrite"],
                      2 if H.QUICK else 5))
        for clock, what in ((None, "wall"), (cpu_of_children, "CPU")):
            kw = {} if clock is None else {"clock": clock}
            floor = H.measure(lambda: _run(["-c", "import numpy"]), repeat=rep, **kw)
            for name, args, r in cases:
                H.record("startup", f"{name} ({what} time)",
                         H.measure(lambda a=args: _run(a), repeat=r, **kw), floor,
                         baseline_name=f"python -c 'import numpy' ({what})")


if __name__ == "__main__":
    main()
