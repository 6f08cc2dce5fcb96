"""Numpy forward kinematics: model configuration, rigid struts, exact Jacobians."""

import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.kinematics import Kinematics, matrix_rpy, rpy_matrix

NAMES = ["planar", "s3-simplex", "tower", "manipulator"]


@pytest.mark.parametrize("name", NAMES)
def test_q0_reproduces_model_configuration(name):
    m = catalog.load(name)
    k = Kinematics(m)
    assert k.nq == m.dof == len(k.q_names)
    assert np.allclose(k.node_positions(k.q0), m.positions(), atol=1e-14)


@pytest.mark.parametrize("name", NAMES)
def test_struts_stay_rigid_at_random_q(name):
    m = catalog.load(name)
    k = Kinematics(m)
    rng = np.random.default_rng(1)
    ij = m.strut_node_indices()
    L0 = np.linalg.norm(np.diff(m.positions()[ij], axis=1)[:, 0], axis=1)
    for _ in range(5):
        x = k.node_positions(k.q0 + 0.2 * rng.standard_normal(k.nq))
        L = np.linalg.norm(x[ij[:, 1]] - x[ij[:, 0]], axis=1)
        assert np.allclose(L, L0, rtol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_complex_step_jacobian_matches_finite_differences(name):
    m = catalog.load(name)
    k = Kinematics(m)
    q = k.q0 + 0.05 * np.random.default_rng(2).standard_normal(k.nq)
    J = k.cable_jacobian(q)
    h = 1e-6
    J_fd = np.array([(k.cable_lengths(q + h * e) - k.cable_lengths(q - h * e)) / (2 * h) for e in np.eye(k.nq)]).T
    # central differences are accurate to O(h^2) ~ 1e-10 for these O(1) second derivatives
    assert np.allclose(J, J_fd, atol=1e-8)


def test_manipulator_home_angles_are_the_thesis():
    k = Kinematics(catalog.load("manipulator"))
    q = dict(zip(k.q_names, np.degrees(k.q0)))
    # ch. 8 reference: lower struts' universal angles +30/+30 deg, upper struts' -30/-30 deg
    for s in range(1, 4):
        assert q[f"U{s}.x"] == pytest.approx(30.0) and q[f"U{s}.y"] == pytest.approx(30.0)
    for s in range(4, 7):
        assert q[f"U{s}.x"] == pytest.approx(-30.0) and q[f"U{s}.y"] == pytest.approx(-30.0)
    assert np.radians(q["top.z"]) == pytest.approx(0.5)


def test_rpy_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(20):
        rpy = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        assert np.allclose(matrix_rpy(rpy_matrix(rpy)), rpy)


def test_gravity_force_is_minus_potential_gradient():
    """Q_g = -dV/dq with V = sum m g z: an independent check by finite differences of the potential."""
    m = catalog.load("manipulator")
    k = Kinematics(m)
    g = np.array(m.gravity)

    def V(q):
        return -float(np.sum(k.body_mass * (k.body_poses(q)[1] @ g)))

    h = 1e-6
    grad = np.array([(V(k.q0 + h * e) - V(k.q0 - h * e)) / (2 * h) for e in np.eye(k.nq)])
    assert np.allclose(k.gravity_force(k.q0), -grad, atol=1e-7)
