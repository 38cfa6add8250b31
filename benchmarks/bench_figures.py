"""Benchmark: drawing the report's figures as PNG, ours against plain ``savefig``.

Ours: ``aeroftc.report._figure_bytes`` — the constrained layout runs alone with the save's
Agg renderer, then the figure is drawn once and its pixels written as an RGB PNG at zlib
level 3.  Baseline: ``fig.savefig(buf, format="png", dpi=110)``, what matplotlib does by
itself — it draws a figure with a layout engine twice (once with drawing disabled, to run the
layout; then for real) and writes RGBA at level 6.  Both give the same pixels (checked here on
every figure, with the files' total size; tests/test_report_render.py checks it too).

The figures are those of the report sections that build in well under a second (every
section but the stability region and the envelope, whose figures are among the cheapest to
draw); each sample unpickles fresh figures (never drawn) and draws all of them, so a cache
that a first draw fills is paid in every sample, as in ``aeroftc demo``.

Run: ``python benchmarks/bench_figures.py``.
"""

from __future__ import annotations

try:
    from . import _harness as H
except ImportError:
    import _harness as H

import io  # noqa: E402
import pickle  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

SECTIONS = ("reconfiguration", "simulation", "front", "coverage", "lateral", "margins",
            "closed_loop", "jsbsim")


def pixels(png: bytes) -> Any:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))


def plain_png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    return buf.getvalue()


def main() -> None:
    from aeroftc import airliner, report
    from aeroftc.report._build import _build_one, _default_loop
    from aeroftc.report._model import DemoInput

    inp = DemoInput(aircraft=airliner(), failed="stabilizer",
                    loop=_default_loop(), builtin=True, default_loop=True)
    figures = {}
    for spec in report.SECTIONS:
        if spec.id in SECTIONS:
            sec = _build_one(spec, inp)
            figures.update({f"{sec.id}_{f.name}": f.figure for f in sec.figures})
    blob = pickle.dumps(figures)

    def draw_all(draw: Any) -> dict[str, bytes]:
        return {k: draw(f) for k, f in pickle.loads(blob).items()}

    theirs_png, ours_png = draw_all(plain_png), draw_all(lambda f: report._figure_bytes(f, "png"))
    same = theirs_png.keys() == ours_png.keys() and all(
        np.array_equal(pixels(theirs_png[k]), pixels(ours_png[k])) for k in ours_png)
    size = (f"{sum(map(len, ours_png.values())) / 1024:.0f} KiB against "
            f"{sum(map(len, theirs_png.values())) / 1024:.0f} KiB")
    rep = 3 if H.QUICK else 7
    samples: dict[str, list[float]] = {"ours": [], "plain": []}
    for k in range(rep):                    # the two interleaved, in alternating order
        pair = [("ours", lambda f: report._figure_bytes(f, "png")), ("plain", plain_png)]
        for name, draw in pair[::1 if k % 2 == 0 else -1]:
            figs = list(pickle.loads(blob).values())    # unpickling is not timed
            t0 = time.process_time()
            for fig in figs:
                draw(fig)
            samples[name].append(time.process_time() - t0)
    ours, base = (H.Stats(min(v), statistics.median(v), max(v), len(v))
                  for v in (samples["ours"], samples["plain"]))
    H.record("report figures", f"{len(figures)} figures of the demo report as PNG, CPU time "
             "per set", ours, base, baseline_name="plain savefig (two draws per figure)",
             note=f"pixels identical, files {size}" if same else "PIXELS DIFFER")


if __name__ == "__main__":
    main()
