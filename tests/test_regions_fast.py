"""The closed-form path of stability_region for tiny continuous loops (≤ 4 states, no delay).

Checked independently of the code under test:
- the characteristic-polynomial coefficients against ``det(I + G D) · poly(eig(A_cl))``;
- the Routh–Hurwitz mask against the closed-loop eigenvalues at every grid point, classified
  by aeroftc._stability (marginal = not stable), on random loops (hypothesis);
- the mask against the frequency-sweep D-decomposition of the same loop (the general path,
  forced by setting ``_TINY_STATES`` to 0): the two exact methods agree beyond one cell;
- the benchmark's four loops against a batched numpy eigenvalue mask (0 differences beyond
  one cell of the boundary);
- the boundary: every exact grid-line crossing of a pair ``±jω`` has a closed-loop pole at
  ``jω``; marginal lines (an integrator at gain 0) are never stable.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import aeroftc
from aeroftc import _stability, regions

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def _random_loop(seed: int, n: int, m: int = 2, feedthrough: bool = False) -> aeroftc.Loop:
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - 0.5 * np.eye(n)
    B = rng.normal(size=(n, m))
    C = rng.normal(size=(m, n))
    D = 0.3 * rng.normal(size=(m, m)) if feedthrough else np.zeros((m, m))
    return aeroftc.Loop(control.ss(A, B, C, D), np.eye(m))


def _brute(loop: aeroftc.Loop, reg: aeroftc.StabilityRegion) -> tuple[np.ndarray, np.ndarray]:
    """Stable by the closed-loop eigenvalues at every node (shared classification), and the
    distance of the verdict from its tolerance (how clearly it is decided)."""
    ss = loop.state_space()
    A, B, C, D = ss.A, ss.B, ss.C, ss.D
    m = D.shape[0]
    out = np.zeros(reg.stable.shape, bool)
    margin = np.zeros(reg.stable.shape)
    for i, x in enumerate(reg.k1):
        for j, y in enumerate(reg.k2):
            g = np.ones(m)
            g[reg.channels[0]], g[reg.channels[1]] = x, y
            G = np.diag(g)
            M = np.eye(m) + G @ D
            if abs(np.linalg.det(M)) < 1e-12 * max(1.0, np.abs(G @ D).max()):
                continue                                     # ill-posed: not stable
            ev = np.linalg.eigvals(A - B @ np.linalg.solve(M, G @ C))
            tol = _stability.RTOL * max(1.0, float(np.abs(ev).max()))
            a = float(ev.real.max())
            out[i, j] = a < -tol
            margin[i, j] = abs(a + tol) / max(1.0, float(np.abs(ev).max()))
    return out, margin


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("feedthrough", [False, True])
def test_characteristic_polynomial_is_det_times_closed_loop_poles(n: int,
                                                                  feedthrough: bool) -> None:
    loop = _random_loop(10 * n + feedthrough, n, m=3, feedthrough=feedthrough)
    view = regions._view(loop)
    for ch in ((0, 1), (2, 0)):
        P = regions._characteristic_coefficients(view, ch)
        assert P.shape == (4, n + 1)
        rng = np.random.default_rng(n)
        for x, y in rng.uniform(-2, 2, size=(5, 2)):
            g = np.ones(3)
            g[ch[0]], g[ch[1]] = x, y
            G = np.diag(g)
            ss = loop.state_space()
            M = np.eye(3) + G @ ss.D
            Acl = ss.A - ss.B @ np.linalg.solve(M, G @ ss.C)
            expected = np.linalg.det(M) * np.poly(np.linalg.eigvals(Acl))[::-1]   # ascending
            got = regions._poly_on(P, np.array(x), np.array(y))
            np.testing.assert_allclose(got, expected.real, rtol=1e-9,
                                       atol=1e-11 * np.abs(expected).max())


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_hurwitz_matches_the_roots(n: int) -> None:
    rng = np.random.default_rng(n)
    roots = rng.normal(size=(400, n)) + 0j
    pairs = rng.random(400) < 0.5
    if n >= 2:                      # complex pairs in half of the cases
        roots[pairs, 1] = roots[pairs, 0].real - 1j * rng.random(pairs.sum())
        roots[pairs, 0] = np.conj(roots[pairs, 1])
    c = np.array([np.poly(r).real[::-1] for r in roots]).T * rng.choice([-1.0, 2.0], 400)
    expected = np.all(roots.real < 0, axis=1)
    np.testing.assert_array_equal(regions._hurwitz(c), expected)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4), st.booleans(), st.integers(0, 2**31 - 1))
def test_tiny_mask_equals_closed_loop_eigenvalues(n: int, feedthrough: bool, seed: int) -> None:
    loop = _random_loop(seed, n, feedthrough=feedthrough)
    try:
        reg = aeroftc.stability_region(loop, k1=(-3, 3), k2=(-3, 3), n=23)
    except aeroftc.errors.AeroftcError:
        return                                         # ill-posed at the nominal gains
    assert reg.note.startswith("closed form")
    brute, margin = _brute(loop, reg)
    # pointwise: equal wherever the eigenvalues decide clearly, and beyond one cell
    decided = margin > 1e-7
    np.testing.assert_array_equal(reg.stable[decided], brute[decided])
    far = ~reg.near_boundary(1.0)
    np.testing.assert_array_equal(reg.stable[far], brute[far])
    # one verdict per region
    np.testing.assert_array_equal(reg.region_stable[reg.labels], reg.stable)


@pytest.mark.parametrize("seed", range(6))
def test_tiny_path_agrees_with_the_frequency_sweep(seed: int, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    n = 1 + seed % 4
    loop = _random_loop(100 + seed, n, feedthrough=seed % 2 == 1)
    kw = {"k1": (-3.0, 3.0), "k2": (-3.0, 3.0), "n": 41}
    fast = aeroftc.stability_region(loop, **kw)
    monkeypatch.setattr(regions, "_TINY_STATES", 0)
    sweep = aeroftc.stability_region(loop, **kw)
    assert fast.note.startswith("closed form") and not sweep.note.startswith("closed form")
    far = ~fast.near_boundary(1.0) & ~sweep.near_boundary(1.0)
    assert far.sum() > 0.5 * far.size
    np.testing.assert_array_equal(fast.stable[far], sweep.stable[far])
    # the exact grid-line crossings of the sweep are boundary points of the closed form
    tree = fast.boundary_points
    for c in sweep.boundary:
        if c.kind != "complex":
            continue
        for x, y in zip(c.k1[::7], c.k2[::7], strict=True):
            if -3 <= x <= 3 and -3 <= y <= 3:
                d = np.min(np.hypot((tree[:, 0] - x) / 0.15, (tree[:, 1] - y) / 0.15))
                assert d <= 1.5, (x, y, d)


def test_pair_crossings_have_a_pole_on_the_axis() -> None:
    loop = _random_loop(3, 4)
    reg = aeroftc.stability_region(loop, k1=(-3, 3), k2=(-3, 3), n=61)
    cx = [c for c in reg.boundary if c.kind == "complex"]
    assert cx
    checked = 0
    for c in cx:
        for x, y, w in zip(c.k1, c.k2, c.omega, strict=True):
            ss = loop.with_gains([x, y]).state_space()
            ev = np.linalg.eigvals(ss.A - ss.B @ ss.C)
            assert np.min(np.abs(ev - 1j * w)) <= 1e-8 * max(1.0, w), (x, y, w)
            checked += 1
    assert checked >= 20


def test_integrator_line_is_marginal_not_stable() -> None:
    # an integrator in each channel: at gain 0 a pole stays at s = 0 (marginal)
    plant = control.ss(np.diag([0.0, -1.0]), np.eye(2), np.array([[1.0, 0.3], [0.2, 1.0]]), 0)
    loop = aeroftc.Loop(plant, np.eye(2))
    reg = aeroftc.stability_region(loop, k1=(0, 2), k2=(-1, 2), n=21)
    assert reg.note.startswith("closed form")
    assert not reg.stable[0, :].any()
    brute, _ = _brute(loop, reg)
    np.testing.assert_array_equal(reg.stable, brute)


def test_ill_posed_gains_are_not_stable() -> None:
    D = np.array([[1.0, 2.0], [0.5, 1.0]])
    plant = control.ss(-np.eye(2), np.eye(2), np.eye(2), D)
    loop = aeroftc.Loop(plant, np.eye(2))
    reg = aeroftc.stability_region(loop, k1=(-2, 2), k2=(-2, 2), n=5)
    assert reg.note.startswith("closed form") and "singular" in reg.note
    det = np.array([[np.linalg.det(np.eye(2) + np.diag([a, b]) @ D) for b in reg.k2]
                    for a in reg.k1])
    assert not reg.stable[np.abs(det) < 1e-12].any()
    brute, _ = _brute(loop, reg)
    np.testing.assert_array_equal(reg.stable, brute)


def test_tiny_result_object_and_methods() -> None:
    loop = _random_loop(5, 3)
    reg = aeroftc.stability_region(loop, k1=(-2, 2), k2=(-2, 2), n=21,
                                   methods=("poles", "return_difference"))
    json.dumps(reg.to_dict(), allow_nan=False)
    assert reg.region_points.shape == (reg.n_regions, 2)
    assert reg.omega.ndim == 1 and reg.unresolved == 0
    for name in reg.methods:
        assert reg.disagreement(name) == 0, name
    assert len(reg.plot().axes[0].lines) >= len(reg.boundary)


def test_discrete_and_delayed_loops_keep_the_sweep() -> None:
    A = np.array([[0.5, 0.1], [0.0, 0.3]])
    d = aeroftc.Loop(control.ss(A, np.eye(2), np.eye(2), 0, 0.1), np.eye(2))
    assert not aeroftc.stability_region(d, n=11).note.startswith("closed form")
    lp = aeroftc.Loop(control.ss(-np.eye(2), np.eye(2), np.eye(2), 0), np.eye(2),
                      delay=[0.05, 0.05])
    assert not aeroftc.stability_region(lp, n=11).note.startswith("closed form")


def test_benchmark_loops_match_the_numpy_mask() -> None:
    from bench_regions_baselines import loops, numpy_mask

    for name, loop, r1, r2 in loops():
        reg = aeroftc.stability_region(loop, r1, r2, n=41)
        far = ~reg.near_boundary(1.0)
        diff = int(np.count_nonzero((numpy_mask(loop, reg.k1, reg.k2) != reg.stable) & far))
        assert diff == 0, name


def test_characteristic_polynomial_with_poles_spread_over_decades() -> None:
    # open-loop poles at −1e-5, −0.1, −100 and −1e5: one interpolation circle (radius 1e5)
    # gave 7e-8 relative error; each coefficient is now taken from its best radius (5e-13)
    A = np.diag([-1e-5, -0.1, -100.0, -1e5])
    B = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 2.0], [3e3, 1.0]])
    C = np.array([[1.0, 0.2, 0.0, 1e-3], [0.0, 1.0, 1.0, 0.0]])
    loop = aeroftc.Loop(control.ss(A, B, C, 0), np.eye(2))
    P = regions._characteristic_coefficients(regions._view(loop), (0, 1))
    for x, y in ((0.5, 2.0), (3.0, -0.2), (1.0, 1.0)):
        ss = loop.with_gains([x, y]).state_space()
        expected = np.poly(np.linalg.eigvals(ss.A - ss.B @ ss.C)).real[::-1]
        got = regions._poly_on(P, np.array(x), np.array(y))
        np.testing.assert_allclose(got, expected, rtol=1e-9)
    reg = aeroftc.stability_region(loop, k1=(-1, 3), k2=(-1, 3), n=21)
    brute, _ = _brute(loop, reg)
    np.testing.assert_array_equal(reg.stable, brute)


@pytest.mark.parametrize("scale", [1.0, 1e-4, 1e5])
def test_a_rescaled_time_axis_gives_the_same_domain(scale: float,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # L(s·scale) = L₁(s): the same domain at every time scale.  The closed form set
    # coefficients at round-off level to zero relative to the largest one, so at 1e-4 it lost
    # c₀ (every node unstable) and at 1e5 the leading terms (found in review); the
    # coefficients are now checked against the closed loop and the sweep decides instead
    from aeroftc import regions

    rng = np.random.default_rng(0)
    B = rng.normal(size=(4, 2))
    C0 = rng.normal(size=(2, 4))
    A = np.diag([-1.0, -1.3, -1.7, -2.2]) * scale
    loop = aeroftc.Loop(control.ss(A, B, C0 * scale, 0), np.eye(2))
    fast = aeroftc.stability_region(loop, k1=(-1, 1), k2=(-1, 1), n=11)
    monkeypatch.setattr(regions, "_TINY_STATES", 0)
    sweep = aeroftc.stability_region(loop, k1=(-1, 1), k2=(-1, 1), n=11)
    assert np.array_equal(fast.stable, sweep.stable)
    assert sweep.stable.sum() == 121
    assert fast.note.startswith("closed form") == (scale == 1.0)
