"""Tests of aeroftc.loop: construction and errors, responses, gains, files, the lateral example."""

from __future__ import annotations

import math
from pathlib import Path

import control
import numpy as np
import pytest

import aeroftc
from aeroftc.errors import LoopError
from aeroftc.loop import LATERAL_DESIGN, Loop, lateral_example, load_loop, save_loop
from aeroftc.lti import StateSpaceData, frequency_response_array

W = np.logspace(-2, 2, 60)


@pytest.fixture(autouse=True)
def _seed() -> None:
    np.random.seed(20261213)  # noqa: NPY002 - control.rss uses the global generator


def _pc(sys: object, w: np.ndarray) -> np.ndarray:
    r = sys.frequency_response(w).complex  # type: ignore[attr-defined]
    return np.asarray(r).reshape(sys.noutputs, sys.ninputs, w.size)  # type: ignore


def _two_by_three() -> tuple[control.StateSpace, control.StateSpace]:
    P = control.rss(4, 3, 2)
    K = control.rss(2, 2, 3)
    return P, K


def test_frequency_response_is_delay_K_P_by_python_control() -> None:
    P, K = _two_by_three()
    tau = np.array([0.05, 0.2])
    loop = Loop(P, K, delay=tau)
    Pw, Kw = _pc(P, W), _pc(K, W)
    ref = np.einsum("ipN,pjN->ijN", Kw, Pw) * np.exp(-1j * np.outer(tau, W))[:, None, :]
    assert np.allclose(loop.frequency_response_array(W), ref, rtol=1e-10, atol=1e-13)
    refo = np.einsum("imN,mjN->ijN", Pw, Kw * np.exp(-1j * np.outer(tau, W))[:, None, :])
    assert np.allclose(loop.output_frequency_response_array(W), refo, rtol=1e-10, atol=1e-13)
    assert loop.n_channels == 2 and loop.n_outputs == 3 and not loop.is_discrete
    assert loop.delay.tolist() == tau.tolist()


def test_with_gains_scales_rows_and_composes() -> None:
    P, K = _two_by_three()
    loop = Loop(P, K, names=["a", "b"])
    L = loop.frequency_response_array(W)
    g = loop.with_gains([2.0, -0.5])
    assert np.allclose(g.frequency_response_array(W), np.array([2.0, -0.5])[:, None, None] * L)
    g2 = g.with_gains(3.0, channels="b")
    assert g2.gains.tolist() == [2.0, -1.5]
    assert loop.gains.tolist() == [1.0, 1.0]  # immutable
    with pytest.raises(LoopError, match="unknown channel"):
        loop.with_gains(1.0, channels="c")
    with pytest.raises(LoopError, match="entries"):
        loop.with_gains([1.0, 2.0, 3.0])


def test_state_space_matches_frequency_response_without_and_with_delay() -> None:
    P, K = _two_by_three()
    loop = Loop(P, K, gains=[1.5, 0.7])
    assert np.allclose(frequency_response_array(loop.state_space(), W),
                       loop.frequency_response_array(W), rtol=1e-9, atol=1e-12)
    d = Loop(P, K, delay=0.01)
    # Padé of order 8 for a 10 ms delay is exact to ~1e-14 below 100 rad/s (ωτ <= 1); what
    # remains is rounding in the 22-state realisation (‖A‖ ~ 1e4 from the Padé block): 1e-6
    assert np.allclose(frequency_response_array(d.state_space(pade_order=8), W),
                       d.frequency_response_array(W), rtol=1e-6, atol=1e-8)


def test_open_loop_poles_are_those_of_P_and_K() -> None:
    P, K = _two_by_three()
    loop = Loop(P, K)
    ref = np.concatenate([np.linalg.eigvals(P.A), np.linalg.eigvals(K.A)])
    assert np.allclose(np.sort_complex(loop.open_loop_poles()), np.sort_complex(ref))


def test_discrete_loop_plant_is_sampled_with_delay() -> None:
    P = control.tf([1.0], [1.0, 1.0])
    Kd = control.c2d(control.tf([1.0], [1.0, 2.0]), 0.1)
    loop = Loop(P, Kd, delay=0.2)  # dt inferred from the controller; 2 whole samples
    assert loop.is_discrete and loop.dt == pytest.approx(0.1)
    Pd = control.c2d(P, 0.1, "zoh")
    w = np.linspace(0.01, math.pi / 0.1, 50)
    z = np.exp(1j * w * 0.1)
    ref = _pc(Kd, w)[0, 0] * _pc(Pd, w)[0, 0] * z ** -2
    assert np.allclose(loop.frequency_response_array(w)[0, 0], ref, rtol=1e-10)
    # two delay states at z = 0 among the open-loop poles
    assert np.sum(np.abs(loop.open_loop_poles()) < 1e-12) == 2


def test_errors() -> None:
    P, K = _two_by_three()
    with pytest.raises(LoopError, match="controller has 3 outputs and 2 inputs but"):
        Loop(P, control.rss(2, 3, 2))
    with pytest.raises(LoopError, match="improper"):
        Loop(control.tf([1.0], [1.0, 1.0]), control.tf([1.0, 0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(LoopError, match="algebraic loop"):
        Loop(np.array([[1.0]]), np.array([[-1.0]]))
    with pytest.raises(LoopError, match="non-finite"):
        Loop(np.array([[np.inf]]), 1.0)
    with pytest.raises(LoopError, match="delay"):
        Loop(P, K, delay=[-0.1, 0.0])
    with pytest.raises(LoopError, match="delay"):
        Loop(P, K, delay=[0.1, 0.2, 0.3])
    with pytest.raises(LoopError, match="controller is continuous"):
        Loop(P, K, dt=0.1)
    Pd = control.c2d(control.tf([1.0], [1.0, 1.0]), 0.1)
    with pytest.raises(LoopError, match="whole samples"):
        Loop(Pd, 1.0, delay=0.15)
    with pytest.raises(LoopError, match="sampling period"):
        Loop(Pd, control.c2d(control.tf([1.0], [1.0, 1.0]), 0.2))
    with pytest.raises(LoopError, match="dt"):
        Loop(P, K, dt=-1.0)
    with pytest.raises(LoopError, match="names"):
        Loop(P, K, names=["a", "a"])
    # every error is a ValueError
    assert issubclass(LoopError, ValueError)


def test_lateral_example_plant_is_paper_1_lateral_block() -> None:
    ac = aeroftc.airliner()
    loop = lateral_example()
    assert loop.channel_names == ("rudder", "aileron")
    assert loop.output_names == ("beta", "omega_y", "omega_x", "gamma")
    P = loop.plant
    lat = [4, 5, 6, 7]
    assert np.array_equal(P.A[:4, :4], ac.A[np.ix_(lat, lat)])
    su = list(ac.surfaces)
    assert np.array_equal(P.A[:4, 4], ac.B[lat, su.index("rudder")])
    assert np.array_equal(P.A[:4, 5], ac.B[lat, su.index("aileron_left")]
                          - ac.B[lat, su.index("aileron_right")])
    T = LATERAL_DESIGN["actuator_time_constant_s"]
    assert P.A[4, 4] == P.A[5, 5] == -1.0 / T
    # static gain of the actuator + aircraft = aircraft's own: -C A^-1 B at DC
    g0 = frequency_response_array(P, [0.0])[:, :, 0]
    A4 = ac.A[np.ix_(lat, lat)]
    B4 = np.column_stack([ac.B[lat, su.index("rudder")], ac.B[lat, su.index("aileron_left")]
                          - ac.B[lat, su.index("aileron_right")]])
    ref = -np.linalg.solve(A4, B4)[[0, 2, 1, 3]]
    assert np.allclose(g0, ref, rtol=1e-12)
    assert np.allclose(loop.delay, LATERAL_DESIGN["computing_delay_s"])
    g = lateral_example(R_rudder=2.0, R_aileron=0.5)
    assert g.gains.tolist() == [2.0, 0.5]


def test_lateral_example_controller_is_the_papers_laws() -> None:
    d = LATERAL_DESIGN                     # the diagonal design (issue 17: coupled=False)
    loop = lateral_example(coupled=False)
    w = np.array([0.3, 1.0, 7.0])
    s = 1j * w
    Kw = frequency_response_array(loop.controller, w)
    rud = d["K_p_beta"] + d["K_d_beta"] * s / (d["T_d_beta_s"] * s + 1) + d["K_i_beta"] / s
    ail = d["K_p_omega_x"] + d["K_i_omega_x"] / s
    assert np.allclose(Kw[0, 0], rud, rtol=1e-13)
    assert np.allclose(Kw[1, 2], ail, rtol=1e-13)
    assert np.allclose(Kw[0, 1:], 0) and np.allclose(Kw[1, [0, 1, 3]], 0)


def test_load_save_roundtrip(tmp_path: Path) -> None:
    loop = lateral_example(1.3, 0.8)
    path = tmp_path / "lat.toml"
    save_loop(loop, path, source="test")
    back = load_loop(path)
    assert back.channel_names == loop.channel_names
    assert np.allclose(back.frequency_response_array(W), loop.frequency_response_array(W),
                       rtol=1e-14)
    packaged = load_loop(Path(aeroftc.__file__).parent / "data" / "lateral_loop.toml")
    assert np.allclose(packaged.frequency_response_array(W),
                       lateral_example(coupled=False).frequency_response_array(W), rtol=1e-14)


def test_loop_file_variants_and_errors(tmp_path: Path) -> None:
    p = tmp_path / "tf.toml"
    p.write_text('channels = ["u"]\ndelay_s = 0.1\ndt = 0.05\n'
                 '[plant]\nA = [[-1.0]]\nB = [[1.0]]\nC = [[1.0]]\n'
                 '[controller]\ngain = [[2.0]]\n')
    loop = load_loop(p)
    assert loop.is_discrete and loop.dt == 0.05
    q = tmp_path / "tf2.toml"
    q.write_text('[plant]\nnum = [[[1.0]]]\nden = [[[1.0, 2.0]]]\n[controller]\ngain = [[1.0]]\n')
    assert load_loop(q).plant.n_states == 1
    bad = tmp_path / "bad.toml"
    bad.write_text('[plant]\nA = [[-1.0]]\n[controller]\ngain = [[1.0]]\n')
    with pytest.raises(LoopError, match="needs A, B, C"):
        load_loop(bad)
    bad.write_text('foo = 1\n[plant]\ngain = [[1.0]]\n[controller]\ngain = [[1.0]]\n')
    with pytest.raises(LoopError, match="unknown keys"):
        load_loop(bad)
    bad.write_text('[plant]\ngain = [[1.0]]\n')
    with pytest.raises(LoopError, match="missing the \\[controller\\]"):
        load_loop(bad)
    bad.write_text('not toml ===')
    with pytest.raises(LoopError, match="not valid TOML"):
        load_loop(bad)
    with pytest.raises(LoopError, match="cannot read"):
        load_loop(tmp_path / "missing.toml")


def test_repr_and_static_loop() -> None:
    loop = Loop(np.eye(2) * 0.5, np.eye(2))
    assert "2 channels" in repr(loop)
    assert math.isclose(loop.frequency_response_array([1.0])[0, 0, 0].real, 0.5)
    assert isinstance(loop.plant, StateSpaceData)


def test_old_frequency_response_names_warn_and_agree() -> None:
    """``Loop.frequency_response`` → ``frequency_response_array`` (an ndarray; python-control's
    ``frequency_response`` is a FrequencyResponseData): the old names still answer, warning."""
    loop = lateral_example()
    w = np.logspace(-2, 2, 7)
    with pytest.warns(DeprecationWarning, match="renamed Loop.frequency_response_array"):
        old = loop.frequency_response(w)
    np.testing.assert_array_equal(old, loop.frequency_response_array(w))
    with pytest.warns(DeprecationWarning, match="output_frequency_response_array"):
        old = loop.output_frequency_response(w)
    np.testing.assert_array_equal(old, loop.output_frequency_response_array(w))
