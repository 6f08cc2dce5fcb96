"""Static equilibrium of the Drake model (plant + cables)."""

from dataclasses import replace

import numpy as np
import pytest

from tensdrake import catalog, statics
from tensdrake.diagrams.equilibrium import EquilibriumError, home_rest_lengths, operating_point, solve_equilibrium
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def _numpy_residual(model, q, tensions):
    """Independent truth: generalised force in q-space from numpy kinematics, Q_g - J^T t."""
    kin = Kinematics(model)
    return kin.gravity_force(q) - kin.cable_jacobian(q).T @ tensions


def test_s3_converges_back_to_its_prestressed_configuration():
    # The catalog rest lengths hold the S3 at its model configuration (tension-only; three cables are
    # exactly slack there). From a 0.02 rad perturbation the solve must return to it: node positions to
    # 1e-9 m (Newton-like convergence reaches round-off; struts spinning about their axes move no node,
    # so q itself may differ in those directions).
    m = catalog.load("s3-simplex")
    kin = Kinematics(m)
    q_guess = kin.q0 + 0.02 * np.random.default_rng(1).standard_normal(m.dof)
    assert np.abs(kin.node_positions(q_guess) - m.positions()).max() > 1e-3
    res = solve_equilibrium(m, q_guess=q_guess)
    assert res.converged and res.relative_residual <= 1e-9
    assert np.abs(kin.node_positions(res.q) - m.positions()).max() < 1e-9
    assert np.all(res.tensions >= 0) and res.tensions.max() > 10.0  # prestressed, tension-only
    # the equilibrium holds in the numpy statics too (relative to the prestress forces ~ 74 N x 0.3 m)
    assert np.abs(_numpy_residual(m, res.q, res.tensions)).max() < 1e-8 * res.force_scale
    assert np.allclose(res.lengths, kin.cable_lengths(res.q), atol=1e-12)


def test_s3_bilateral_equilibrium_is_near_the_model_configuration():
    # Bilateral, the three slack cables (rest length a hair above their length) push a few mN, so the
    # equilibrium sits ~1e-8 m away from the model configuration: tolerance 1e-6 m.
    m = catalog.load("s3-simplex")
    kin = Kinematics(m)
    res = solve_equilibrium(m, q_guess=kin.q0 + 0.01 * np.random.default_rng(2).standard_normal(m.dof),
                            bilateral=True)
    assert np.abs(kin.node_positions(res.q) - m.positions()).max() < 1e-6
    assert np.abs(_numpy_residual(m, res.q, res.tensions)).max() < 1e-8 * res.force_scale


def test_manipulator_home_is_held_by_inverse_statics_rest_lengths():
    m = catalog.load("manipulator")
    kin = Kinematics(m)
    L0, inv = statics.rest_lengths_for_pose(m, bilateral=True)
    res = solve_equilibrium(m, rest_lengths=L0, bilateral=True,
                            q_guess=kin.q0 + 0.01 * np.random.default_rng(3).standard_normal(m.dof))
    assert np.abs(kin.node_positions(res.q) - m.positions()).max() < 1e-9
    # the tensions are the (unique) inverse-statics tensions: 1e-8 N of ~4 N
    assert np.allclose(res.tensions, inv.tensions, atol=1e-8)
    assert np.any(res.tensions < 0)  # some cables push at home (docs/design.md)


def test_no_equilibrium_raises():
    # All cables far too long: every cable slack, the free top platform falls: no equilibrium exists.
    m = catalog.load("manipulator")
    with pytest.raises(EquilibriumError, match="no static equilibrium.*every cable is slack"):
        solve_equilibrium(m, rest_lengths=np.full(len(m.cables), 10.0))


def test_bad_input_is_named():
    m = catalog.load("s3-simplex")
    with pytest.raises(ModelError, match="q_guess has 3 coordinates"):
        solve_equilibrium(m, q_guess=[0.0, 0.0, 0.0])
    with pytest.raises(ModelError, match="2 rest lengths given for 12 cables"):
        solve_equilibrium(m, rest_lengths=[0.3, 0.3])
    with pytest.raises(ModelError, match="positive"):
        solve_equilibrium(m, rest_lengths=[-0.3] * 12)
    with pytest.raises(ModelError, match="no rest length"):
        solve_equilibrium(catalog.load("manipulator"))


def test_home_rest_lengths():
    s3 = home_rest_lengths(catalog.load("s3-simplex"))
    assert s3.rest_lengths is None and not s3.bilateral and s3.source == "model"
    op = home_rest_lengths(catalog.load("manipulator"))
    assert op.bilateral and op.rest_lengths.shape == (18,)
    assert "inverse statics" in op.note and "bilateral" in op.note and "cannot hold" in op.note


def test_old_operating_point_name_is_the_home_rest_lengths():
    # kept for older callers; the trajectory's operating point is tensdrake.diagrams.vibration_plants.operating_point
    assert operating_point is home_rest_lengths


def test_a_model_missing_some_rest_lengths_is_named_in_the_note():
    # Only cable 1 lacks its rest length: inverse statics holds the pose, and the note names the cable.
    m = catalog.load("s3-simplex")
    m = replace(m, cables=(replace(m.cables[0], rest_length=None),) + m.cables[1:])
    op = home_rest_lengths(m, bilateral=True)
    assert op.bilateral and op.rest_lengths.shape == (12,) and op.source.startswith("inverse statics")
    assert f"no rest length for cables {m.cables[0].name}" in op.note


def test_tension_only_solve_does_not_depend_on_round_off_in_the_start():
    """A fresh install failed the chapter-6 notebook: LM stalled on a slack kink (cables 3 and 8 slack,
    residual 38 N) for cable 5 shortened by 20 mm, from the model configuration. Which start stalls
    depends on round-off (machine, BLAS, versions); here starts within 1e-6 of home stand for that:
    17 of 40 stalled before the bilateral warm start. Every one must reach the same equilibrium."""
    model = catalog.load("s3-simplex")
    q0 = Kinematics(model).q0
    L = np.array([c.rest_length for c in model.cables])
    L[4] -= 0.020
    rng = np.random.default_rng(0)
    ref = solve_equilibrium(model, rest_lengths=L)
    for _ in range(12):
        eq = solve_equilibrium(model, rest_lengths=L, q_guess=q0 + rng.normal(scale=1e-6, size=q0.shape))
        assert eq.relative_residual <= 1e-9
        # the same equilibrium: tensions to 1e-6 N (the solve converges to ~1e-11 of the force scale)
        np.testing.assert_allclose(eq.tensions, ref.tensions, atol=1e-6)
