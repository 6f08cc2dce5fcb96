"""Statics on the joint tree: counts, inverse statics, rest lengths. Each claim against an independent truth."""

import math

import numpy as np
import pytest

from tensdrake import allocation, catalog, formfinding, statics
from tensdrake.cable_law import cable_parameters, tension
from tensdrake.inertia import platform_mass
from tensdrake.kinematics import Kinematics, rot_z
from tensdrake.model import Cable, Joint, ModelError, Node, Strut, Tensegrity

G = 9.80665


@pytest.fixture(scope="module")
def manipulator():
    return catalog.load("manipulator")


# --------------------------------------------------------------------------------------------------
# Manipulator home pose: unique gravity tensions, some compressive
# --------------------------------------------------------------------------------------------------

def _cable_force_columns(model, nodes_of_interest, moment_about=None):
    """Per cable: (net force, net moment about ``moment_about``) that the cable applies to the node set."""
    x = model.positions()
    idx = model._node_index()
    cols = []
    for c in model.cables:
        a, b = idx[c.nodes[0]], idx[c.nodes[1]]
        u = (x[b] - x[a]) / np.linalg.norm(x[b] - x[a])
        f, m = np.zeros(3), np.zeros(3)
        for node, direction in ((a, u), (b, -u)):  # unit tension pulls each end towards the other
            if model.nodes[node].name in nodes_of_interest:
                f += direction
                m += np.cross(x[node] - moment_about, direction)
        cols.append((f, m))
    return cols


def _brute_force_tensions(model):
    """Newton-Euler balance body by body, independent of Kinematics: the subsystem hanging on the free
    top platform (platform + struts 4-6, joined to the rest by cables only) has zero net force and
    moment; each strut has zero moment about its universal joint's two axes."""
    x = model.positions()
    idx = model._node_index()
    g = np.asarray(model.gravity)
    rows, rhs = [], []
    # 1) the top subsystem: 6 equations, moments about the world origin
    sub_nodes = {"G4", "G5", "G6", "H4", "H5", "H6"}
    cols = _cable_force_columns(model, sub_nodes, np.zeros(3))
    Fg, Mg = np.zeros(3), np.zeros(3)
    for k in (4, 5, 6):
        s = model.body(f"S{k}")
        mid = 0.5 * (x[idx[s.nodes[0]]] + x[idx[s.nodes[1]]])
        Fg += model.strut_mass(s) * g
        Mg += np.cross(mid, model.strut_mass(s) * g)
    up = model.body("upper")
    Fg += platform_mass(up) * g
    Mg += np.cross(np.asarray(up.position), platform_mass(up) * g)
    for i in range(3):
        rows.append([f[i] for f, _ in cols])
        rhs.append(-Fg[i])
    for i in range(3):
        rows.append([m[i] for _, m in cols])
        rhs.append(-Mg[i])
    # 2) each strut about its universal joint (frames Rz(fi); both platforms level at home)
    for j in model.joints:
        if j.kind != "universal":
            continue
        s = model.body(j.child)
        p = x[idx[j.node]]
        other = s.nodes[1] if s.nodes[0] == j.node else s.nodes[0]
        d = x[idx[other]] - p
        axis1 = rot_z(j.frame_rpy[2]) @ np.array([1.0, 0.0, 0.0])
        axis2 = np.cross(d, axis1)
        axis2 /= np.linalg.norm(axis2)
        cols = _cable_force_columns(model, {other}, p)  # forces at the joint node have no moment about it
        mg = np.cross(0.5 * d, model.strut_mass(s) * g)
        for ax in (axis1, axis2):
            rows.append([m @ ax for _, m in cols])
            rhs.append(-(mg @ ax))
    return np.linalg.solve(np.array(rows), np.array(rhs))


def test_manipulator_home_counts(manipulator):
    a = statics.analyse(manipulator)
    assert a.nq == 18 and a.n_cables == 18
    assert a.rank == 18 and a.self_stress_states == 0 and a.mechanism_count == 0 and a.n_trivial == 0
    # the rank decision has a wide gap: smallest singular value far above the tolerance
    assert a.singular_values[-1] > 1e-3 * a.singular_values[0]


def test_manipulator_gravity_tensions_match_brute_force_balance(manipulator):
    r = statics.inverse_statics(manipulator)
    t_bf = _brute_force_tensions(manipulator)
    # both are exact linear solves of the same physics: agreement to round-off (tensions ~ 4 N)
    np.testing.assert_allclose(r.tensions, t_bf, rtol=0, atol=1e-9)
    assert r.method == "least-squares" and r.held and r.residual < 1e-10
    # the thesis geometry pushes: unique tensions, 12 of 18 negative (all spool cables), piezo cables pull
    assert r.compressive_cables == [i + 1 for i in range(18) if t_bf[i] < 0]
    assert r.compressive_cables == [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18]
    assert not r.feasible and "push" in r.message
    assert r.min_tension == pytest.approx(t_bf.min())


def test_manipulator_gravity_tensions_match_virtual_work_finite_differences(manipulator):
    """Second formulation: J and Q_g = -dV/dq by central differences of lengths and potential energy."""
    kin = Kinematics(manipulator)
    q0, h = kin.q0, 1e-6
    g = np.asarray(manipulator.gravity)

    def V(q):
        return -float(kin.body_mass @ (kin.body_poses(q)[1] @ g))

    J = np.zeros((18, kin.nq))
    Q = np.zeros(kin.nq)
    for k in range(kin.nq):
        e = np.zeros(kin.nq)
        e[k] = h
        J[:, k] = (kin.cable_lengths(q0 + e) - kin.cable_lengths(q0 - e)) / (2 * h)
        Q[k] = -(V(q0 + e) - V(q0 - e)) / (2 * h)
    t_fd = np.linalg.solve(J.T, Q)
    # central differences: truncation ~h^2, round-off ~eps/h ~ 1e-10 -> 1e-6 N is generous and still tight
    np.testing.assert_allclose(statics.inverse_statics(manipulator).tensions, t_fd, atol=1e-6)


def test_manipulator_rest_lengths_reproduce_tensions(manipulator):
    L0, res = statics.rest_lengths_for_pose(manipulator, bilateral=True)
    k_s, b_s, l_a00, c_a = cable_parameters(manipulator)
    L = Kinematics(manipulator).cable_lengths(Kinematics(manipulator).q0)
    F = tension(L, 0.0, L0, 0.0, 0.0, k_s, b_s, l_a00, c_a, bilateral=True)
    np.testing.assert_allclose(F, res.tensions, atol=1e-9)
    assert np.all(L0[np.array(res.compressive_cables) - 1] > L[np.array(res.compressive_cables) - 1])
    m2 = statics.model_at_rest_lengths_for_pose(manipulator)
    np.testing.assert_allclose([c.rest_length for c in m2.cables], L0)
    with pytest.raises(ModelError, match="push"):
        statics.rest_lengths_for_pose(manipulator, bilateral=False)


# --------------------------------------------------------------------------------------------------
# Counting against the classical pin-jointed equilibrium matrix
# --------------------------------------------------------------------------------------------------

def _pin_jointed_counts(model, allowed):
    """Nodal equilibrium matrix with bars as elements: one row per free direction of each node
    (``allowed``: node name -> list of unit directions). Returns (s, m, cable part of null space)."""
    x = model.positions()
    idx = model._node_index()
    elements = [s.nodes for s in model.struts] + [c.nodes for c in model.cables]
    rows = []
    for name, dirs in allowed.items():
        i = idx[name]
        for d in dirs:
            row = []
            for a, b in elements:
                ia, ib = idx[a], idx[b]
                u = (x[ib] - x[ia]) / np.linalg.norm(x[ib] - x[ia])
                row.append(d @ u if i == ia else (-d @ u if i == ib else 0.0))
            rows.append(row)
    A = np.array(rows)
    sv = np.linalg.svd(A, compute_uv=False)
    r = int(np.sum(sv > 1e-9 * sv[0]))
    _, _, vt = np.linalg.svd(A)
    null = vt[r:].T
    return len(elements) - r, A.shape[0] - r, null[len(model.struts):], len(elements), A.shape[0]


def _same_span(U, V):
    if U.shape[1] != V.shape[1]:
        return False
    return np.linalg.matrix_rank(np.hstack([U, V]), tol=1e-8) == U.shape[1]


E3 = [np.array(v, float) for v in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]


def test_s3_simplex_counts_match_pin_jointed():
    m = catalog.load("s3-simplex")
    a = statics.analyse(m)
    allowed = {"11": [], "21": [E3[0]], "31": [E3[0], E3[1]], "12": E3, "22": E3, "32": E3}
    s, mech, cable_null, b, nfree = _pin_jointed_counts(m, allowed)
    assert (a.self_stress_states, a.mechanism_count) == (s, mech) == (3, 0)
    assert a.self_stress_states - a.mechanism_count == b - nfree  # Maxwell / Pellegrino-Calladine
    assert a.n_trivial == 3  # each strut's spin about its own axis
    assert _same_span(a.self_stress, cable_null)


def test_tower_counts_match_pin_jointed():
    m = catalog.load("tower")
    a = statics.analyse(m)
    allowed = {str(i): E3 for i in range(4, 10)}
    s, mech, cable_null, b, nfree = _pin_jointed_counts(m, allowed)
    assert (a.self_stress_states, a.mechanism_count) == (s, mech)
    assert a.self_stress_states - a.mechanism_count == b - nfree == 3
    assert a.n_trivial == 6
    assert _same_span(a.self_stress, cable_null)


def _prism_model(p=3, twist=None, gravity=(0.0, 0.0, 0.0)):
    """A regular p-prism (9 cables for p = 3) supported like the S3: ball, ball on a line, ball on a plane."""
    eq = formfinding.prism_equilibrium(p)
    tw = eq.twist if twist is None else twist
    x = formfinding.prism_positions(p, tw, radius=0.25, height=0.5)
    elems, groups = formfinding.prism_connectivity(p)
    names = [f"b{i}" for i in range(p)] + [f"t{i}" for i in range(p)]
    nodes = tuple(Node(n, tuple(v)) for n, v in zip(names, x))
    struts = tuple(Strut(f"S{k}", (names[i], names[j]), diameter=0.01, density=2700.0)
                   for k, (i, j) in enumerate(e for e, g in zip(elems, groups) if g == "strut"))
    cables = tuple(Cable(f"C{k + 1}", (names[i], names[j]), specific_stiffness=179e3, group=g)
                   for k, ((i, j), g) in enumerate([(e, g) for e, g in zip(elems, groups) if g != "strut"]))
    line = tuple(x[1] - x[0])
    joints = (Joint("J0", "ball", child="S0", node="b0"),
              Joint("J1", "ball_on_line", child=struts[1].name, node="b1", axes=(line,)),
              Joint("J2", "ball_on_plane", child=struts[2].name, node="b2", axes=((0.0, 0.0, 1.0),)))
    joints = joints + tuple(Joint(f"J{k}", "ball_on_plane", child=struts[k].name, node=f"b{k}",
                                  axes=((0.0, 0.0, 1.0),)) for k in range(3, p))
    return Tensegrity("prism", nodes, struts, cables, joints=joints, gravity=gravity), eq, x, elems, groups


def test_three_prism_one_self_stress_one_mechanism():
    m, eq, x, elems, groups = _prism_model()
    a = statics.analyse(m)
    assert len(m.cables) == 9
    assert (a.self_stress_states, a.mechanism_count) == (1, 1)
    # the self-stress is the force-density solution: tension = q x length, q = 1/sqrt(3) (rings), 1 (verticals)
    cab = [(e, g) for e, g in zip(elems, groups) if g != "strut"]
    t_fd = np.array([eq.force_densities[g] * np.linalg.norm(x[i] - x[j]) for (i, j), g in cab])
    v = a.self_stress[:, 0]
    v = v * np.sign(v @ t_fd)
    np.testing.assert_allclose(v, t_fd / np.linalg.norm(t_fd), atol=1e-9)


def test_prism_off_twist_has_no_self_stress():
    m, *_ = _prism_model(twist=math.radians(40))
    a = statics.analyse(m)
    assert a.self_stress_states == 0 and a.mechanism_count == 0


def test_redundant_qp_least_prestress_with_t_min():
    """One self-stress sigma: the least prestress with t >= t_min is t = t_min sigma / min(sigma)."""
    m, *_ = _prism_model()
    r = statics.inverse_statics(m, t_min=10.0)
    sigma = statics.analyse(m).self_stress[:, 0]
    sigma = sigma * np.sign(sigma.sum())
    assert r.method == "qp" and r.feasible
    np.testing.assert_allclose(r.tensions, 10.0 * sigma / sigma.min(), rtol=1e-6)
    assert np.linalg.norm(statics.equilibrium_matrix(m) @ r.tensions) < 1e-8


def test_s3_cross_diagonals_cannot_carry_prestress():
    """The reference file's cross-diagonals (cables 4, 5, 11) carry zero force in the prestress: no
    self-stress puts them in tension, so t >= t_min > 0 is infeasible and they are named."""
    r = statics.inverse_statics(catalog.load("s3-simplex"), t_min=10.0)
    assert r.method == "qp" and not r.feasible
    assert r.limiting_cables == [4, 5, 11]
    assert "4, 5, 11" in r.message


@pytest.mark.parametrize("seed", range(8))
def test_limiting_cables_do_not_depend_on_the_self_stress_basis(seed):
    """The optimal self-stress of the best-minimum-tension LP is not unique, and the vertex a solver
    returns depends on its version and on the basis it is given (a fresh install once named all 12
    cables). The limiting set is a property of the structure: every rotation of the self-stress basis,
    and a load part t_p in the self-stress space, name the same cables."""
    st = statics.analyse(catalog.load("s3-simplex"))
    rng = np.random.default_rng(seed)
    R, _ = np.linalg.qr(rng.normal(size=(st.self_stress_states,) * 2))
    N = st.self_stress @ R
    t_p = N @ rng.normal(size=N.shape[1]) * (0.0 if seed % 2 else 100.0)
    tau, limiting = allocation.best_min_tension(t_p, N)
    assert limiting == [4, 5, 11]
    assert abs(tau) < 1e-6 * max(1.0, np.abs(t_p).max())


# --------------------------------------------------------------------------------------------------
# Signs: a hanging strut
# --------------------------------------------------------------------------------------------------

def _hanging(tilt=0.0):
    top = np.array([0.0, 0.0, 0.0])
    bottom = top + 0.5 * np.array([math.sin(tilt), 0.0, -math.cos(tilt)])
    nodes = (Node("anchor", (0.0, 0.0, 0.3)), Node("top", tuple(top)), Node("bottom", tuple(bottom)))
    struts = (Strut("S", ("top", "bottom"), diameter=0.01, density=2700.0),)
    cables = (Cable("C1", ("anchor", "top"), specific_stiffness=179e3),)
    joints = (Joint("J", "free", child="S"),)
    return Tensegrity("hanging", nodes, struts, cables, joints=joints)


def test_hanging_strut_tension_is_its_weight_plus_node_load():
    m = _hanging()
    mass = m.strut_mass(m.struts[0])
    r = statics.inverse_statics(m)
    assert r.held and r.feasible and r.tensions[0] == pytest.approx(mass * G, rel=1e-12)
    r2 = statics.inverse_statics(m, node_forces={"bottom": (0.0, 0.0, -10.0)})
    assert r2.tensions[0] == pytest.approx(mass * G + 10.0, rel=1e-12)
    f = np.zeros((3, 3))
    f[2, 2] = +1.0  # lifting the strut relieves the cable
    assert statics.inverse_statics(m, node_forces=f).tensions[0] == pytest.approx(mass * G - 1.0, rel=1e-12)


def test_tilted_hanging_strut_cannot_be_held():
    r = statics.inverse_statics(_hanging(tilt=0.3))
    assert not r.held and not r.feasible and r.residual > 1e-3
    assert "outside the range" in r.message


def test_bad_input_errors(manipulator):
    with pytest.raises(ModelError, match="18 coordinates"):
        statics.analyse(manipulator, q=np.zeros(5))
    with pytest.raises(ModelError, match=r"shape \(12, 3\)"):
        statics.inverse_statics(manipulator, node_forces=np.zeros((12, 2)))
    with pytest.raises(ModelError, match="unknown node 'X9'"):
        statics.inverse_statics(manipulator, node_forces={"X9": (0, 0, 1)})
    with pytest.raises(ModelError, match="finite"):
        statics.inverse_statics(manipulator, q=np.full(18, np.nan))


def test_prism_prestress_stiffness_matches_energy_second_difference():
    """Second formulation: the self-stress energy sum t L(q) along the mechanism, differenced twice."""
    m, *_ = _prism_model()
    a = statics.analyse(m)
    t = a.self_stress[:, 0] * np.sign(a.self_stress[:, 0].sum()) * 100.0
    K = statics.prestress_stiffness(m, t)
    kin = Kinematics(m)
    mu, h = a.mechanisms[:, 0], 1e-4
    E = lambda s: t @ kin.cable_lengths(kin.q0 + s * mu)  # noqa: E731
    assert K[0, 0] == pytest.approx((E(h) - 2 * E(0) + E(-h)) / h ** 2, rel=1e-5)
    assert K[0, 0] > 0   # the regular prism is prestress-stable
    with pytest.raises(ModelError, match="one entry per cable"):
        statics.prestress_stiffness(m, np.ones(3))


def test_bilateral_is_minimum_norm_and_feasible_stays_tension_only(manipulator):
    rb = statics.inverse_statics(manipulator, bilateral=True)
    ru = statics.inverse_statics(manipulator)
    np.testing.assert_allclose(rb.tensions, ru.tensions, atol=1e-12)  # s = 0: one solution
    assert not rb.feasible and rb.held
    # redundant: the minimum-norm bilateral answer of a pure prestress problem is zero tension
    m, *_ = _prism_model()
    r = statics.inverse_statics(m, bilateral=True)
    assert r.method == "min-norm" and np.allclose(r.tensions, 0.0) and r.feasible


def test_best_prestress_is_the_max_min_state_by_sampling():
    """Brute force: no sampled self-stress state (scaled to a largest tension of 1) has a larger smallest
    tension than best_prestress's, and its state is a self-stress with that smallest tension. The LP is
    basis-independent (tau <= t <= 1): a rotated basis gives the same optimum (to the solver's 1e-9)."""
    m = catalog.load("manipulator-3")
    a = statics.analyse(m)
    t, smallest, limiting = statics.best_prestress(m)
    assert smallest > 0.2 and np.max(t) == pytest.approx(1.0) and np.min(t) == pytest.approx(smallest)
    assert np.linalg.norm(statics.equilibrium_matrix(m) @ t) < 1e-9
    assert limiting == [i + 1 for i in range(len(t)) if t[i] <= smallest + 1e-9]
    rng = np.random.default_rng(0)
    X = a.self_stress @ rng.normal(size=(a.self_stress_states, 20000))
    ratios = X.min(axis=0) / X.max(axis=0)
    ratios[X.max(axis=0) <= 0] = -np.inf
    assert ratios.max() <= smallest + 1e-12
    Q, _ = np.linalg.qr(rng.normal(size=(a.self_stress_states,) * 2))
    _, tau = allocation.max_min_tension(np.zeros(len(t)), a.self_stress @ Q, upper=1.0)
    assert tau == pytest.approx(smallest, abs=1e-9)


def test_equilibrium_matrix_is_the_pin_jointed_one_through_the_node_jacobian():
    """Chain rule, a second formulation of A = J^T: dL/dq = (dL/dx) (dx/dq), with dL/dx the columns of
    the pin-jointed nodal equilibrium matrix (formfinding) of the cables. Both are complex-step or
    closed form: round-off only (1e-12)."""
    for name in ("manipulator", "s3-simplex", "tower-2"):
        m = catalog.load(name)
        kin = Kinematics(m)
        A_nodal = formfinding.nodal_equilibrium_matrix(m.positions(), m.cable_node_indices())
        np.testing.assert_allclose(statics.equilibrium_matrix(kin), kin.node_jacobian(kin.q0).T @ A_nodal,
                                   rtol=0, atol=1e-12)


def test_more_bad_input_is_named(manipulator):
    with pytest.raises(ModelError, match="t_min = -1.0 N: must be finite and >= 0"):
        statics.inverse_statics(manipulator, t_min=-1.0)
    with pytest.raises(ModelError, match=r"node_forces\['G4'\] must be a finite 3-vector"):
        statics.inverse_statics(manipulator, node_forces={"G4": (0.0, np.nan, 1.0)})
    with pytest.raises(ModelError, match="mechanisms must be columns of 18"):
        statics.prestress_stiffness(manipulator, np.ones(18), mechanisms=np.ones((5, 1)))
    with pytest.raises(ModelError, match="one tension and one length per cable"):
        statics.rest_lengths_for_tensions(manipulator, np.ones(3), np.ones(18))
    with pytest.raises(ModelError, match="C1.*tension -200000 N asks for rest length"):
        statics.rest_lengths_for_tensions(manipulator, np.full(18, -2e5), manipulator.cable_lengths())


def test_best_prestress_when_every_state_makes_a_cable_push():
    """The ch.-7 tower: no non-zero self-stress state has all tensions >= 0, so the best state has a
    negative smallest tension (found with one LP per cable held at the largest tension 1). Brute force
    over 200000 sampled states (max/min ratios) reaches it from below to ~1e-4."""
    m = catalog.load("tower")
    a = statics.analyse(m)
    t, smallest, limiting = statics.best_prestress(m)
    assert np.max(t) == pytest.approx(1.0) and np.min(t) == pytest.approx(smallest) and smallest < 0
    assert np.linalg.norm(statics.equilibrium_matrix(m) @ t) < 1e-9
    X = a.self_stress @ np.random.default_rng(0).normal(size=(a.self_stress_states, 200000))
    ratios = np.where(X.max(axis=0) > 0, X.min(axis=0) / X.max(axis=0), -np.inf)
    assert smallest - 1e-4 < ratios.max() <= smallest + 1e-12
    assert limiting == [i + 1 for i in range(len(t)) if t[i] <= smallest + 1e-9]
