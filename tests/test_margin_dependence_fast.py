"""margin_dependence computes only the margins it reports (issue 16), and they are the
numbers of the public reference functions, to the last digit.

``margin_dependence`` reads, at each gain of the other loop, one channel of
``loop_margins`` (and the loop's ``stable`` flag) and one loop-at-a-time disk margin plus
the multiloop one of ``disk_margins``.  It now calls private one-channel paths
(``stability._one_channel_margins``, ``margins._one_channel_disk``) that run the same
code without the unused parts (the other channels, the stability margin, the Osborne
array).  The reference here is the public functions, called per gain.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import aeroftc
from aeroftc.loop import Loop
from aeroftc.lti import StateSpaceData, zoh_discretize
from aeroftc.margins import _one_channel_disk, disk_margins
from aeroftc.regions import MarginDependence, margin_dependence
from aeroftc.stability import _one_channel_margins, loop_margins

_CLASSICAL = ("gain_margin", "gain_margin_frequency", "lower_gain_margin", "phase_margin_deg",
              "phase_margin_frequency", "delay_margin_s")


def _reference(loop: Loop, ch: str, ot: str, gains: np.ndarray | None,
               n: int) -> dict[str, np.ndarray]:
    """margin_dependence's columns from direct loop_margins / disk_margins calls."""
    if gains is None:
        cm = loop_margins(loop)[ot]
        top = 0.95 * cm.gain_margin if math.isfinite(cm.gain_margin) else 10.0
        gains = np.linspace(max(0.1, 1.05 * cm.lower_gain_margin), top, n)
    cols: dict[str, list[float]] = {k: [] for k in MarginDependence._ARRAYS[1:-1]}
    for gv in gains:
        lp = loop.with_gains(float(gv), channels=ot)
        lm = loop_margins(lp)
        dm = disk_margins(lp)
        d1 = next(d for d in dm.loop_at_a_time if d.channels == (ch,))
        cols["stable"].append(lm.stable)
        for k in _CLASSICAL:
            cols[k].append(getattr(lm[ch], k))
        for k, v in (("disk_alpha", d1.alpha), ("disk_gain_margin_db", d1.gain_margin_db),
                     ("disk_phase_margin_deg", d1.phase_margin_deg),
                     ("multiloop_alpha", dm.multiloop.alpha),
                     ("multiloop_gain_margin_db", dm.multiloop.gain_margin_db),
                     ("multiloop_phase_margin_deg", dm.multiloop.phase_margin_deg)):
            cols[k].append(v)
    out = {k: np.array(v, dtype=bool if k == "stable" else float) for k, v in cols.items()}
    out["other_gain"] = np.asarray(gains, dtype=float)
    return out


def _check(loop: Loop, ch: str, ot: str, gains: np.ndarray | None = None,
           n: int = 5) -> MarginDependence:
    md = margin_dependence(loop, ch, ot, gains, n=n)
    ref = _reference(loop, ch, ot, gains, n)
    for k, v in ref.items():
        # the same code path: identical to the last digit (nan == nan here)
        np.testing.assert_array_equal(getattr(md, k), v, err_msg=f"{k} ({ch} vs {ot})")
    return md


def test_lateral_example_default_sweep_both_ways() -> None:
    loop = aeroftc.lateral_example()
    a, b = loop.channel_names
    _check(loop, a, b, n=9)
    _check(loop, b, a, n=9)


def test_sweep_beyond_the_boundary() -> None:
    """Gains past the other loop's gain margin: unstable points (margins 0 / the disk
    margins' unstable placeholders) take the same values as the reference's."""
    loop = aeroftc.lateral_example()
    a, b = loop.channel_names
    gm = loop_margins(loop)[b].gain_margin
    g = np.array([0.5, 1.0, 0.999 * gm, 1.2 * gm, 3.0 * gm])
    md = margin_dependence(loop, a, b, g)
    assert not md.stable.all() and md.stable.any()  # the test crosses the boundary
    _check(loop, a, b, g)


def test_decoupled_loops() -> None:
    """Decoupled channels: the multiloop margin then reads their loop-at-a-time margins,
    which the one-channel path computes only for them.  The lateral example's diagonal
    design, and a loop whose plant and controller are diagonal (every channel decoupled)."""
    loop = aeroftc.lateral_example(coupled=False)
    a, b = loop.channel_names
    _check(loop, a, b, np.array([0.3, 1.0, 2.0]))
    A = np.diag([-1.0, -2.0, -0.5])
    P = StateSpaceData(A, np.eye(3), np.eye(3), np.zeros((3, 3)))
    K = StateSpaceData(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((3, 0)),
                       np.diag([3.0, 1.5, 6.0]))
    diag = Loop(P, K)
    md = _check(diag, diag.channel_names[0], diag.channel_names[1], np.array([0.5, 2.0]))
    assert md.stable.all()


def _random_loop(rng: np.random.Generator, m: int, kind: str) -> Loop:
    p, n = m, int(rng.integers(2, 5))
    A = rng.normal(size=(n, n)) - 2.5 * np.eye(n)
    P = StateSpaceData(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)),
                       rng.normal(size=(p, m)) * 0.2 if kind == "proper" else np.zeros((p, m)))
    K = StateSpaceData(-np.diag(rng.uniform(0.5, 3.0, 1)), rng.normal(size=(1, p)),
                       rng.normal(size=(m, 1)), rng.normal(size=(m, p)) * 0.3)
    if kind == "discrete":
        dt = 0.1
        return Loop(P, zoh_discretize(K, dt), dt=dt)
    if kind == "delay":
        d = np.zeros(m)
        d[0] = 0.05  # one delayed channel: the disk margins' ω → ∞ sweep over phases
        return Loop(P, K, delay=d)
    return Loop(P, K)


@pytest.mark.parametrize("m, kind, seed", [(2, "rational", 1), (3, "rational", 2),
                                           (2, "proper", 3), (2, "discrete", 4),
                                           (2, "delay", 5)])
def test_random_loops(m: int, kind: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    loop = _random_loop(rng, m, kind)
    names = loop.channel_names
    if kind == "delay":  # loop_margins with a delay is slow (about 1 s a call): two gains
        md = _check(loop, names[0], names[1], np.array([0.5, 2.0]))
    else:
        md = _check(loop, names[0], names[1], np.array([0.2, 0.7, 1.0, 1.8, 4.0]))
        _check(loop, names[-1], names[0], n=4)
    assert md.stable.any() and (md.disk_alpha > 0).any()  # not only the unstable placeholders


def test_private_paths_match_public_ones_per_channel() -> None:
    """Every channel (not only the one a sweep uses) of a 3-channel loop."""
    rng = np.random.default_rng(11)
    loop = _random_loop(rng, 3, "rational")
    lm, dm = loop_margins(loop), disk_margins(loop)
    for i in range(3):
        one = _one_channel_margins(loop, i)
        assert one.stable == lm.stable
        for k in _CLASSICAL:
            assert getattr(one, k) == getattr(lm[i], k) or (
                math.isnan(getattr(one, k)) and math.isnan(getattr(lm[i], k))), k
        d1, ml = _one_channel_disk(loop, i)
        assert d1.to_dict() == dm.loop_at_a_time[i].to_dict()
        assert ml.to_dict() == dm.multiloop.to_dict()
