"""The Drake plant built from model data agrees with the numpy kinematics, the inertia formulas and the
reference file, and the plant + cables diagram applies the cable forces with the right sign."""

from dataclasses import replace

import numpy as np
import pytest
from pydrake.multibody.tree import BallRpyJoint, BodyIndex, PrismaticJoint, RevoluteJoint, RpyFloatingJoint, UniversalJoint, WeldJoint
from pydrake.systems.framework import DiagramBuilder

from tensdrake import catalog, inertia
from tensdrake.cable_law import cable_parameters, tension
from tensdrake.diagrams.plant import build_diagram, build_plant
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError

NAMES = ["planar", "s3-simplex", "tower", "manipulator"]


def _plant(model, time_step=0.0):
    return build_plant(DiagramBuilder(), model, time_step)


@pytest.mark.parametrize("name", NAMES)
def test_node_positions_match_kinematics(name):
    # Independent truth: tensdrake.kinematics (numpy, its own joint formulas). Both are exact
    # compositions of rotations, so they agree to round-off: 1e-12 m.
    m = catalog.load(name)
    mp = _plant(m)
    kin = Kinematics(m)
    assert mp.plant.num_positions() == m.dof == mp.plant.num_velocities()
    ctx = mp.plant.CreateDefaultContext()
    assert np.array_equal(mp.positions(ctx), kin.q0)  # the default state IS the model configuration
    assert np.allclose(mp.node_positions(ctx), m.positions(), atol=1e-12)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = kin.q0 + 0.4 * rng.standard_normal(m.dof)
        mp.set_positions(ctx, q)
        assert np.allclose(mp.node_positions(ctx), kin.node_positions(q), atol=1e-12)
        assert np.allclose(mp.positions(ctx), q, atol=0)


@pytest.mark.parametrize("name", NAMES)
def test_body_frames_are_the_kinematics_frames(name):
    m = catalog.load(name)
    mp = _plant(m)
    kin = Kinematics(m)
    ctx = mp.plant.CreateDefaultContext()
    for i, b in enumerate(kin.body_names):
        X = mp.plant.EvalBodyPoseInWorld(ctx, mp.bodies[b])
        assert np.allclose(X.rotation().matrix(), kin.body_R0[i], atol=1e-12)
        assert np.allclose(X.translation(), kin.body_p0[i], atol=1e-12)


def test_manipulator_inertia_matches_reference_file():
    # The reference file's derived values (Simscape CalculateFromGeometry): strut 0.07634 kg,
    # platform 0.98266 kg. They are rounded to ~16 digits, so rtol 1e-12.
    m = catalog.load("manipulator")
    ref = catalog.reference("manipulator_type1")["derived_inertia"]
    mp = _plant(m)
    ctx = mp.plant.CreateDefaultContext()
    for k in range(1, 7):
        M = mp.bodies[f"S{k}"].CalcSpatialInertiaInBodyFrame(ctx)
        assert M.get_mass() == pytest.approx(ref["strut_mass_kg"], rel=1e-12)
        assert M.get_mass() == pytest.approx(0.07634, abs=5e-6)
        I = M.CalcRotationalInertia().CopyToFullMatrix3()
        assert np.allclose(np.diag(I), [ref["strut_Ixx_Iyy_about_center"]] * 2 + [ref["strut_Izz"]], rtol=1e-12)
        assert np.allclose(I - np.diag(np.diag(I)), 0, atol=1e-18)
        assert np.allclose(M.get_com(), 0, atol=0)
    for name in ("lower", "upper"):
        M = mp.bodies[name].CalcSpatialInertiaInBodyFrame(ctx)
        assert M.get_mass() == pytest.approx(ref["platform_mass_kg"], rel=1e-12)
        assert M.get_mass() == pytest.approx(0.98266, abs=5e-6)
        I = np.diag(M.CalcRotationalInertia().CopyToFullMatrix3())
        assert np.allclose(I, [ref["platform_Ixx_Iyy"]] * 2 + [ref["platform_Izz"]], rtol=1e-12)


@pytest.mark.parametrize("name", ["s3-simplex", "tower"])
def test_strut_inertia_is_the_inertia_module(name):
    m = catalog.load(name)
    mp = _plant(m)
    ctx = mp.plant.CreateDefaultContext()
    for s in m.struts:
        M = mp.bodies[s.name].CalcSpatialInertiaInBodyFrame(ctx)
        mass = m.strut_mass(s)
        assert M.get_mass() == pytest.approx(mass, rel=1e-14)
        want = inertia.cylinder_inertia(mass, s.diameter, m.strut_length(s))
        assert np.allclose(np.diag(M.CalcRotationalInertia().CopyToFullMatrix3()), want, rtol=1e-12)


def test_joint_kinds_and_sliders():
    mp = _plant(catalog.load("manipulator"))
    assert isinstance(mp.joints["U1"][0], UniversalJoint)
    assert isinstance(mp.joints["base"][0], WeldJoint)
    top = mp.joints["top"][0]
    assert isinstance(top, RpyFloatingJoint) and top.num_positions() == 6 == top.num_velocities()
    mp = _plant(catalog.load("s3-simplex"))
    assert [type(j) for j in mp.joints["J1"]] == [BallRpyJoint]
    assert [type(j) for j in mp.joints["J2"]] == [PrismaticJoint, BallRpyJoint]
    assert [type(j) for j in mp.joints["J3"]] == [PrismaticJoint, PrismaticJoint, BallRpyJoint]
    assert isinstance(_plant(catalog.load("planar")).joints["pin2"][0], RevoluteJoint)


def test_gravity_and_damping_come_from_the_model():
    m = catalog.load("manipulator")
    m = replace(m, gravity=(0.1, 0.2, -3.0),
                joints=tuple(replace(j, damping=0.05) if j.kind == "universal" else j for j in m.joints))
    mp = _plant(m)
    assert np.allclose(mp.plant.gravity_field().gravity_vector(), [0.1, 0.2, -3.0])
    assert mp.joints["U3"][0].default_damping() == 0.05
    assert mp.joints["top"][0].default_angular_damping() == 0.0


def test_discrete_plant_and_bad_time_step():
    mp = _plant(catalog.load("planar"), time_step=1e-4)
    assert mp.plant.time_step() == 1e-4
    with pytest.raises(ModelError, match="time step"):
        _plant(catalog.load("planar"), time_step=-1.0)


@pytest.mark.parametrize("name", ["s3-simplex", "manipulator"])
def test_attachments_sit_on_the_cable_nodes(name):
    m = catalog.load(name)
    mp = _plant(m)
    ctx = mp.plant.CreateDefaultContext()
    att = mp.attachments
    assert att.num_bodies == mp.plant.num_bodies()
    ij = m.cable_node_indices()
    x = m.positions()
    for i in range(len(m.cables)):
        for body, p, node in ((att.body_a[i], att.p_a[i], ij[i, 0]), (att.body_b[i], att.p_b[i], ij[i, 1])):
            X = mp.plant.EvalBodyPoseInWorld(ctx, mp.plant.get_body(BodyIndex(int(body))))
            assert np.allclose(X.multiply(p), x[node], atol=1e-12)
            assert mp.plant.get_body(BodyIndex(int(body))).name() in (m.node_carriers()[node], "world")


@pytest.mark.parametrize("name", ["planar", "s3-simplex", "manipulator"])
def test_diagram_generalised_forces_equal_numpy_statics(name):
    """Wiring and sign: the plant's generalised force at v = 0 equals the numpy one,
    tau_v = N(q)^T (Q_gravity - J^T t), with t the appendix-B tensions (cable_law) at the numpy lengths
    and N = dqdot/dv from Drake (ball / free joints: v are angular velocities). Tolerance: round-off
    of forces ~100 N at lever ~0.3 m -> 1e-9 absolute."""
    m = catalog.load(name)
    kin = Kinematics(m)
    rl = None
    if name == "manipulator":
        rl = np.asarray(m.cable_lengths()) * 0.999  # every cable taut
    md = build_diagram(m, rest_lengths=rl, bilateral=True)
    ctx = md.diagram.CreateDefaultContext()
    pctx = md.plant.GetMyContextFromRoot(ctx)
    q = kin.q0 + 0.01 * np.random.default_rng(3).standard_normal(m.dof)
    md.model_plant.set_positions(pctx, q)
    xdot = md.diagram.EvalTimeDerivatives(ctx).CopyToVector()
    nq = m.dof
    tau = md.model_plant.v_from_plant(md.plant.CalcMassMatrix(pctx) @ xdot[nq:])
    L0 = np.array([c.rest_length for c in m.cables]) if rl is None else rl
    k_s, b_s, l_a00, c_a = cable_parameters(m)
    L = kin.cable_lengths(q)
    t = tension(L, 0.0, L0, 0.0, 0.0, k_s, b_s, l_a00, c_a, bilateral=True)
    assert np.allclose(md.cables.GetOutputPort("tensions").Eval(md.cables.GetMyContextFromRoot(ctx)), t, atol=1e-9)
    Q = kin.gravity_force(q) - kin.cable_jacobian(q).T @ t
    N_plant = md.plant.MakeVelocityToQDotMap(pctx).toarray()
    mp = md.model_plant
    N = N_plant[np.ix_(mp.q_index, mp.v_index)]  # model order
    assert np.abs(Q).max() > 1.0  # a real load, not a trivially zero one
    assert np.allclose(tau, N.T @ Q, atol=1e-9)


def test_missing_rest_lengths_are_a_clear_error():
    with pytest.raises(ModelError, match="no rest length"):
        build_diagram(catalog.load("manipulator"))
    with pytest.raises(ModelError, match="rest lengths given"):
        build_diagram(catalog.load("manipulator"), rest_lengths=[0.2] * 3)


def test_bad_rest_lengths_name_the_cable():
    m = catalog.load("manipulator")
    piezo = next(c for c in m.cables if c.piezo)  # a piezo cable needs more than its stack's length
    rl = np.asarray(m.cable_lengths(), float).copy()
    rl[m.cables.index(piezo)] = 0.5 * piezo.piezo.rest_length
    with pytest.raises(ModelError, match=f"cable {piezo.name} must be finite and positive, above its piezo"):
        build_diagram(m, rest_lengths=rl)
    with pytest.raises(ModelError, match="rest lengths must be numbers"):
        build_diagram(m, rest_lengths=["long"] * len(m.cables))
    with pytest.raises(ModelError, match="discrete contact approximation must be one of"):
        build_plant(DiagramBuilder(), m, 0.0, discrete_contact_approximation="magic")
