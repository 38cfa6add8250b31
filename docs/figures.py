"""Regenerate the figures of docs/papers.md from the library: ``python docs/figures.py``."""

from __future__ import annotations

from pathlib import Path

import aeroftc
from aeroftc import plots

IMG = Path(__file__).resolve().parent / "img"


def main() -> None:
    IMG.mkdir(exist_ok=True)
    rec = aeroftc.reconfigure(aeroftc.airliner(), "stabilizer")
    plots.plot_power_error(rec).savefig(IMG / "fig1_power_error.png", dpi=110)
    print("wrote", IMG / "fig1_power_error.png")


if __name__ == "__main__":
    main()
