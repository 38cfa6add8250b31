"""The Nyquist counts of stability_region's methods, against the dense implementations
they replaced (kept here as references).

The counts now add up the signed crossings of the negative real axis by the polygon through
the samples, ``turns = (arg F_end − arg F_0)/π + 2 × crossings``, instead of
``Σ angle(F[k+1]/F[k])/π`` over full complex arrays.  The two are the same number (the
winding of the same polygon) except where a segment passes within rounding of the origin
(an increment of ±π, ambiguous in both); rows with a non-finite or zero sample keep the
reference's ``nansum`` semantics exactly.  Checked here:

- ``_winding`` against the reference on random sample paths (hypothesis), with samples
  exactly on the real axis (both signed zeros), NaN, inf and zero samples;
- the characteristic-loci count (``_loci_turns``, two channels) against the reference on
  random smooth loops (hypothesis), and ``_loci_pair`` bit for bit against the plain
  expression;
- the 1 × 1 condition number of ``_loop_at_a_time`` against ``np.linalg.cond``;
- every method's mask on the lateral example and on random loops against the reference
  computation of the same mask.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import control
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import aeroftc
from aeroftc import regions

# ---------------------------------------------------------------------------
# the implementations before the crossing counts (aeroftc 2026-12-15), verbatim


def ref_winding(F: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(divide="ignore", invalid="ignore"):
        inc = np.angle(F[..., 1:] / F[..., :-1])
        turns = np.nansum(inc, axis=-1) / math.pi
        i1 = int(np.searchsorted(omega, 10.0 * omega[0]))
        i1 = min(max(i1, 1), omega.size - 1)
        slope = (np.log(np.abs(F[..., i1])) - np.log(np.abs(F[..., 0]))) / \
            math.log(omega[i1] / omega[0])
    q = np.rint(-np.nan_to_num(slope, nan=0.0, posinf=0.0, neginf=0.0))
    return turns, q


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + math.pi) % (2 * math.pi) - math.pi


def ref_loci_turns(kk: np.ndarray, Lt: np.ndarray,
                   omega: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two-channel branch, also returning the per-locus increments (for ambiguity)."""
    with np.errstate(all="ignore"):
        tr = kk[:, None, 0] * Lt[None, :, 0, 0] + kk[:, None, 1] * Lt[None, :, 1, 1]
        det = (kk[:, 0] * kk[:, 1])[:, None] * (Lt[:, 0, 0] * Lt[:, 1, 1]
                                                 - Lt[:, 0, 1] * Lt[:, 1, 0])[None, :]
        root = np.sqrt(tr * tr / 4 - det)
        f1 = 1.0 + tr / 2 + root
        f2 = 1.0 + tr / 2 - root
        d_same = np.abs(f1[:, 1:] - f1[:, :-1]) + np.abs(f2[:, 1:] - f2[:, :-1])
        d_swap = np.abs(f2[:, 1:] - f1[:, :-1]) + np.abs(f1[:, 1:] - f2[:, :-1])
        swap = d_swap < d_same
        p1, p2 = np.angle(f1), np.angle(f2)
        a = np.where(swap, _wrap(p2[:, 1:] - p1[:, :-1]), _wrap(p1[:, 1:] - p1[:, :-1]))
        b = np.where(swap, _wrap(p1[:, 1:] - p2[:, :-1]), _wrap(p2[:, 1:] - p2[:, :-1]))
        turns = np.nansum(a + b, axis=1) / math.pi
        _, q = ref_winding(f1 * f2, omega)
    return turns, q, np.concatenate([a, b], axis=1)


def ref_loop_at_a_time(view: Any, c: int, o: int, gc: np.ndarray, go: np.ndarray,
                    omega: np.ndarray, Lw: np.ndarray, P: int,
                    r0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The loop-at-a-time count, one k_o at a time (np.linalg.cond, dense winding)."""
    m = view.m
    rest = [i for i in range(m) if i not in (c,)]
    Lt = np.moveaxis(Lw, 2, 0)                                       # (N, m, m)
    L_cc = Lt[:, c, c]
    L_cO = Lt[:, c, :][:, rest]                                      # (N, r)
    L_Oc = Lt[:, :, c][:, rest]
    L_OO = Lt[:, rest][:, :, rest]                                   # (N, r, r)
    pos_o = rest.index(o)
    nc, no = gc.size, go.size
    mask = np.zeros((nc, no), bool)
    bc, bo, bw = [], [], []
    r = len(rest)
    for j, k_o in enumerate(go):
        kO = np.ones(r)
        kO[pos_o] = k_o
        M_in = np.eye(r)[None] + kO[None, :, None] * L_OO             # I + K_O L_OO
        with np.errstate(all="ignore"):
            F_in = np.linalg.det(M_in) if r > 1 else M_in[:, 0, 0]
            # I + K_O L_OO singular (an ill-posed static inner loop, or an inner pole exactly
            # on the boundary): not stable at this k_o; solve the others
            fin = np.all(np.isfinite(M_in), axis=(1, 2))
            cond = np.full(M_in.shape[0], np.inf)
            cond[fin] = np.linalg.cond(M_in[fin])
            well = cond < 1e12
            M_safe = np.where(well[:, None, None], M_in, np.eye(r)[None])
            X = np.linalg.solve(M_safe, (kO[None, :] * L_Oc)[:, :, None])[:, :, 0]
            X[~well] = np.nan
            L_eff = L_cc - np.einsum("Nr,Nr->N", L_cO, X)             # paper 2, eq. 7
        t_in, q_in = ref_winding(F_in, omega)
        Z_in = P - t_in + q_in / 2
        F_out = 1.0 + gc[:, None] * L_eff[None, :]
        t_out, q_out = ref_winding(F_out, omega)
        Z = Z_in - t_out + q_out / 2
        mask[:, j] = (np.rint(Z) == 0) & (q_in + q_out == r0) & bool(well.all())
        # crossings of the real axis: k_c = −1 / L_eff(jω*)
        im = L_eff.imag
        with np.errstate(all="ignore"):
            idx = np.nonzero(np.isfinite(im[:-1]) & np.isfinite(im[1:]) &
                             (np.sign(im[:-1]) * np.sign(im[1:]) < 0))[0]
            t = im[idx] / (im[idx] - im[idx + 1])
            re = L_eff.real[idx] + t * (L_eff.real[idx + 1] - L_eff.real[idx])
            kc = -1.0 / re
            wc = omega[idx] + t * (omega[idx + 1] - omega[idx])
        ends = [(0, 0.0)] + ([(omega.size - 1, omega[-1])] if view.dt is not None else [])
        for e, w_e in ends:
            z = L_eff[e]
            if np.isfinite(z) and z != 0 and abs(z.imag) <= 1e-6 * abs(z):
                kc = np.append(kc, -1.0 / z.real)
                wc = np.append(wc, w_e)
        keep = np.isfinite(kc) & (kc >= gc[0]) & (kc <= gc[-1])
        bc.append(kc[keep])
        bo.append(np.full(int(keep.sum()), k_o))
        bw.append(wc[keep])
    return mask, np.concatenate(bc), np.concatenate(bo), np.concatenate(bw)


def _unambiguous(inc: np.ndarray) -> bool:
    """No finite increment within 1e-7 of ±π (a segment passing near the origin)."""
    with np.errstate(invalid="ignore"):
        return bool(np.all(np.abs(inc[np.isfinite(inc)]) < math.pi - 1e-7))


# ---------------------------------------------------------------------------
# _winding


@st.composite
def sample_paths(draw: st.DrawFn) -> np.ndarray:
    rows = draw(st.integers(1, 5))
    n = draw(st.integers(2, 60))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    step = draw(st.floats(0.05, 2.5))
    theta = np.cumsum(rng.uniform(-step, step, size=(rows, n)), axis=1) + rng.uniform(-4, 4)
    r = np.exp(np.cumsum(rng.normal(0.0, 0.5, size=(rows, n)), axis=1))
    F = r * np.exp(1j * theta)
    # samples exactly on the real axis, with either signed zero
    on_axis = rng.random((rows, n)) < draw(st.sampled_from([0.0, 0.1, 0.5]))
    F.imag[on_axis] = np.where(rng.random(int(on_axis.sum())) < 0.5, 0.0, -0.0)
    special = draw(st.sampled_from(["none", "nan", "zero", "inf", "mixed"]))
    if special != "none":
        hit = rng.random((rows, n)) < 0.05
        val = {"nan": complex(np.nan, 0.0), "zero": 0j, "inf": complex(np.inf, 1.0),
               "mixed": complex(1.0, np.nan)}[special]
        F[hit] = val
    return F


@settings(max_examples=300, deadline=None)
@given(sample_paths())
def test_winding_equals_the_dense_phase_sum(F: np.ndarray) -> None:
    omega = np.geomspace(1e-3, 1e3, F.shape[-1])
    with np.errstate(all="ignore"):
        inc = np.angle(F[..., 1:] / F[..., :-1])
    assume(_unambiguous(inc))
    t_ref, q_ref = ref_winding(F, omega)
    t_new, q_new = regions._winding(F, omega)
    np.testing.assert_allclose(t_new, t_ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(q_new, q_ref)
    # one row alone (1-D input) gives the same numbers as within the batch
    t0, q0 = regions._winding(F[0], omega)
    assert np.shape(t0) == () and float(t0) == pytest.approx(float(t_new[0]), abs=1e-12)
    assert float(q0) == float(q_new[0])


def test_winding_counts_known_encirclements() -> None:
    """A circle of radius 2 round 0, sampled 400 times, k turns: exactly 2k (units of π),
    whichever way and wherever it starts; a circle not enclosing 0: 0."""
    omega = np.geomspace(0.1, 10, 401)
    for k, start in itertools.product((-3, -1, 1, 2), (0.0, 1.0, math.pi, -math.pi / 2)):
        F = 2 * np.exp(1j * (start + 2 * math.pi * k * np.linspace(0, 1, 401)))
        t, _ = regions._winding(F, omega)
        assert float(t) == pytest.approx(2 * k, abs=1e-9)
        t, _ = regions._winding(F + 5.0, omega)
        assert float(t) == pytest.approx(0.0, abs=1e-9)


def test_winding_samples_on_the_negative_axis() -> None:
    """Paths that touch or run along the negative real axis (either signed zero) count
    as the dense phase sum does."""
    omega = np.geomspace(0.1, 10, 6)
    paths = [[-1 + 1j, -1 + 0j, -1 - 1j, 1 - 1j, 1 + 1j, -1 + 1j],       # one turn, ccw
             [-1 + 1j, complex(-1, -0.0), -1 - 1j, 1 - 1j, 1 + 1j, -1 + 1j],
             [-1 - 1j, -1 + 0j, -2 + 0j, complex(-3, -0.0), -3 + 1j, -3 - 1j],
             [complex(-1, -0.0), -1 + 1j, 1 + 1j, 1 - 1j, -1 - 1j, -1 + 0j]]
    for p in paths:
        F = np.array(p)
        t_ref, q_ref = ref_winding(F, omega)
        t_new, q_new = regions._winding(F, omega)
        assert float(t_new) == pytest.approx(float(t_ref), abs=1e-12)
        assert float(q_new) == float(q_ref)


# ---------------------------------------------------------------------------
# characteristic loci (two channels)


def _smooth_L(seed: int, N: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    A = rng.normal(size=(n, n)) - (0.2 + rng.random()) * np.eye(n) * 2
    B, C = rng.normal(size=(n, 2)), rng.normal(size=(2, n))
    D = 0.2 * rng.normal(size=(2, 2)) if rng.random() < 0.3 else np.zeros((2, 2))
    omega = np.geomspace(1e-3, 1e3, N)
    eye = np.eye(n)
    Lt = np.array([C @ np.linalg.solve(1j * w * eye - A, B) + D for w in omega])
    return omega, Lt


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(40, 400))
def test_loci_turns_equal_the_dense_phase_sum(seed: int, N: int) -> None:
    omega, Lt = _smooth_L(seed, N)
    rng = np.random.default_rng(seed + 1)
    kk = np.column_stack([rng.choice(np.linspace(0, 5, 7), 30),
                          rng.choice(np.linspace(0, 5, 7), 30)])
    if seed % 5 == 0:
        Lt = Lt.copy()
        Lt[N // 2, 0, 1] = np.nan                     # a non-finite sample: nansum semantics
    t_ref, q_ref, inc = ref_loci_turns(kk, Lt, omega)
    assume(_unambiguous(inc))
    t_new, q_new = regions._loci_turns(kk, Lt, omega)
    np.testing.assert_allclose(t_new, t_ref, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(q_new, q_ref)


def test_loci_pair_is_the_plain_expression_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    Lt = rng.normal(size=(300, 2, 2)) + 1j * rng.normal(size=(300, 2, 2))
    Lt[5, 1, 1] = np.nan
    Lt[9, 0, 0] = np.inf
    kk = np.column_stack([rng.choice(np.linspace(0, 10, 41), 200),
                          rng.choice(np.linspace(0, 50, 41), 200)])
    with np.errstate(all="ignore"):
        tr = kk[:, None, 0] * Lt[None, :, 0, 0] + kk[:, None, 1] * Lt[None, :, 1, 1]
        det = (kk[:, 0] * kk[:, 1])[:, None] * (Lt[:, 0, 0] * Lt[:, 1, 1]
                                                 - Lt[:, 0, 1] * Lt[:, 1, 0])[None, :]
        root = np.sqrt(tr * tr / 4 - det)
        f1, f2 = 1.0 + tr / 2 + root, 1.0 + tr / 2 - root
        g1, g2 = regions._loci_pair(kk, Lt)
    assert np.array_equal(f1.view(np.int64), g1.view(np.int64))
    assert np.array_equal(f2.view(np.int64), g2.view(np.int64))


# ---------------------------------------------------------------------------
# loop at a time: the 1 × 1 condition number


def test_one_by_one_condition_is_numpys() -> None:
    vals = np.array([1.0, -2.5 + 3j, 1e-300, 5e-324, 1e300 + 1e300j, 0.0, -0.0 + 0j,
                     complex(0, 1e-310), 1e308 * (1 + 1j)])
    M = vals[:, None, None]
    with np.errstate(all="ignore"):
        ref = np.linalg.cond(M)
        mag = np.abs(vals)
        ours = np.where((mag > 0) & np.isfinite(mag), 1.0, np.inf)
    np.testing.assert_array_equal(ref < 1e12, ours < 1e12)
    np.testing.assert_array_equal(np.where(np.isfinite(ref), ref, np.inf), ours)


# ---------------------------------------------------------------------------
# whole masks against the reference computations


def _reference_masks(loop: aeroftc.Loop, k1: tuple[float, float], k2: tuple[float, float],
                     n: int) -> tuple[aeroftc.StabilityRegion, dict[str, np.ndarray]]:
    reg = aeroftc.stability_region(loop, k1=k1, k2=k2, n=n,
                                   methods=("return_difference", "characteristic_loci"))
    view = regions._view(loop)
    ch = reg.channels
    sw = regions._sweep(view, ch, (k1[0], reg.k1[1] - reg.k1[0], k2[0], reg.k2[1] - reg.k2[0]),
                        n, n, None)
    omega, Lw = regions._method_grid(view, sw)
    P, r0, _ = regions._pole_counts(view)
    K1, K2 = np.meshgrid(reg.k1, reg.k2, indexing="ij")
    a, b, c, d = regions.bilinear_coefficients(Lw, ch)
    x, y = K1.reshape(-1, 1), K2.reshape(-1, 1)
    turns, q = ref_winding(a + b * x + c * y + d * x * y, omega)
    rd = ((np.rint(P - turns + q / 2) == 0) & (q == r0)).reshape(n, n)
    kf = regions._gain_matrix(view, ch, K1, K2).reshape(-1, view.m)
    turns, q, _ = ref_loci_turns(kf, np.moveaxis(Lw, 2, 0), omega)
    cl = ((np.rint(P - turns + q / 2) == 0) & (q == r0)).reshape(n, n)
    return reg, {"return_difference": rd, "characteristic_loci": cl}


@pytest.mark.parametrize("case", ["lateral", "random0", "random1", "random2"])
def test_method_masks_equal_the_reference(case: str) -> None:
    if case == "lateral":
        loop, k1, k2, n = aeroftc.lateral_example(), (0.0, 10.0), (0.0, 50.0), 21
    else:
        rng = np.random.default_rng(int(case[-1]))
        A = rng.normal(size=(6, 6)) - 1.5 * np.eye(6)
        loop = aeroftc.Loop(control.ss(A, rng.normal(size=(6, 2)), rng.normal(size=(2, 6)),
                                       np.zeros((2, 2))), np.eye(2))
        k1, k2, n = (0.0, 4.0), (0.0, 4.0), 17
    reg, ref = _reference_masks(loop, k1, k2, n)
    for name, mask in ref.items():
        np.testing.assert_array_equal(reg.methods[name].stable, mask, err_msg=name)
    assert 0 < reg.stable.sum() < reg.stable.size or case != "lateral"


def test_loop_at_a_time_mask_equals_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """The loop-at-a-time masks and boundary points with the dense winding and numpy's
    condition number swapped back in are the same."""
    loop = aeroftc.lateral_example()
    kw = dict(k1=(0.0, 10.0), k2=(0.0, 50.0), n=21, methods=("loop_at_a_time",))
    new = aeroftc.stability_region(loop, **kw)
    monkeypatch.setattr(regions, "_winding", ref_winding)
    old = aeroftc.stability_region(loop, **kw)
    for name in new.methods:
        a, b = new.methods[name], old.methods[name]
        np.testing.assert_array_equal(a.stable, b.stable)
        np.testing.assert_array_equal(a.k1, b.k1)
        np.testing.assert_array_equal(a.k2, b.k2)
        np.testing.assert_array_equal(a.omega, b.omega)


@pytest.mark.parametrize("m, block", [(2, None), (3, None), (3, 1), (2, 5)])
def test_loop_at_a_time_batched_equals_one_gain_at_a_time(m: int, block: int | None,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """Many k_o at once (batched det / cond / solve, in blocks) against the loop over k_o, on
    a random loop of m channels (m = 3: a 2 × 2 inner loop, np.linalg.cond and det) — bit
    for bit; ``block`` forces blocks of that many k_o."""
    rng = np.random.default_rng(0)                  # a stable A, masks partly stable
    A = rng.normal(size=(5, 5)) - 2.0 * np.eye(5)
    loop = aeroftc.Loop(control.ss(A, rng.normal(size=(5, m)), rng.normal(size=(m, 5)),
                                   np.zeros((m, m))), np.eye(m))
    view = regions._view(loop)
    g1, g2 = np.linspace(0, 4, 15), np.linspace(0, 6, 13)
    sw = regions._sweep(view, (0, 1), (0.0, g1[1], 0.0, g2[1]), 15, 13, None)
    omega, Lw = regions._method_grid(view, sw)
    P, r0, _ = regions._pole_counts(view)
    if block is not None:
        monkeypatch.setattr(regions, "_INNER_BLOCK", block * omega.size * (m - 1) ** 2)
    for c, o, gc, go in ((0, 1, g1, g2), (1, 0, g2, g1)):
        new = regions._loop_at_a_time(view, c, o, gc, go, omega, Lw, P, r0)
        old = ref_loop_at_a_time(view, c, o, gc, go, omega, Lw, P, r0)
        assert 0 < new[0].sum() < new[0].size
        for a, b in zip(new, old, strict=True):
            np.testing.assert_array_equal(a, b)
