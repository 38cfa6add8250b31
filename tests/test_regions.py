"""Stability domains in the gain plane (aeroftc.regions; paper 2, Fig. 3).

Evidence, each independent of the code under test:
- the bilinear coefficients reproduce ``det(I + diag(k) L)`` computed by numpy;
- every exact boundary point is a closed-loop pole on the imaginary axis
  (python-control / issue 4's ``closed_loop_poles`` of ``loop.with_gains``);
- the exact mask equals closed-loop poles at every grid point farther than one
  cell from the boundary — for the lateral example and for random loops
  (continuous, discrete, delays, integrators, feedthrough, three channels) —
  and so do paper 2's Nyquist-type methods;
- the gain-coupling example is solved by hand: boundary
  ``1 + k1 + k2 − 1.2 k1 k2 = 0``, single-loop gain margins 10 (also from issue
  4's ``loop_margins``), simultaneous instability at ``k = 2.0694``.
"""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import aeroftc
from aeroftc import regions
from aeroftc.errors import LoopError
from aeroftc.stability import closed_loop_poles, is_stable, loop_margins


def coupling_example(beta: float = 1.2) -> aeroftc.Loop:
    """``L(s) = L0/(s + 1)`` with ``L0 = [[1, 1.1], [2, 1]]`` (det L0 = 1 − 2.2 = −1.2)."""
    L0 = np.array([[1.0, 1.1], [(1.0 + beta) / 1.1, 1.0]])
    plant = control.ss(-np.eye(2), L0, np.eye(2), np.zeros((2, 2)))
    return aeroftc.Loop(plant, np.eye(2), names=["roll", "yaw"])


def brute_force(loop: aeroftc.Loop, reg: aeroftc.StabilityRegion) -> np.ndarray:
    """Closed-loop poles of python-control's feedback at every grid point."""
    sys = loop.state_space().to_control()
    out = np.zeros(reg.stable.shape, bool)
    discrete = loop.is_discrete
    for i, x in enumerate(reg.k1):
        for j, y in enumerate(reg.k2):
            k = np.ones(loop.n_channels)
            k[list(reg.channels)] = (x, y)
            p = control.feedback(sys, np.diag(k)).poles()
            tol = 1e-10 * max(1.0, float(np.abs(p).max()))
            out[i, j] = bool(np.all(np.abs(p) < 1 - tol)) if discrete else \
                bool(np.all(p.real < -tol))
    return out


# ---------------------------------------------------------------------------
# the algebra


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 4), st.integers(0, 2**31 - 1))
def test_bilinear_coefficients_reproduce_the_determinant(m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    L = rng.normal(size=(m, m, 3)) + 1j * rng.normal(size=(m, m, 3))
    ch = tuple(rng.choice(m, size=2, replace=False).tolist())
    a, b, c, d = regions.bilinear_coefficients(L, ch)
    for _ in range(3):
        x, y = rng.normal(size=2) * 3
        k = np.ones(m)
        k[list(ch)] = (x, y)
        for w in range(3):
            direct = np.linalg.det(np.eye(m) + np.diag(k) @ L[:, :, w])
            assert abs(a[w] + b[w] * x + c[w] * y + d[w] * x * y - direct) \
                <= 1e-10 * max(1.0, abs(direct)) * (1 + abs(x)) * (1 + abs(y))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_solutions_of_the_bilinear_equation_are_real_and_exact(seed: int) -> None:
    rng = np.random.default_rng(seed)
    coef = (rng.normal(size=(4, 50)) + 1j * rng.normal(size=(4, 50))) * \
        np.exp(rng.normal(size=(1, 50)))
    k1, k2 = regions._solve_bilinear(coef)
    a, b, c, d = coef
    found = 0
    for s in range(2):
        ok = np.isfinite(k1[:, s])
        found += ok.sum()
        x, y = k1[ok, s], k2[ok, s]
        res = a[ok] + b[ok] * x + c[ok] * y + d[ok] * x * y
        size = np.abs(a[ok]) + np.abs(b[ok] * x) + np.abs(c[ok] * y) + np.abs(d[ok] * x * y)
        assert np.all(np.abs(res) <= 1e-9 * size)
    # the quadratic Im((a + b k1) conj(c + d k1)) = 0 has real roots iff its discriminant
    # is >= 0; count them independently with numpy.roots
    expected = 0
    for w in range(50):
        q = [(b[w] * np.conj(d[w])).imag,
             (a[w] * np.conj(d[w])).imag + (b[w] * np.conj(c[w])).imag,
             (a[w] * np.conj(c[w])).imag]
        r = np.roots(q)
        expected += int(np.sum(np.abs(r.imag) <= 1e-9 * (1 + np.abs(r))))
    assert abs(found - expected) <= 2          # tangencies may be counted either way


# ---------------------------------------------------------------------------
# paper 2's remark made concrete


def test_coupling_example_by_hand() -> None:
    loop = coupling_example()
    # loop-at-a-time gain margins (issue 4's implementation, independent of regions):
    # l_1 = (s − 0.2)/((s + 1)(s + 2)), crossing at ω = 0 with l_1(0) = −0.1 -> margin 10
    mg = loop_margins(loop)
    assert mg[0].gain_margin == pytest.approx(10.0, rel=1e-6)
    assert mg[1].gain_margin == pytest.approx(10.0, rel=1e-6)
    reg = aeroftc.stability_region(loop, k1=(0, 12), k2=(0, 12), n=49,
                                   methods=regions.METHODS)
    # well inside each single-loop margin, a simultaneous change destabilises
    assert reg.is_stable(1.0, 9.5) and reg.is_stable(9.5, 1.0)
    assert not reg.is_stable(2.25, 2.25)
    assert not is_stable(loop.with_gains([2.25, 2.25]))          # independent check
    assert is_stable(loop.with_gains([1.0, 9.5])) and is_stable(loop.with_gains([9.5, 1.0]))
    # the exact boundary is the real-root hyperbola 1 + k1 + k2 − 1.2 k1 k2 = 0
    real = [c for c in reg.boundary if c.kind == "real"]
    assert real and not [c for c in reg.boundary if c.kind == "complex"]
    for c in real:
        assert np.allclose(1 + c.k1 + c.k2 - 1.2 * c.k1 * c.k2, 0, atol=1e-9)
    k_diag = (2 + math.sqrt(4 + 4 * 1.2)) / (2 * 1.2)           # 2.0694
    pts = np.concatenate([np.column_stack([c.k1, c.k2]) for c in real])
    step = max(float(np.max(np.hypot(np.diff(c.k1), np.diff(c.k2)))) for c in real)
    assert np.min(np.hypot(pts[:, 0] - k_diag, pts[:, 1] - k_diag)) <= step
    assert k_diag == pytest.approx(2.0694, abs=1e-4)
    for name in reg.methods:
        assert reg.disagreement(name) == 0, name


# ---------------------------------------------------------------------------
# the lateral example (paper 2, Fig. 3)


@pytest.fixture(scope="module")
def lateral() -> tuple[aeroftc.Loop, aeroftc.StabilityRegion]:
    loop = aeroftc.lateral_example()
    reg = aeroftc.stability_region(loop, k1=(0, 8), k2=(0, 50), n=41,
                                   channels=("rudder", "aileron"), methods=regions.METHODS)
    return loop, reg


def test_lateral_all_methods_agree_with_the_exact_domain(lateral) -> None:
    loop, reg = lateral
    assert reg.channel_names == ("rudder", "aileron")
    assert set(reg.methods) == {"loop_at_a_time[rudder]", "loop_at_a_time[aileron]",
                                "return_difference", "characteristic_loci", "poles"}
    far = ~reg.near_boundary(1.0)
    # the comparison covers most points (issue 17: the coupled example's curved boundary
    # and notch leave 79 % of the 41 x 41 grid farther than one cell from it)
    assert far.sum() > 0.75 * far.size
    for name in reg.methods:
        assert reg.disagreement(name) == 0, name
    assert reg.is_stable(1.0, 1.0)
    assert 0.3 < reg.stable.mean() < 0.9              # both stable and unstable parts shown
    # the mask came from the boundary: one pole test per region, far fewer than points
    assert reg.region_points.shape == (reg.n_regions, 2)
    assert reg.n_regions < 0.1 * reg.stable.size


def test_lateral_mask_equals_python_control_poles(lateral) -> None:
    loop, reg = lateral
    coarse = aeroftc.stability_region(loop, k1=(0, 8), k2=(0, 50), n=15, methods=())
    bf = brute_force(loop, coarse)
    far = ~coarse.near_boundary(1.0)
    assert np.array_equal(bf[far], coarse.stable[far])


def test_boundary_points_are_closed_loop_poles_on_the_axis(lateral) -> None:
    loop, reg = lateral
    cx = [c for c in reg.boundary if c.kind == "complex"]
    assert cx
    rng = np.random.default_rng(1)
    checked = 0
    for c in cx:
        for idx in rng.choice(c.k1.size, size=min(3, c.k1.size), replace=False):
            x, y, w = c.k1[idx], c.k2[idx], c.omega[idx]
            lk = loop.with_gains([x, y])
            # exact delays: det(I + L_k(jω)) = 0
            Lw = lk.frequency_response_array([w])[:, :, 0]
            scale = np.prod(1 + np.abs(Lw).sum(axis=1))
            assert abs(np.linalg.det(np.eye(2) + Lw)) < 1e-6 * scale
            # and a closed-loop pole (delays by Padé, order 8) sits at ±jω
            p = closed_loop_poles(lk)
            assert np.min(np.abs(p - 1j * w)) < 1e-3 * max(1.0, w)
            checked += 1
    # the real-root curve: a closed-loop pole at s = 0
    for c in reg.boundary:
        if c.kind == "real" and c.k1.size:
            i = c.k1.size // 2
            p = closed_loop_poles(loop.with_gains([c.k1[i], c.k2[i]]))
            assert np.min(np.abs(p)) < 1e-6
    assert checked >= 3


def test_methods_boundaries_lie_on_the_exact_boundary(lateral) -> None:
    loop, reg = lateral
    for name in ("loop_at_a_time[rudder]", "loop_at_a_time[aileron]"):
        dom = reg.methods[name]
        assert dom.k1.size > 10
        h = np.array([reg.k1[1] - reg.k1[0], reg.k2[1] - reg.k2[0]])
        tree_pts = reg.boundary_points
        d = np.min(np.hypot((dom.k1[:, None] - tree_pts[None, :, 0]) / h[0],
                            (dom.k2[:, None] - tree_pts[None, :, 1]) / h[1]), axis=1)
        assert np.all(d < 0.5), name                  # within half a cell of the exact curve


def test_with_gains_and_is_stable_agree(lateral) -> None:
    loop, reg = lateral
    far = ~reg.near_boundary(1.0)
    rng = np.random.default_rng(0)
    idx = np.argwhere(far)
    for i, j in idx[rng.choice(len(idx), size=6, replace=False)]:
        lk = loop.with_gains([reg.k1[i], reg.k2[j]], channels=["rudder", "aileron"])
        assert is_stable(lk) == reg.stable[i, j]


# ---------------------------------------------------------------------------
# random loops


def random_loop(rng: np.random.Generator, *, discrete: bool, delay: bool, integrator: bool,
                m: int = 2, feedthrough: bool = False) -> aeroftc.Loop:
    n = int(rng.integers(2, 5))
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.1, 1.0)) * np.eye(n)
    if rng.random() < 0.3:
        A += rng.uniform(0.0, 1.2) * np.eye(n)                 # sometimes unstable
    B, C = rng.normal(size=(n, m)), rng.normal(size=(m, n))
    D = 0.5 * rng.normal(size=(m, m)) if feedthrough else np.zeros((m, m))
    P = control.ss(A, B, C, D)
    dt = 0.1 if discrete else 0
    if discrete:
        P = control.c2d(P, dt)
    if integrator:
        Ak = np.eye(m) if discrete else np.zeros((m, m))
        Bk = np.eye(m) * (dt if discrete else 1.0)
        K = control.ss(Ak, Bk, rng.normal(size=(m, m)), rng.normal(size=(m, m)), dt)
    else:
        K = rng.normal(size=(m, m))
    kw = {"delay": rng.uniform(0.01, 0.3, size=m)} if delay else {}
    return aeroftc.Loop(P, K, **kw)


CASES = [
    dict(discrete=False, delay=False, integrator=False),
    dict(discrete=False, delay=False, integrator=True),
    dict(discrete=False, delay=True, integrator=True),
    dict(discrete=True, delay=False, integrator=False),
    dict(discrete=True, delay=False, integrator=True),
    dict(discrete=False, delay=False, integrator=False, feedthrough=True),
    dict(discrete=True, delay=False, integrator=False, feedthrough=True),
    dict(discrete=False, delay=True, integrator=False, m=3),
]


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(k for k, v in c.items() if v))
def test_random_loops_all_methods_agree(case: dict, seed: int) -> None:
    rng = np.random.default_rng(1000 * seed + 17)
    loop = random_loop(rng, **case)
    ch = (2, 0) if loop.n_channels == 3 else (0, 1)
    reg = aeroftc.stability_region(loop, k1=(-3, 3), k2=(-3, 3), channels=ch,
                                   n=11 if loop.n_channels == 3 else 17,
                                   methods=regions.METHODS)
    for name in reg.methods:
        assert reg.disagreement(name) == 0, name
    json.dumps(reg.to_dict(), allow_nan=False)     # strict JSON (ω = inf becomes null)
    if case.get("feedthrough") and not case["discrete"]:   # ill-posed k: the ω → ∞ conic
        assert any(c.kind == "infinity" for c in reg.boundary)
    if seed == 0:                                  # and python-control's feedback poles
        bf = brute_force(loop, reg)
        far = ~reg.near_boundary(1.0)
        assert np.array_equal(bf[far], reg.stable[far])


def test_output_scaling_by_exchanging_plant_and_controller() -> None:
    # gains at the plant outputs: u = −K diag(k) y.  The docs say: Loop(controller, plant).
    rng = np.random.default_rng(7)
    A = rng.normal(size=(3, 3)) - 2.5 * np.eye(3)
    P = control.ss(A, rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), np.zeros((2, 2)))
    K = rng.normal(size=(2, 2))
    reg = aeroftc.stability_region(aeroftc.Loop(K, P), k1=(-3, 3), k2=(-3, 3), n=15,
                                   methods=())
    far = ~reg.near_boundary(1.0)
    for i, x in enumerate(reg.k1):
        for j, y in enumerate(reg.k2):
            if far[i, j]:
                direct = aeroftc.Loop(P, K @ np.diag([x, y]))
                assert is_stable(direct) == reg.stable[i, j]


def test_integrator_axis_is_unstable_without_a_test() -> None:
    # with an integrator in every channel, gain 0 on a channel leaves a pole at s = 0
    loop = aeroftc.lateral_example()
    reg = aeroftc.stability_region(loop, k1=(0, 4), k2=(0, 4), n=11, methods=())
    assert not reg.stable[0, :].any() and not reg.stable[:, 0].any()
    assert reg.stable[1:, 1:].all()
    assert reg.n_regions >= 21 and reg.region_stable.sum() == 1


# ---------------------------------------------------------------------------
# results, figures, bad input


def test_result_to_dict_is_json(lateral) -> None:
    _, reg = lateral
    d = reg.to_dict()
    text = json.dumps(d, allow_nan=False, default=float)
    back = json.loads(text)
    assert np.array_equal(np.array(back["stable"], bool), reg.stable)
    assert back["channels"] == ["rudder", "aileron"]
    assert set(back["methods"]) == set(reg.methods)


def test_plot_overlays_every_method(lateral) -> None:
    from aeroftc.plots import plot_stability_region

    _, reg = lateral
    fig = plot_stability_region(reg)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for name in reg.methods:
        assert name.replace("_", " ") in labels
    assert len(ax.lines) >= len(reg.boundary)


@pytest.mark.parametrize("kw, match", [
    (dict(k1=(1, 0)), "lo < hi"),
    (dict(k1=(0, float("nan"))), "lo < hi"),
    (dict(k1="ab"), "pair"),
    (dict(channels=(0, 0)), "different"),
    (dict(channels=("rudder", "elevator")), "unknown channel"),
    (dict(channels=(0, 5)), "not an index"),
    (dict(channels=(0,)), "two channels"),
    (dict(n=2), "n is"),
    (dict(n=True), "n is"),
    (dict(methods=("nyquist",)), "unknown method"),
])
def test_bad_input(kw: dict, match: str) -> None:
    loop = aeroftc.lateral_example()
    args = dict(k1=(0, 1), k2=(0, 1), n=5, methods=())
    args.update(kw)
    with pytest.raises(LoopError, match=match):
        aeroftc.stability_region(loop, **args)


def test_not_a_loop() -> None:
    with pytest.raises(LoopError, match="expected an aeroftc.Loop"):
        aeroftc.stability_region(np.eye(2))
    with pytest.raises(ValueError):                    # LoopError is a ValueError
        aeroftc.stability_region(aeroftc.Loop(control.tf([1.0], [1.0, 1.0]), 1.0))


@pytest.mark.parametrize("case", ["continuous", "discrete"])
def test_undamped_open_loop_mode_mask_equals_the_poles(case: str) -> None:
    # regression (review): open-loop poles at ±2j (or e^{±0.5j}); det(I + L) is infinite there
    # and the D-decomposition from L(jω) merged two regions (980 of 3721 nodes wrong).  With
    # the polynomial form the mask must equal the poles'.
    A = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    if case == "continuous":
        plant = control.ss(A, B, C, 0)
    else:
        c, s_ = np.cos(0.5), np.sin(0.5)
        Ad = np.array([[c, s_, 0.0], [-s_, c, 0.0], [0.0, 0.0, 0.5]])
        plant = control.ss(Ad, 0.1 * B, C, 0, 0.1)
    lp = aeroftc.Loop(plant, np.array([[1.0, 0.2], [0.0, 1.0]]))
    r = aeroftc.stability_region(lp, k1=(-2, 3), k2=(-2, 3), n=31)
    assert r.note
    by_poles = np.array([[aeroftc.is_stable(lp.with_gains([a, b])) for b in r.k2] for a in r.k1])
    far = ~r.near_boundary()
    assert far.sum() > 0.5 * far.size
    np.testing.assert_array_equal(r.stable[far], by_poles[far])


# ---------------------------------------------------------------------------
# undamped open-loop modes: the exact D-decomposition (issue 11)


def _oscillator_loop(case: str, K: np.ndarray | None = None) -> aeroftc.Loop:
    """Open-loop poles ±2j (or e^{±0.5j}) and one stable pole; the review's MIMO oscillator."""
    A = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    K = np.array([[1.0, 0.2], [0.0, 1.0]]) if K is None else K
    if case == "continuous":
        return aeroftc.Loop(control.ss(A, B, C, 0), K)
    c, s_ = np.cos(0.5), np.sin(0.5)
    Ad = np.array([[c, s_, 0.0], [-s_, c, 0.0], [0.0, 0.0, 0.5]])
    return aeroftc.Loop(control.ss(Ad, 0.1 * B, C, 0, 0.1), K)


def _abscissa(loop: aeroftc.Loop, k: list[float]) -> float:
    """Closed-loop spectral abscissa (max Re p, or max |p| − 1) of loop.with_gains(k)."""
    ss = loop.with_gains(k).state_space()
    Acl = ss.A - ss.B @ np.linalg.solve(np.eye(ss.D.shape[0]) + ss.D, ss.C)
    ev = np.linalg.eigvals(Acl)
    return float(np.abs(ev).max() - 1.0) if loop.is_discrete else float(ev.real.max())


def _bisected_crossings(loop: aeroftc.Loop, reg: aeroftc.StabilityRegion,
                        step: int = 3) -> list[tuple[float, float, bool]]:
    """Where the closed-loop abscissa changes sign between neighbouring grid nodes, bisected.

    Independent of the D-decomposition: only closed-loop eigenvalues.  Returns (k1, k2,
    on_row) with the bisected gain to ~1e-15.
    """
    out = []
    for axis in (0, 1):
        for j in range(0, (reg.k2 if axis == 0 else reg.k1).size, step):
            line = reg.k1 if axis == 0 else reg.k2
            fixed = float((reg.k2 if axis == 0 else reg.k1)[j])

            def f(x: float, axis: int = axis, fixed: float = fixed) -> float:
                return _abscissa(loop, [x, fixed] if axis == 0 else [fixed, x])

            vals = [f(float(x)) for x in line]
            for i in range(line.size - 1):
                a, b, fa, fb = float(line[i]), float(line[i + 1]), vals[i], vals[i + 1]
                if fa == 0 or fb == 0 or np.sign(fa) == np.sign(fb):
                    continue
                for _ in range(60):
                    mid = 0.5 * (a + b)
                    fm = f(mid)
                    if np.sign(fm) == np.sign(fa):
                        a, fa = mid, fm
                    else:
                        b = mid
                x = 0.5 * (a + b)
                out.append((x, fixed, True) if axis == 0 else (fixed, x, False))
    return out


@pytest.mark.parametrize("case", ["continuous", "discrete"])
def test_undamped_mode_boundary_is_exact(case: str) -> None:
    # the mask changes along every grid line where a closed-loop pole crosses the boundary;
    # bisecting the closed-loop eigenvalues there gives the exact crossing, which must be
    # among the region's boundary points to 1e-9 relative
    lp = _oscillator_loop(case)
    span = (-2, 3) if case == "continuous" else (-20, 30)
    reg = aeroftc.stability_region(lp, k1=span, k2=span, n=30)
    assert "det(sI − A)" in reg.note                    # the D-decomposition, not a pole mask
    crossings = _bisected_crossings(lp, reg, step=2)
    assert len(crossings) >= 10
    bp = reg.boundary_points
    for x, y, on_row in crossings:
        same = np.abs(bp[:, 1] - y) <= 1e-12 * max(1.0, abs(y)) if on_row else \
            np.abs(bp[:, 0] - x) <= 1e-12 * max(1.0, abs(x))
        assert same.any(), (x, y)
        near = np.min(np.abs(bp[same, 0] - x) if on_row else np.abs(bp[same, 1] - y))
        assert near <= 1e-9 * max(1.0, abs(x if on_row else y)), (x, y, near)


@pytest.mark.parametrize("case", ["continuous", "discrete"])
def test_undamped_mode_curve_points_have_a_pole_on_the_boundary(case: str) -> None:
    lp = _oscillator_loop(case)
    reg = aeroftc.stability_region(lp, k1=(-2, 3), k2=(-2, 3), n=31)
    checked = 0
    for c in reg.boundary:
        if c.kind != "complex":
            continue
        for x, y, w in zip(c.k1[::5], c.k2[::5], c.omega[::5], strict=True):
            ss = lp.with_gains([x, y]).state_space()
            ev = np.linalg.eigvals(ss.A - ss.B @ ss.C)
            target = 1j * w if case == "continuous" else np.exp(1j * w * 0.1)
            assert np.min(np.abs(ev - target)) <= 1e-9 * max(1.0, abs(target)), (x, y, w)
            checked += 1
    assert checked >= 10


@settings(max_examples=10, deadline=None)
@given(st.floats(0.3, 5.0), st.booleans(), st.booleans(), st.integers(0, 2**31 - 1))
def test_random_undamped_loops_mask_equals_brute_force(w0: float, discrete: bool,
                                                       feedthrough: bool, seed: int) -> None:
    # a pair ±j w0 (e^{±j w0 T}) plus a random stable part, random input/output maps and
    # feedthrough, three channels with (2, 0) scaled: the mask from the D-decomposition
    # equals the closed-loop eigenvalues (shared classification) at every node farther
    # than one cell from the boundary
    from aeroftc import _stability

    rng = np.random.default_rng(seed)
    n_st, m = 3, 3
    A = np.zeros((2 + n_st, 2 + n_st))
    A[:2, :2] = [[0.0, w0], [-w0, 0.0]]
    A[2:, 2:] = -np.diag(rng.uniform(0.5, 3.0, n_st)) + 0.3 * rng.normal(size=(n_st, n_st))
    A[2:, 2:] -= max(0.0, float(np.linalg.eigvals(A[2:, 2:]).real.max()) + 0.3) * np.eye(n_st)
    B = rng.normal(size=(2 + n_st, m))
    C = rng.normal(size=(m, 2 + n_st))
    D = 0.3 * rng.normal(size=(m, m)) if feedthrough else np.zeros((m, m))
    plant = control.ss(A, B, C, D)
    if discrete:
        plant = control.c2d(plant, 0.1)
    try:
        lp = aeroftc.Loop(plant, np.eye(m))
    except LoopError:                                  # I + D singular at the nominal gains
        return
    ch = (2, 0)
    reg = aeroftc.stability_region(lp, k1=(-2, 2), k2=(-2, 2), n=15, channels=ch)
    assert "det(sI − A)" in reg.note
    brute = np.zeros(reg.stable.shape, bool)
    for i, x in enumerate(reg.k1):
        for j, y in enumerate(reg.k2):
            k = np.ones(m)
            k[list(ch)] = (x, y)
            ss = lp.with_gains(k).state_space()
            Acl = ss.A - ss.B @ np.linalg.solve(np.eye(m) + ss.D, ss.C)
            brute[i, j] = _stability.classify(np.linalg.eigvals(Acl), discrete=discrete).stable
    far = ~reg.near_boundary(1.0)
    np.testing.assert_array_equal(reg.stable[far], brute[far])


def test_undamped_mode_the_gains_cannot_move_is_marginal_everywhere() -> None:
    # the oscillator sits in a third channel kept at gain 1 and drives nothing else: every
    # gain pair leaves a closed-loop pole at ±2j — marginal, never stable
    A = np.zeros((4, 4))
    A[:2, :2] = [[0.0, 2.0], [-2.0, 0.0]]
    A[2:, 2:] = -np.eye(2)
    B = np.zeros((4, 3))
    B[2, 0], B[3, 1], B[0, 2] = 1.0, 1.0, 1.0
    C = np.zeros((3, 4))
    C[0, 2], C[1, 3], C[2, 1] = 1.0, 1.0, 0.0          # the mode is not observed
    lp = aeroftc.Loop(control.ss(A, B, C, 0), np.eye(3))
    reg = aeroftc.stability_region(lp, k1=(0, 2), k2=(0, 2), n=11)
    assert not reg.stable.any()
    assert "cannot" in reg.note


# ---------------------------------------------------------------------------
# ill-posed gains: I + diag(k) D singular


def test_singular_feedthrough_at_the_nominal_gains_is_a_clear_error() -> None:
    from aeroftc.errors import AeroftcError

    with pytest.raises(AeroftcError, match="algebraic loop"):
        aeroftc.stability_region(aeroftc.Loop(np.eye(2), -np.eye(2)), k1=(0, 2), k2=(0, 2))


def test_static_loop_with_singular_gains_in_the_grid_gives_an_answer() -> None:
    # D = [[1, 2], [0.5, 1]]: det(I + diag(k) D) = 1 + k1 + k2 vanishes at four grid nodes.
    # Those gains are ill-posed (not stable); every method runs without
    # "Singular matrix" and agrees with the well-posedness test away from the conic.
    D = np.array([[1.0, 2.0], [0.5, 1.0]])
    lp = aeroftc.Loop(D, np.eye(2))
    reg = aeroftc.stability_region(lp, k1=(-2, 2), k2=(-2, 2), n=5, methods=regions.METHODS)
    det = np.array([[np.linalg.det(np.eye(2) + np.diag([a, b]) @ D) for b in reg.k2]
                    for a in reg.k1])
    ill = np.abs(det) < 1e-12
    assert ill.sum() == 4                               # k1 + k2 = −1
    assert not reg.stable[ill].any() and reg.stable[~ill].all()   # no states: no poles
    assert "singular" in reg.note
    for dom in reg.methods.values():                   # every method: ill-posed is not stable
        assert not dom.stable[ill].any(), dom.method


def _static_loop_file(path, D: str) -> str:  # type: ignore[no-untyped-def]
    path.write_text(f'name = "static"\nchannels = ["a", "b"]\n\n[plant]\ngain = {D}\n\n'
                    '[controller]\ngain = [[1.0, 0.0], [0.0, 1.0]]\n', encoding="utf-8")
    return str(path)


def test_cli_region_on_a_static_loop_with_singular_feedthrough(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from typer.testing import CliRunner

    from aeroftc.cli import app

    runner = CliRunner()
    # singular at the nominal gains: one clear line, exit 2, no traceback
    bad = _static_loop_file(tmp_path / "bad.toml", "[[-1.0, 0.0], [0.0, -1.0]]")
    res = runner.invoke(app, ["region", "--loop", bad, "--k1", "0:2", "--k2", "0:2",
                              "--n", "5"])
    assert res.exit_code == 2, res.output
    assert "algebraic loop" in res.output and "Traceback" not in res.output
    assert res.exception is None or isinstance(res.exception, SystemExit)
    # singular at some grid nodes only: an answer, with every method, saying so
    ok = _static_loop_file(tmp_path / "ok.toml", "[[1.0, 2.0], [0.5, 1.0]]")
    res = runner.invoke(app, ["region", "--loop", ok, "--k1=-2:2", "--k2=-2:2", "--n", "5",
                              "--methods", "all", "--json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert "singular" in obj["note"]
    assert np.array(obj["stable"]).sum() == 21


def test_undamped_mode_with_continuous_delays_is_exact() -> None:
    # the state space holds only Padé approximants, so the block determinant is taken per
    # frequency with the exact e^{−jωτ}: every boundary point has det(I + L_k(jω)) = 0 with
    # the loop's own (exact-delay) frequency response, and the mask equals the closed-loop
    # poles (Padé order 8, far from the boundary)
    A = np.array([[0.0, 2.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    lp = aeroftc.Loop(control.ss(A, B, C, 0), np.array([[1.0, 0.2], [0.0, 1.0]]),
                      delay=[0.05, 0.1], gains=[1.0, 1.3])
    r = aeroftc.stability_region(lp, k1=(-2, 3), k2=(-2, 3), n=21)
    assert "exact delays" in r.note
    by_poles = np.array([[aeroftc.is_stable(lp.with_gains([a, b])) for b in r.k2] for a in r.k1])
    far = ~r.near_boundary()
    np.testing.assert_array_equal(r.stable[far], by_poles[far])
    checked = 0
    for c in r.boundary:
        if c.kind != "complex":
            continue
        for x, y, w in zip(c.k1[::5], c.k2[::5], c.omega[::5], strict=True):
            if abs(w - 2.0) < 1e-3:                     # L(jω) itself is infinite at ω₀
                continue
            L = lp.with_gains([x, y]).frequency_response_array([w])[:, :, 0]
            assert abs(np.linalg.det(np.eye(2) + L)) <= 1e-9 * (1 + np.abs(L).max()) ** 2
            checked += 1
    assert checked >= 10
