"""flight_modes on hand-built models (the JSBSim aircraft are in test_jsbsim.py)."""

from __future__ import annotations

import numpy as np

import aeroftc

STATES = ["V", "alpha", "theta", "q", "beta", "phi", "p", "r"]


def test_equal_eigenvalues_in_the_two_motions_are_both_classified() -> None:
    """A decoupled model with the eigenvalue −1 once longitudinally (alpha) and once laterally
    (beta): both are listed, each with its own motion (the split into longitudinal and lateral
    compared (eigenvalue, array) tuples and raised on the equal eigenvalues)."""
    A = np.diag([-0.01, -1.0, -2.0, -3.0, -1.0, -4.0, -5.0, -6.0])
    A[0, 2], A[5, 6] = 0.5, 0.2
    ac = aeroftc.Aircraft(A, np.eye(8)[:, :2], states=STATES, surfaces=["a", "b"], name="t")
    t = aeroftc.flight_modes(ac, trim_speed=100.0)
    assert len(t.modes) == 8
    at_one = [m for m in t.modes if m.eigenvalue == -1.0]
    assert len(at_one) == 2
    lon_names = {"short period", "phugoid", "longitudinal"}
    by_alpha = next(m for m in at_one if m.shares["alpha"] == 1.0)
    by_beta = next(m for m in at_one if m.shares["beta"] == 1.0)
    assert by_alpha.name in lon_names and by_beta.name not in lon_names
