"""The one tension solve (tensdrake.allocation) that inverse statics, inverse dynamics and CTC share."""

import numpy as np
import pytest

from tensdrake import allocation, catalog, statics
from tensdrake.diagrams.inverse_dynamics import InverseDynamics
from tensdrake.kinematics import Kinematics

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def _redundant(rng, n=10, nc=9, s=1):
    """A random equilibrium matrix (n x nc) of rank nc - s and a load in its range."""
    A = rng.normal(size=(n, nc - s)) @ rng.normal(size=(nc - s, nc))
    return A, A @ rng.uniform(5.0, 50.0, size=nc)


@pytest.mark.parametrize("seed", range(20))
def test_one_self_stress_state_interval_equals_the_qp(seed):
    """s = 1 is solved in closed form; the Clarabel QP (s > 1 path) is the oracle, to its tolerance
    (1e-10 on a problem scaled to O(1): 1e-6 N on tensions of tens of N)."""
    rng = np.random.default_rng(seed)
    A, Q = _redundant(rng)
    t_min, t_max = rng.uniform(0.0, 10.0), (np.inf if seed % 2 else rng.uniform(60.0, 200.0))
    t_p, N = allocation.decompose(A, Q)
    assert N.shape[1] == 1
    a = allocation.allocate(A, Q, t_min=t_min, t_max=t_max)
    qp = allocation._bounded_qp(t_p, N, t_min, t_max)
    if qp is None:
        assert not a.feasible and a.best_min_tension is not None
        return
    assert a.feasible and a.method == "interval"
    np.testing.assert_allclose(a.tensions, qp, atol=1e-6)
    np.testing.assert_allclose(A @ a.tensions, Q, atol=1e-8 * np.abs(Q).max())
    assert a.tensions.min() >= t_min - 1e-9 and a.tensions.max() <= t_max + 1e-9


def test_the_least_tensions_are_least():
    """No other feasible self-stress combination has a smaller norm (brute force over a grid of a)."""
    rng = np.random.default_rng(3)
    A, Q = _redundant(rng, s=2)
    a = allocation.allocate(A, Q, t_min=5.0)
    t_p, N = allocation.decompose(A, Q)
    assert a.feasible and a.method == "qp"
    g = np.linspace(-300, 300, 301)
    best = np.inf
    for x in g:
        T = t_p[:, None] + N @ np.vstack([np.full_like(g, x), g])
        ok = np.all(T >= 5.0 - 1e-9, axis=0)
        if ok.any():
            best = min(best, np.linalg.norm(T[:, ok], axis=0).min())
    assert np.isfinite(best) and np.linalg.norm(a.tensions) <= best + 1e-6


def test_square_jacobian_is_least_squares_and_reports_pushing_cables():
    """The ch. 8 manipulator at home: 18 cables, rank 18, unique tensions; 12 of them push."""
    m = catalog.load("manipulator")
    kin = Kinematics(m)
    A, Q = kin.cable_jacobian(kin.q0).T, statics.generalised_load(kin)
    a = allocation.allocate(A, Q)
    assert a.method == "least-squares" and a.self_stress_states == 0 and a.held and not a.feasible
    np.testing.assert_allclose(a.tensions, np.linalg.solve(A, Q), rtol=1e-9)
    assert int(np.sum(a.tensions < 0)) == 12
    assert allocation.allocate(A, Q, bilateral=True).method == "least-squares"


def test_inverse_dynamics_and_statics_share_it():

    m = catalog.load("manipulator")
    inv = InverseDynamics(m)
    q0 = Kinematics(m).q0
    z = np.zeros(18)
    np.testing.assert_allclose(inv.tensions(q0, z, z), statics.inverse_statics(m, bilateral=True).tensions,
                               rtol=1e-9, atol=1e-9)
    with pytest.raises(Exception, match="tension-only"):
        inv.tensions(q0, z, z, t_min=10.0)


@pytest.mark.parametrize("kw, match", [({"t_min": -1.0}, "t_min"), ({"t_min": np.nan}, "t_min"),
                                       ({"t_min": 5.0, "t_max": 5.0}, "t_max")])
def test_bad_bounds_are_named(kw, match):
    A, Q = _redundant(np.random.default_rng(0))
    with pytest.raises(ValueError, match=match):
        allocation.allocate(A, Q, **kw)


def test_shape_mismatch_is_named():
    with pytest.raises(ValueError, match="A is"):
        allocation.allocate(np.eye(3), np.ones(4))
