"""Failure coverage: batched results equal aeroftc.reconfigure() on every failure set.

The reference is the one-set-at-a-time code path (``reconfigure``), which is
itself tested against paper 1's printed numbers.  Tolerances: powers are
compared to 1e-12 relative; errors to 1e-12 absolute in units of ‖B‖_F (the
pseudo-inverse residual is round-off, ~1e-14, and the batched matmul rounds
differently; the batched ε is formed from singular values, not from a residual matrix);
selections, ranks, duplicate flags and the words of the reasons exactly (their numbers to
the same round-off).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re

import numpy as np
import pytest

import aeroftc
from aeroftc.coverage import coverage
from aeroftc.errors import ReconfigurationError

AC = aeroftc.airliner()
NB = float(np.linalg.norm(AC.B))


@pytest.fixture(scope="module")
def cov_all() -> aeroftc.Coverage:
    return coverage(AC, max_failures=8)


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?")


def _same_reason(want: str, got: str) -> None:
    """The same words, and the same numbers up to round-off: the batched ε comes from the
    singular values and ‖u_jᵀ ΔB‖ (eq. 27 without forming the residual), so an ε that is
    itself round-off (~1e-16, a fully recovered failure) is printed with other digits."""
    assert _NUMBER.sub("#", want) == _NUMBER.sub("#", got)
    for a, b in zip(_NUMBER.findall(want), _NUMBER.findall(got), strict=True):
        assert a == b or abs(float(a) - float(b)) <= 1e-12 * NB, (want, got)


def _check_against_reconfigure(cov, i, **kw):
    fs = cov.sets[i]
    e = cov.entry(i)
    rec = aeroftc.reconfigure(AC, list(fs), **kw)
    assert rec.rank == e.rank
    _same_reason(rec.reason, e.reason)
    assert (rec.selected is None) == (not e.compensable)
    for st in rec.steps:
        assert cov.mu[i, st.xi] == pytest.approx(st.mu, rel=1e-12, abs=1e-15)
        assert abs(cov.eps[i, st.xi] - st.eps) <= 1e-12 * NB
        assert bool(cov.admissible[i, st.xi]) == st.admissible
        assert bool(cov.duplicate[i, st.xi]) == (st.duplicate_of is not None)
        wc = st.worst_case
        assert bool(cov.within_limits[i, st.xi]) == wc.within_limits
        if math.isinf(wc.worst_ratio):
            assert cov.worst_case_ratio[i, st.xi] == np.inf
        else:
            assert cov.worst_case_ratio[i, st.xi] == pytest.approx(wc.worst_ratio, rel=1e-9)
    assert np.all(np.isnan(cov.mu[i, rec.rank:]))
    if rec.selected is not None:
        assert e.selected_xi == rec.selected.xi
        np.testing.assert_allclose(cov.H[i], rec.selected.H, rtol=1e-10, atol=1e-12 * NB)
        assert e.within_limits == rec.selected.within_limits


def test_all_255_sets_equal_reconfigure(cov_all) -> None:
    assert len(cov_all) == 2 ** 8 - 1
    for i, fs in enumerate(cov_all.sets):
        if len(fs) == 8:
            continue
        _check_against_reconfigure(cov_all, i)


def test_all_failed_is_not_compensable_not_an_error(cov_all) -> None:
    i = cov_all.index(list(AC.surfaces))
    e = cov_all.entry(i)
    assert not e.compensable and e.rank == 0 and "every surface has failed" in e.reason
    with pytest.raises(ValueError):       # the single-set path refuses it
        aeroftc.reconfigure(AC, list(AC.surfaces))


def test_counts_and_order() -> None:
    cov = coverage(AC, max_failures=2)
    assert len(cov) == 8 + 28
    sizes = cov.failed_mask.sum(axis=1)
    assert np.all(np.diff(sizes) >= 0)
    assert cov.sets[8] == ("elevator_left", "elevator_right")
    assert len(set(cov.sets)) == len(cov)


def test_eps_max_and_eps_max_rel_equal_reconfigure() -> None:
    cov = coverage(AC, 2, eps_max=0.5)
    for i in range(len(cov)):
        _check_against_reconfigure(cov, i, eps_max=0.5)
    rel = coverage(AC, 2, eps_max_rel=0.25)
    for i in range(len(rel)):
        lim = 0.25 * float(np.linalg.norm(AC.B - AC.B * (~rel.failed_mask[i])))
        assert rel.eps_limit[i] == pytest.approx(lim, rel=1e-14)
        _check_against_reconfigure(rel, i, eps_max=float(rel.eps_limit[i]))


def test_rudder_failures_not_compensable_with_relative_error_limit() -> None:
    # The rudder is the only surface with real yaw authority (B[omega_y] = -3.146 vs
    # |0.30| at most for the others): no admissible law recovers it.
    cov = coverage(AC, 2, eps_max_rel=0.25)
    for i, fs in enumerate(cov.sets):
        assert cov.compensable[i] == ("rudder" not in fs), fs


def test_mu_eps_monotone_in_xi(cov_all) -> None:
    # Paper 1 (eqs. 24-25): mu never rises and eps never falls as xi grows.
    for i in range(len(cov_all)):
        r = int(cov_all.rank[i])
        assert np.all(np.diff(cov_all.mu[i, :r]) <= 1e-12 * NB)
        assert np.all(np.diff(cov_all.eps[i, :r]) >= -1e-12 * NB)


def test_bare_B_with_limits_and_envelope() -> None:
    B = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]])
    lims = (np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))
    cov = coverage(B, 1, limits=lims, envelope=0.5)
    e = cov.entry(cov.index("u0"))
    rec = aeroftc.reconfigure(B, "u0", limits=lims, envelope=0.5)
    assert e.selected_xi == rec.selected.xi
    assert e.worst_case_ratio == pytest.approx(rec.selected.worst_case.worst_ratio, rel=1e-12)
    nolim = coverage(B, 1)
    assert np.all(np.isnan(nolim.worst_case_ratio))
    assert nolim.entry(0).within_limits is None


def test_exports(cov_all) -> None:
    text = cov_all.to_csv()
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == 255
    st = rows[cov_all.index("stabilizer")]
    assert st["selected_xi"] == "3" and float(st["mu"]) == pytest.approx(2.5912, abs=1e-4)
    d = json.loads(json.dumps(cov_all.to_dict(), allow_nan=False))
    assert len(d["sets"]) == 255 and d["summary"]["1_sets"] == 8
    assert d["sets"][-1]["compensable"] is False


@pytest.mark.parametrize("bad", [0, 9, 1.5, True, "2"])
def test_bad_max_failures(bad) -> None:
    with pytest.raises(ReconfigurationError, match="max_failures"):
        coverage(AC, bad)


def test_bad_limits_message() -> None:
    with pytest.raises(ReconfigurationError, match="eps_max_rel"):
        coverage(AC, 1, eps_max_rel=-1)
    with pytest.raises(ReconfigurationError, match="not in this coverage"):
        coverage(AC, 1).index(["rudder", "stabilizer"])
    with pytest.raises(ReconfigurationError, match="unknown surface"):
        coverage(AC, 1).index("flap")


def test_heat_map(cov_all) -> None:
    from aeroftc.plots import plot_coverage

    fig = plot_coverage(coverage(AC, 2, eps_max_rel=0.25))
    assert fig.axes
    fig2 = plot_coverage(cov_all, value="mu")
    assert fig2.axes


def test_text_table() -> None:
    text = coverage(AC, 1, eps_max_rel=0.25).table()
    lines = text.splitlines()
    assert len(lines) == 2 + 8
    assert lines[5].startswith("rudder") and "eps=3.13 > eps_max=0.788" in lines[5]


# ------------------------------------------------------------------------------------------
# chunks and memory (issue: coverage at scale)
# ------------------------------------------------------------------------------------------

_ARRAYS = ("rank", "singular_values", "mu", "eps", "admissible", "duplicate",
           "worst_case_ratio", "within_limits", "selected_xi", "H", "eps_limit")


@pytest.mark.parametrize("shape", [(8, 8), (3, 7), (9, 5)])
@pytest.mark.parametrize("with_limits", [True, False])
def test_chunked_equals_unchunked(shape, with_limits) -> None:
    rng = np.random.default_rng(sum(shape))
    m, n = shape
    B = rng.standard_normal(shape) if shape != (8, 8) else AC.B.copy()
    B[:, 1] = B[:, 0]                         # a duplicated surface: exactly recoverable sets
    lims = (np.full(n, -20.0), np.full(n, 25.0)) if with_limits else None
    kw = dict(limits=lims, eps_max_rel=0.3)
    ref = coverage(B, n, chunk_rows=10**6, **kw)          # one chunk
    for rows in (1, 7, None):
        got = coverage(B, n, chunk_rows=rows, **kw)
        for name in _ARRAYS:
            np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
        assert got.reasons == ref.reasons


@pytest.mark.parametrize("shape", [(3, 6), (7, 5)])
def test_random_B_every_set_equals_reconfigure(shape) -> None:
    """Non-square B (fewer states than surfaces, and more), with limits and an envelope."""
    rng = np.random.default_rng(7)
    m, n = shape
    B = rng.standard_normal(shape)
    lims = (np.full(n, -15.0), np.full(n, 30.0))
    env = (np.full(n, -10.0), np.full(n, 8.0))
    cov = coverage(B, n, limits=lims, envelope=env, chunk_rows=5)
    nb = float(np.linalg.norm(B))
    for i, fs in enumerate(cov.sets):
        if len(fs) == n:
            continue
        rec = aeroftc.reconfigure(B, list(fs), limits=lims, envelope=env)
        assert rec.rank == cov.rank[i]
        for st in rec.steps:
            assert cov.mu[i, st.xi] == pytest.approx(st.mu, rel=1e-11, abs=1e-15)
            assert abs(cov.eps[i, st.xi] - st.eps) <= 1e-12 * nb
            assert cov.worst_case_ratio[i, st.xi] == pytest.approx(st.worst_case.worst_ratio,
                                                                   rel=1e-9)
            assert bool(cov.within_limits[i, st.xi]) == st.worst_case.within_limits
        sel = -1 if rec.selected is None else rec.selected.xi
        assert cov.selected_xi[i] == sel


@pytest.mark.parametrize("limits", [True, False])
def test_memory_estimate_bounds_what_is_allocated(limits, monkeypatch) -> None:
    import tracemalloc

    cov_mod = __import__("aeroftc.coverage", fromlist=["coverage"])
    monkeypatch.setattr(cov_mod, "CHUNK_BYTES", 2**20)      # many chunks
    rng = np.random.default_rng(3)
    m, n = 6, 11
    B = rng.standard_normal((m, n))
    lims = (np.full(n, -20.0), np.full(n, 20.0)) if limits else None
    cov_mod._failure_masks.cache_clear()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        cov = coverage(B, n, limits=lims)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    est = cov_mod.coverage_memory(len(cov), m, n, limits=limits)
    assert len(cov) == 2 ** n - 1
    assert peak <= est, (peak, est)
    assert est <= 3 * peak                      # and not a vacuous bound


def test_refuses_before_allocating_and_names_the_option() -> None:
    B = np.random.default_rng(0).standard_normal((200, 60))
    with pytest.raises(ReconfigurationError, match=r"GiB.*--max-failures") as exc:
        coverage(B, 4)                          # 523,685 sets: H alone is 15 GB
    assert "523,685" in str(exc.value)
    with pytest.raises(ReconfigurationError, match="max_memory"):
        coverage(AC, 2, max_memory=1000)
    for bad in (0, -1.0, True, "1e9"):
        with pytest.raises(ReconfigurationError, match="max_memory"):
            coverage(AC, 1, max_memory=bad)
    for bad in (0, 1.5, True):
        with pytest.raises(ReconfigurationError, match="chunk_rows"):
            coverage(AC, 1, chunk_rows=bad)


def test_progress_per_chunk_without_a_law() -> None:
    calls = []
    cov = coverage(AC, 8, chunk_rows=40, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(min(k + 40, 255), 255) for k in range(0, 255, 40)] and len(cov) == 255


def test_closed_loop_arguments_are_refused_before_any_set_is_reconfigured() -> None:
    # they were checked only after every failure set had been reconfigured (review)
    calls: list[tuple[int, int]] = []
    ac = aeroftc.airliner()
    for kw in ({"controller": "not a controller"},
               {"controller": aeroftc.airliner_controller(), "closed_loop": lambda *a: (True, 1)},
               {"closed_loop": 3}):
        with pytest.raises(aeroftc.AeroftcError):
            aeroftc.coverage(ac, 2, progress=lambda d, t: calls.append((d, t)), **kw)
    with pytest.raises(aeroftc.AeroftcError, match="bare B"):
        aeroftc.coverage(ac.B, 2, progress=lambda d, t: calls.append((d, t)),
                         controller=aeroftc.airliner_controller())
    assert calls == []
