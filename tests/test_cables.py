"""The vectorised cable LeafSystem (systems/cables.py) on small plants built here by hand."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, MultibodyForces, PlanarJoint, PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, InputPortIndex, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import ConstantVectorSource, FirstOrderTaylorApproximation, Linearize

from tensdrake import cable_law
from tensdrake.model import Cable, Node, Piezo, Tensegrity
from tensdrake.systems.cables import FAST_KERNELS, CableAttachments, CableEvaluator_, CableForces, joint_tree
from tensdrake.tree_kernels import JOINT_KINDS, JointTree

K, C, M, L0 = 1e3, 1.0, 1.0, 1.0  # N/m, N s/m, kg, m: the single-cable oscillator
G = 9.81
PIEZO = Piezo(stiffness=11.86e6, rest_length=0.061, stroke_min=-6e-5, stroke_max=6e-5)


def cable_model(rest_lengths, k_s, b_s, piezo=None, name="cables"):
    """A model that only carries cable data (node positions are irrelevant to the system)."""
    piezo = piezo or [False] * len(rest_lengths)
    nodes, cables = [], []
    for i, (r, pz) in enumerate(zip(rest_lengths, piezo)):
        nodes += [Node(f"a{i}", (float(i), 0.0, 0.0)), Node(f"b{i}", (float(i), 0.0, 1.0))]
        cables.append(Cable(f"C{i + 1}", (f"a{i}", f"b{i}"), specific_stiffness=k_s, specific_damping=b_s,
                            rest_length=r, actuation="piezo" if pz else "spool", piezo=PIEZO if pz else None))
    return Tensegrity(name, tuple(nodes), (), tuple(cables))


def wire(builder, plant, cables, forces="generalized"):
    builder.Connect(plant.get_state_output_port(), cables.GetInputPort("plant_state"))
    if forces == "generalized":
        builder.Connect(cables.GetOutputPort("generalized_forces"), plant.get_applied_generalized_force_input_port())
    else:
        builder.Connect(cables.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())


def slider(hold="gravity", damping=C, export_strokes=False, bilateral=False, fast=True, forces=None):
    """1 kg on a vertical PrismaticJoint (q = z), hanging from the world origin by one cable
    (k_s = k L0, b_s = c L0, so k = 1e3 N/m, c = 1 N s/m). Held taut by gravity or, with gravity
    off, by a constant 20 N downward generalised force. Continuous plant."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    body = plant.AddRigidBody("mass", SpatialInertia.SolidSphereWithMass(M, 0.05))
    plant.AddJoint(PrismaticJoint("z", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0]))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -G if hold == "gravity" else 0.0])
    plant.Finalize()
    att = CableAttachments(np.array([0]), np.zeros((1, 3)), np.array([int(body.index())]), np.zeros((1, 3)),
                           plant.num_bodies())
    cables = builder.AddSystem(CableForces(cable_model([L0], K * L0, damping * L0), att, joint_tree(plant),
                                           bilateral=bilateral, fast=fast))
    cables.set_name("cables")
    # the "force" hold takes the generalised-force port: the cables use the spatial one there
    wire(builder, plant, cables, forces or ("spatial" if hold == "force" else "generalized"))
    load = M * G
    if hold == "force":
        load = 20.0
        src = builder.AddSystem(ConstantVectorSource([-load]))
        builder.Connect(src.get_output_port(), plant.get_applied_generalized_force_input_port())
    if export_strokes:
        builder.ExportInput(cables.GetInputPort("strokes"), "strokes")
    diagram = builder.Build()
    return diagram, plant, cables, load


# -- linearisation: the damped oscillator -----------------------------------------------------------

@pytest.mark.parametrize("hold", ["gravity", "force"])
def test_linearize_single_cable_gives_the_damped_pair(hold):
    diagram, plant, cables, load = slider(hold)
    ctx = diagram.CreateDefaultContext()
    z_eq = -(L0 + load / K)
    plant.SetPositions(plant.GetMyContextFromRoot(ctx), [z_eq])
    assert np.allclose(diagram.EvalTimeDerivatives(ctx).CopyToVector(), 0.0, atol=1e-12)  # equilibrium
    lin = Linearize(diagram, ctx, input_port_index=InputPortSelection.kNoInput,
                    output_port_index=OutputPortSelection.kNoOutput)
    lam = np.linalg.eigvals(lin.A())
    omega_n, omega_d = np.sqrt(K / M), np.sqrt(K / M - (C / (2 * M)) ** 2)
    # The taut cable is exactly linear, so Linearize (AutoDiffXd) is exact to rounding: 1e-10.
    assert np.allclose(np.abs(lam), omega_n, rtol=1e-10)            # 31.6228 rad/s
    assert np.allclose(np.sort(lam.imag), [-omega_d, omega_d], rtol=1e-10)  # 31.6188 rad/s
    assert np.allclose(lam.real, -C / (2 * M), rtol=1e-10)
    assert omega_n == pytest.approx(31.62, abs=5e-3) and omega_d == pytest.approx(31.619, abs=5e-4)


def test_linearize_with_stroke_input_and_taylor_off_equilibrium():
    diagram, plant, cables, _ = slider("gravity", export_strokes=True)
    ctx = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(ctx, [0.0])
    plant.SetPositions(plant.GetMyContextFromRoot(ctx), [-(L0 + M * G / K)])
    lin = Linearize(diagram, ctx, input_port_index=InputPortIndex(0), output_port_index=OutputPortSelection.kNoOutput)
    # a positive stroke lengthens the transducer: less tension, the mass drops: dz''/d delta = -k/m
    assert np.allclose(lin.B(), [[0.0], [-K / M]], rtol=1e-12)
    # Off equilibrium (taut, moving) the dynamics are affine: z'' = -k/m z - c/m z' - (k L0/m + g).
    plant.SetPositions(plant.GetMyContextFromRoot(ctx), [-1.03])
    plant.SetVelocities(plant.GetMyContextFromRoot(ctx), [0.4])
    taylor = FirstOrderTaylorApproximation(diagram, ctx, input_port_index=InputPortIndex(0),
                                           output_port_index=OutputPortSelection.kNoOutput)
    assert np.allclose(taylor.A(), [[0.0, 1.0], [-K / M, -C / M]], rtol=1e-12)
    assert np.allclose(taylor.f0(), [0.0, -(K * L0 / M + G)], rtol=1e-12)


def test_discrete_plant_rings_at_the_damped_frequency():
    """Simulation with a discrete (SAP) plant, dt = 1 ms (omega dt = 0.03): released 1 cm below the
    equilibrium, z(t) - z_eq = -0.01 exp(-c t / 2m) cos(omega_d t) (small phase shift from damping).
    Zero crossings give the damped period to 0.2 %, the envelope's decay rate c/2m = 0.5 1/s to 2 %
    (peaks sampled at 1 ms)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 1e-3)
    body = plant.AddRigidBody("mass", SpatialInertia.SolidSphereWithMass(M, 0.05))
    plant.AddJoint(PrismaticJoint("z", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0]))
    plant.Finalize()
    att = CableAttachments(np.array([0]), np.zeros((1, 3)), np.array([int(body.index())]), np.zeros((1, 3)),
                           plant.num_bodies())
    cables = builder.AddSystem(CableForces(cable_model([L0], K * L0, C * L0), att, joint_tree(plant)))
    wire(builder, plant, cables)
    diagram = builder.Build()
    sim = Simulator(diagram)
    pc = plant.GetMyContextFromRoot(sim.get_mutable_context())
    z_eq = -(L0 + M * G / K)  # Drake's default gravity is 9.81 m/s^2
    plant.SetPositions(pc, [z_eq - 0.01])
    t, z = [], []
    for k in range(1, 1001):
        sim.AdvanceTo((k + 0.5) * 1e-3)  # between updates: the state after exactly k steps
        t.append(k * 1e-3)
        z.append(plant.GetPositions(pc)[0] - z_eq)
    t, z = np.array(t), np.array(z)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    tc = t[up] - z[up] / (z[up + 1] - z[up]) * 1e-3  # linear interpolation of the crossings
    period = np.mean(np.diff(tc))
    omega_d = np.sqrt(K / M - (C / (2 * M)) ** 2)
    assert period == pytest.approx(2 * np.pi / omega_d, rel=2e-3)
    a = np.abs(z)
    peaks = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1  # extrema of z
    decay_rate = -np.polyfit(t[peaks], np.log(a[peaks]), 1)[0]
    assert decay_rate == pytest.approx(C / (2 * M), rel=0.02)  # 0.5 1/s


# -- slack, bilateral -------------------------------------------------------------------------------

def test_slack_cable_carries_exactly_zero_and_exerts_no_force():
    diagram, plant, cables, _ = slider("gravity")
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    plant.SetPositions(pc, [-0.9])   # L = 0.9 < L0
    plant.SetVelocities(pc, [-5.0])  # lengthening fast: damping alone would pull; slack wins
    cc = cables.GetMyContextFromRoot(ctx)
    assert cables.GetOutputPort("tensions").Eval(cc)[0] == 0.0
    (force,) = cables.GetOutputPort("spatial_forces").Eval(cc)
    assert np.all(force.F_Bq_W.get_coeffs() == 0.0)
    assert diagram.EvalTimeDerivatives(ctx).CopyToVector()[1] == -G  # free fall, exactly
    # taut but shortening faster than the elastic stretch: the damping cannot push
    plant.SetPositions(pc, [-1.001])
    plant.SetVelocities(pc, [10.0])
    assert cables.GetOutputPort("tensions").Eval(cc)[0] == 0.0


def test_bilateral_cable_pushes_when_compressed():
    diagram, plant, cables, _ = slider("gravity", bilateral=True)
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    plant.SetPositions(pc, [-0.99])  # compressed by 1 cm
    plant.SetVelocities(pc, [0.2])   # shortening at 0.2 m/s
    T = cables.GetOutputPort("tensions").Eval(cables.GetMyContextFromRoot(ctx))[0]
    assert T == pytest.approx(K * (0.99 - L0) + C * (-0.2), rel=1e-12)  # -10.2 N: a push
    assert diagram.EvalTimeDerivatives(ctx).CopyToVector()[1] == pytest.approx(T / M - G, rel=1e-12)


# -- a free body on three cables ---------------------------------------------------------------------

ANCHORS = np.array([[0.3 * np.cos(a), 0.3 * np.sin(a), 0.0] for a in (0.0, 2.1, 4.2)])
ARMS = np.array([[0.1 * np.cos(a), 0.1 * np.sin(a), 0.02] for a in (0.0, 2.1, 4.2)])
TRIPOD_L0 = np.array([1.02, 1.03, 1.045])


def tripod(b_s=0.0, piezo=(False, True, False), fast=True):
    """A 1 kg box (free, quaternion joint) hanging from three world anchors; cable 2 is a piezo cable."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    body = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(1.0, 0.2, 0.2, 0.05))
    plant.Finalize()
    n = len(TRIPOD_L0)
    att = CableAttachments(np.zeros(n, int), ANCHORS, np.full(n, int(body.index())), ARMS, plant.num_bodies())
    model = cable_model(TRIPOD_L0, 1e3, b_s, piezo=list(piezo))
    cables = builder.AddSystem(CableForces(model, att, joint_tree(plant), fast=fast))
    cables.set_name("cables")
    wire(builder, plant, cables)
    return builder.Build(), plant, body, cables, model


def test_energy_is_conserved_without_damping():
    """Damping off, cables going slack and taut: KE + gravity + sum 0.5 k (L - L0 - delta)^2 (taut)
    stays constant to 1e-6 of the peak kinetic energy over 1 s (RK5, accuracy 1e-11)."""
    diagram, plant, body, cables, model = tripod(b_s=0.0)
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    pc, cc = plant.GetMyContextFromRoot(ctx), cables.GetMyContextFromRoot(ctx)
    strokes = np.array([0.0, 20e-6, 0.0])  # a held stroke on the piezo cable: still conservative
    cables.GetInputPort("strokes").FixValue(cc, strokes)
    plant.SetFreeBodyPose(pc, body, RigidTransform(RollPitchYaw(0.05, -0.03, 0.1), [0.01, 0.0, -0.996]))
    plant.SetVelocities(pc, [0.3, -0.2, 0.5, 0.1, 0.05, 0.0])
    k_s, _, l_a00, c_a = cable_law.cable_parameters(model)
    k = cable_law.series_stiffness(TRIPOD_L0, k_s, l_a00, c_a)

    def energy():
        L = cables.GetOutputPort("lengths").Eval(cc)
        s = np.maximum(L - TRIPOD_L0 - strokes, 0.0)
        return plant.CalcKineticEnergy(pc), plant.CalcPotentialEnergy(pc) + np.sum(0.5 * k * s ** 2), s

    ResetIntegratorFromFlags(sim, "runge_kutta5", 1e-3)
    sim.get_mutable_integrator().set_target_accuracy(1e-11)
    sim.Initialize()
    ke0, pe0, _ = energy()
    E0, drift, ke_max = ke0 + pe0, 0.0, ke0
    taut_seen, slack_seen = np.zeros(3, bool), np.zeros(3, bool)
    for t in np.linspace(0.01, 1.0, 100):
        sim.AdvanceTo(t)
        ke, pe, s = energy()
        drift, ke_max = max(drift, abs(ke + pe - E0)), max(ke_max, ke)
        taut_seen |= s > 0.0
        slack_seen |= s == 0.0
    assert np.all(taut_seen) and np.all(slack_seen)  # every cable crosses the slack kink
    assert drift / ke_max < 1e-6, f"energy drift {drift / ke_max:.2e} of the peak kinetic energy"


def test_autodiff_jacobian_matches_central_differences():
    """d(tensions, spatial forces)/d(state) by AutoDiffXd vs central differences (h = 1e-6).
    Tolerance 1e-6 of the largest entry: FD truncation ~h^2 f''' and rounding ~eps f / h ~ 1e-9."""
    diagram, plant, body, cables, model = tripod(b_s=5.0)
    ctx = diagram.CreateDefaultContext()
    pc, cc = plant.GetMyContextFromRoot(ctx), cables.GetMyContextFromRoot(ctx)
    strokes, rates = np.array([0.0, 20e-6, 0.0]), np.array([0.0, 1e-3, 0.0])
    cables.GetInputPort("strokes").FixValue(cc, strokes)
    cables.GetInputPort("stroke_rates").FixValue(cc, rates)
    plant.SetFreeBodyPose(pc, body, RigidTransform(RollPitchYaw(0.01, -0.01, 0.02), [0.002, 0.0, -1.04]))
    plant.SetVelocities(pc, [0.3, -0.2, 0.5, 0.1, 0.05, 0.02])
    x0 = ctx.get_continuous_state_vector().CopyToVector()

    def outputs(system, system_context):
        T = system.GetOutputPort("tensions").Eval(system_context)
        F = [f.F_Bq_W.get_coeffs() for f in system.GetOutputPort("spatial_forces").Eval(system_context)]
        return np.concatenate([T, *F])

    y0 = outputs(cables, cc)
    assert np.all(y0[:2] > 0) and y0[2] == 0.0  # two taut (one of them piezo), one slack

    diagram_ad = diagram.ToAutoDiffXd()
    ctx_ad = diagram_ad.CreateDefaultContext()
    cables_ad = diagram_ad.GetSubsystemByName("cables")
    cc_ad = cables_ad.GetMyContextFromRoot(ctx_ad)
    cables_ad.GetInputPort("strokes").FixValue(cc_ad, strokes.astype(object) * AutoDiffXd(1.0))
    cables_ad.GetInputPort("stroke_rates").FixValue(cc_ad, rates.astype(object) * AutoDiffXd(1.0))
    ctx_ad.SetContinuousState(InitializeAutoDiff(x0).ravel())
    y_ad = outputs(cables_ad, cc_ad)
    assert np.allclose(ExtractValue(y_ad).ravel(), y0, rtol=1e-14, atol=1e-14)
    J_ad = ExtractGradient(y_ad)

    h = 1e-6
    J_fd = np.zeros_like(J_ad)
    for j in range(len(x0)):
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * h
            ctx.SetContinuousState(x)
            J_fd[:, j] += sign * outputs(cables, cc) / (2 * h)
    assert np.abs(J_ad).max() > 1e3  # stiff cables: the Jacobian is not trivially small
    err = np.abs(J_ad - J_fd).max() / np.abs(J_ad).max()
    assert err < 1e-6, f"AutoDiff vs central differences: {err:.1e} of the largest entry"
    assert np.all(J_ad[2] == 0.0)  # the slack cable: exactly no sensitivity (branch-free where)


# -- many bodies: fast vs generic, aggregation vs virtual work ---------------------------------------

def random_cables(seed=1, n_bodies=4, n_cables=12):
    rng = np.random.default_rng(seed)
    plant = MultibodyPlant(0.0)
    for i in range(n_bodies):
        plant.AddRigidBody(f"b{i}", SpatialInertia.SolidSphereWithMass(1.0, 0.05))
    plant.Finalize()
    pc = plant.CreateDefaultContext()
    q = plant.GetPositions(pc)
    for i in range(n_bodies):
        quat = rng.normal(size=4)
        q[7 * i:7 * i + 4] = quat / np.linalg.norm(quat)
        q[7 * i + 4:7 * i + 7] = rng.uniform(-0.5, 0.5, 3)
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, rng.normal(size=plant.num_velocities()))
    bodies = np.arange(1, n_bodies + 1)
    body_a = rng.choice(bodies, n_cables)
    body_a[:3] = 0  # three ground anchors
    body_b = np.array([rng.choice(bodies[bodies != a]) for a in body_a])
    p_a, p_b = rng.uniform(-0.1, 0.1, (n_cables, 3)), rng.uniform(-0.1, 0.1, (n_cables, 3))
    att = CableAttachments(body_a, p_a, body_b, p_b, plant.num_bodies())
    X = plant.get_body_poses_output_port().Eval(pc)
    L = np.array([np.linalg.norm(X[b].multiply(pb) - X[a].multiply(pa)) for a, pa, b, pb in zip(body_a, p_a, body_b, p_b)])
    rest = L * rng.uniform(0.98, 1.02, n_cables)  # about half slack
    piezo = list(rng.random(n_cables) < 0.5)
    model = cable_model(rest, 179e3, 17.0, piezo=piezo)
    strokes = np.where(piezo, rng.uniform(-6e-5, 6e-5, n_cables), 0.0)
    rates = np.where(piezo, rng.uniform(-1e-2, 1e-2, n_cables), 0.0)
    return plant, pc, model, att, strokes, rates


def end_to_end_lengths(plant, pc, att):
    """Cable lengths from RigidTransform.multiply (independent of the system's own kinematics)."""
    X = plant.get_body_poses_output_port().Eval(pc)
    return np.array([np.linalg.norm(X[b].multiply(pb) - X[a].multiply(pa))
                     for a, pa, b, pb in zip(att.body_a, att.p_a, att.body_b, att.p_b)])


def evaluate(system, plant, pc, strokes, rates):
    ctx = system.CreateDefaultContext()
    system.GetInputPort("plant_state").FixValue(ctx, plant.GetPositionsAndVelocities(pc))
    system.GetInputPort("strokes").FixValue(ctx, strokes)
    system.GetInputPort("stroke_rates").FixValue(ctx, rates)
    out = {nm: system.GetOutputPort(nm).Eval(ctx).copy()
           for nm in ("tensions", "lengths", "length_rates", "generalized_forces")}
    forces = system.GetOutputPort("spatial_forces").Eval(ctx)
    out["body_index"] = [int(f.body_index) for f in forces]
    out["F"] = np.array([f.F_Bq_W.get_coeffs() for f in forces])
    out["forces"] = forces
    return out


@pytest.mark.parametrize("bilateral", [False, True])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fast_paths_agree_with_generic_path(seed, bilateral):
    plant, pc, model, att, strokes, rates = random_cables(seed)
    ref = evaluate(CableForces(model, att, joint_tree(plant), bilateral=bilateral, fast=False), plant, pc, strokes, rates)
    T = ref["tensions"]
    # both regimes present: taut and slack (tension-only) or pulling and pushing (bilateral)
    assert np.sum(T > 0.0) >= 2 and np.sum(T < 0.0 if bilateral else T == 0.0) >= 2
    for kernel in FAST_KERNELS:
        got = evaluate(CableForces(model, att, joint_tree(plant), bilateral=bilateral, fast=kernel), plant, pc, strokes, rates)
        assert got["body_index"] == ref["body_index"]
        for key in ("tensions", "lengths", "length_rates", "F", "generalized_forces"):
            scale = np.abs(ref[key]).max()
            assert np.abs(got[key] - ref[key]).max() <= 1e-12 * scale, (kernel, key)


@pytest.mark.parametrize("fast", [*FAST_KERNELS, False])
def test_lengths_and_rates_match_independent_kinematics(fast):
    """Lengths vs RigidTransform.multiply (1e-14 relative: rounding); rates vs central differences of
    those lengths along the velocity, q(t) = q + t N(q) v (h = 1e-6: truncation ~1e-10 relative)."""
    plant, pc, model, att, strokes, rates = random_cables(seed=5)
    out = evaluate(CableForces(model, att, joint_tree(plant), fast=fast), plant, pc, strokes, rates)
    assert np.allclose(out["lengths"], end_to_end_lengths(plant, pc, att), rtol=1e-14, atol=0)
    q0, qdot = plant.GetPositions(pc), plant.MapVelocityToQDot(pc, plant.GetVelocities(pc))
    h, L = 1e-6, []
    for sign in (1.0, -1.0):
        plant.SetPositions(pc, q0 + sign * h * qdot)
        L.append(end_to_end_lengths(plant, pc, att))
    plant.SetPositions(pc, q0)
    fd = (L[0] - L[1]) / (2 * h)
    assert np.allclose(out["length_rates"], fd, rtol=0, atol=1e-8 * np.abs(fd).max())
    # and the tensions are the law's at those lengths and rates
    k_s, b_s, l_a00, c_a = cable_law.cable_parameters(model)
    T = cable_law.tension(out["lengths"], out["length_rates"], np.array([c.rest_length for c in model.cables]),
                          strokes, rates, k_s, b_s, l_a00, c_a)
    assert np.array_equal(out["tensions"], T)


def test_one_aggregated_force_per_carried_body_matches_virtual_work():
    """The generalised force of the output spatial forces equals -J^T T, where J = dL/dv is read off
    the length-rate output with unit velocity vectors (power balance: T dL/dt = -tau . v)."""
    plant, pc, model, att, strokes, rates = random_cables(seed=4)
    system = CableForces(model, att, joint_tree(plant), bilateral=True)  # every cable loaded: a stronger check
    out = evaluate(system, plant, pc, np.zeros(12), np.zeros(12))
    assert out["body_index"] == [1, 2, 3, 4]  # world excluded, one entry per body
    assert all(isinstance(f.body_index, BodyIndex) for f in out["forces"])
    mbf = MultibodyForces(plant)
    for f in out["forces"]:
        assert np.all(f.p_BoBq_B == 0.0)
        plant.get_body(f.body_index).AddInForceInWorld(pc, f.F_Bq_W, mbf)
    tau = plant.CalcGeneralizedForces(pc, mbf)
    # the generalised-force output is Drake's own projection of those spatial forces (rounding: 1e-13)
    assert np.allclose(out["generalized_forces"], tau, rtol=0, atol=1e-13 * np.abs(tau).max())
    v0 = plant.GetVelocities(pc)
    J = np.zeros((12, plant.num_velocities()))
    for j in range(plant.num_velocities()):
        plant.SetVelocities(pc, np.eye(plant.num_velocities())[j])
        J[:, j] = evaluate(system, plant, pc, np.zeros(12), np.zeros(12))["length_rates"]
    plant.SetVelocities(pc, v0)
    assert np.allclose(tau, -J.T @ out["tensions"], rtol=0, atol=1e-9 * np.abs(tau).max())


@pytest.mark.parametrize("fast", [*FAST_KERNELS, False])
def test_coincident_ends_give_no_force_not_nan(fast):
    # The plant's default context puts every free body at the origin: cable ends may coincide.
    diagram, plant, cables, _ = slider("gravity", fast=fast)
    ctx = diagram.CreateDefaultContext()  # z = 0: the mass sits on the anchor
    cc = cables.GetMyContextFromRoot(ctx)
    assert cables.GetOutputPort("lengths").Eval(cc)[0] == 0.0
    assert cables.GetOutputPort("length_rates").Eval(cc)[0] == 0.0
    assert cables.GetOutputPort("tensions").Eval(cc)[0] == 0.0
    assert np.all(cables.GetOutputPort("spatial_forces").Eval(cc)[0].F_Bq_W.get_coeffs() == 0.0)


def test_rest_length_input_overrides_the_model_and_defaults_fall_back():
    diagram, plant, cables, _ = slider("gravity")
    ctx = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyContextFromRoot(ctx), [-1.02])
    cc = cables.GetMyContextFromRoot(ctx)
    assert cables.GetOutputPort("tensions").Eval(cc)[0] == pytest.approx(K * 0.02, rel=1e-12)
    cables.GetInputPort("rest_lengths").FixValue(cc, [1.01])  # k_s / L0 changes with L0 too (eq. 9.28)
    assert cables.GetOutputPort("tensions").Eval(cc)[0] == pytest.approx(K * L0 / 1.01 * 0.01, rel=1e-12)
    assert cables.GetOutputPort("lengths").Eval(cc)[0] == pytest.approx(1.02, rel=1e-15)


def test_scalar_types_and_ports():
    diagram, plant, cables, _ = slider("gravity")
    assert isinstance(cables.evaluator, CableEvaluator_[float])
    ad = cables.ToAutoDiffXd()
    assert isinstance(ad.GetSubsystemByName("evaluator"), CableEvaluator_[AutoDiffXd])
    for system in (cables, ad):
        assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == \
            ["plant_state", "rest_lengths", "strokes", "stroke_rates", "intact"]
        assert [system.get_output_port(i).get_name() for i in range(system.num_output_ports())] == \
            ["generalized_forces", "tensions", "lengths", "length_rates", "spatial_forces"]


# -- bad input ---------------------------------------------------------------------------------------

def test_bad_attachments_raise_clear_errors():
    z1, p1 = np.zeros(1, int), np.zeros((1, 3))
    with pytest.raises(ValueError, match=r"p_a must have shape \(1, 3\)"):
        CableAttachments(z1, np.zeros((1, 2)), z1, p1, 2)
    with pytest.raises(ValueError, match="body_b has 2 entries but body_a has 1"):
        CableAttachments(z1, p1, np.zeros(2, int), np.zeros((2, 3)), 2)
    with pytest.raises(ValueError, match="cable 1 end b on body 5, outside 0..1"):
        CableAttachments(z1, p1, np.array([5]), p1, 2)
    with pytest.raises(ValueError, match="integer body indices"):
        CableAttachments(z1, p1, np.array([0.5]), p1, 2)
    with pytest.raises(ValueError, match="1-D array"):
        CableAttachments(np.zeros((1, 1), int), p1, z1, p1, 2)
    with pytest.raises(ValueError, match="num_bodies must be a positive int"):
        CableAttachments(z1, p1, z1, p1, 0)
    with pytest.raises(ValueError, match="p_b must be finite"):
        CableAttachments(z1, p1, z1, np.full((1, 3), np.nan), 2)
    with pytest.raises(ValueError, match="no cables"):
        CableAttachments(np.zeros(0, int), np.zeros((0, 3)), np.zeros(0, int), np.zeros((0, 3)), 2)


def welded_tree(kind="prismatic"):
    """Body 1 on a vertical slide from the world origin (state [z, dz/dt]): a tree for systems alone."""
    X = np.hstack([np.eye(3), np.zeros((3, 1))])
    nq = 1 if kind == "prismatic" else 0
    return JointTree(kind=[JOINT_KINDS.index(kind)], parent=[0], child=[1], q_start=[0], v_start=[0], X_PF=[X],
                     X_MC=[X], axis=[[0.0, 0.0, 1.0]], num_bodies=2, num_positions=nq, num_velocities=nq)


def test_mismatched_counts_and_options_raise():
    att = CableAttachments(np.array([0, 0]), np.zeros((2, 3)), np.array([1, 1]), np.ones((2, 3)), 2)
    with pytest.raises(ValueError, match="has 1 cables but the attachments describe 2"):
        CableForces(cable_model([1.0], K, C), att, welded_tree())
    with pytest.raises(ValueError, match="fast must be"):
        CableForces(cable_model([1.0, 1.0], K, C), att, welded_tree(), fast="gpu")
    with pytest.raises(ValueError, match="tree must be a JointTree"):
        CableForces(cable_model([1.0, 1.0], K, C), att, None)
    att3 = CableAttachments(np.array([0, 0]), np.zeros((2, 3)), np.array([1, 1]), np.ones((2, 3)), 3)
    with pytest.raises(ValueError, match="attachments count 3 bodies, the tree 2"):
        CableForces(cable_model([1.0, 1.0], K, C), att3, welded_tree())
    with pytest.raises(ValueError, match="the plant has no velocities"):
        CableForces(cable_model([1.0, 1.0], K, C), att, welded_tree("weld"))


def test_joint_tree_names_what_it_cannot_read():
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("disk", SpatialInertia.SolidSphereWithMass(1.0, 0.05))
    plant.AddJoint(PlanarJoint("slide_and_turn", plant.world_frame(), body.body_frame(), np.zeros(3)))
    with pytest.raises(ValueError, match="must be finalised"):
        joint_tree(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match="joint 'slide_and_turn' is a 'planar' joint"):
        joint_tree(plant)
    X = np.hstack([np.eye(3), np.zeros((3, 1))])
    with pytest.raises(ValueError, match="parent body 2 is not placed by an earlier joint"):
        JointTree(kind=[0, 0], parent=[2, 0], child=[1, 2], q_start=[0, 0], v_start=[0, 0], X_PF=[X, X],
                  X_MC=[X, X], axis=np.zeros((2, 3)), num_bodies=3, num_positions=0, num_velocities=0)
    with pytest.raises(ValueError, match="q coordinates 0..6 lie outside 0..5"):
        JointTree(kind=[JOINT_KINDS.index("quaternion_floating")], parent=[0], child=[1], q_start=[0], v_start=[0],
                  X_PF=[X], X_MC=[X], axis=[np.zeros(3)], num_bodies=2, num_positions=6, num_velocities=6)
    with pytest.raises(ValueError, match=r"bodies \[2\] are placed by no joint"):
        welded = welded_tree("weld")
        JointTree(**{k: getattr(welded, k) for k in ("kind", "parent", "child", "q_start", "v_start", "X_PF",
                                                      "X_MC", "axis")}, num_bodies=3, num_positions=0,
                  num_velocities=0)


def test_missing_rest_lengths_need_the_input():
    att = CableAttachments(np.array([0, 0]), np.zeros((2, 3)), np.array([1, 1]), np.ones((2, 3)), 2)
    for fast in FAST_KERNELS:
        system = CableForces(cable_model([1.0, None], K, C), att, welded_tree(), fast=fast)
        ctx = system.CreateDefaultContext()
        system.GetInputPort("plant_state").FixValue(ctx, np.zeros(2))
        with pytest.raises(ValueError, match="'rest_lengths' input is not connected.*cable\\(s\\) C2"):
            system.GetOutputPort("tensions").Eval(ctx)
        system.GetInputPort("rest_lengths").FixValue(ctx, [1.0, 1.5])
        assert np.allclose(system.GetOutputPort("lengths").Eval(ctx), np.sqrt(3.0))
        system.GetInputPort("rest_lengths").FixValue(ctx, [1.0, -1.5])
        with pytest.raises(ValueError, match="rest length -1.5 m of cable C2 must exceed 0.0 m"):
            system.GetOutputPort("tensions").Eval(ctx)


def test_commanded_rest_length_must_leave_a_passive_segment():
    att = CableAttachments(np.array([0]), np.zeros((1, 3)), np.array([1]), np.ones((1, 3)), 2)
    system = CableForces(cable_model([0.5], K, C, piezo=[True]), att, welded_tree())
    ad = system.ToAutoDiffXd()
    for s in (system, ad):
        ctx = s.CreateDefaultContext()
        s.GetInputPort("plant_state").FixValue(ctx, np.zeros(2) * (1.0 if s is system else AutoDiffXd(1.0)))
        s.GetInputPort("rest_lengths").FixValue(ctx, np.array([0.05]) * (1.0 if s is system else AutoDiffXd(1.0)))
        with pytest.raises(ValueError, match="cable C1 must exceed 0.061 m"):
            s.GetOutputPort("tensions").Eval(ctx)


@pytest.mark.parametrize("bilateral", [False, True])
@pytest.mark.parametrize("fast", FAST_KERNELS)
def test_fast_kernel_tensions_are_the_cable_law_bit_for_bit(fast, bilateral):
    """The numba loop transcribes cable_law.tension: at the lengths and rates it reports, its tensions
    are the law's exactly (same operations in the same order), in every regime present (taut, slack or
    pushing; spool and piezo cables; held strokes and stroke rates)."""
    plant, pc, model, att, strokes, rates = random_cables(seed=6)
    out = evaluate(CableForces(model, att, joint_tree(plant), bilateral=bilateral, fast=fast), plant, pc, strokes, rates)
    k_s, b_s, l_a00, c_a = cable_law.cable_parameters(model)
    L0 = np.array([c.rest_length for c in model.cables])
    T = cable_law.tension(out["lengths"], out["length_rates"], L0, strokes, rates, k_s, b_s, l_a00, c_a,
                          bilateral=bilateral)
    assert np.sum(T > 0) >= 2 and np.sum(T < 0 if bilateral else T == 0) >= 2
    assert np.any(l_a00 > 0) and np.any(l_a00 == 0)
    assert np.array_equal(out["tensions"], T)


def test_contexts_keep_their_own_commands_and_results():
    """The compiled path keeps its buffers per context: two contexts with different strokes, evaluated
    in turn, each give the law's tension for their own stroke, and a context's result survives the
    other's evaluation; re-fixing an input in one context refreshes that context only."""
    diagram, plant, cables, _ = slider("gravity", fast="numba" if "numba" in FAST_KERNELS else True)
    contexts = [diagram.CreateDefaultContext() for _ in range(2)]
    for ctx, stroke in zip(contexts, (0.0, 5e-3)):
        plant.SetPositions(plant.GetMyContextFromRoot(ctx), [-1.02])
        cables.GetInputPort("strokes").FixValue(cables.GetMyContextFromRoot(ctx), [stroke])
    tension = lambda ctx: cables.GetOutputPort("tensions").Eval(cables.GetMyContextFromRoot(ctx))[0]  # noqa: E731
    for _ in range(2):
        assert tension(contexts[0]) == pytest.approx(K * 0.02, rel=1e-12)
        assert tension(contexts[1]) == pytest.approx(K * 0.015, rel=1e-12)
    cables.GetInputPort("strokes").FixValue(cables.GetMyContextFromRoot(contexts[1]), [1e-2])
    assert tension(contexts[1]) == pytest.approx(K * 0.01, rel=1e-12)
    assert tension(contexts[0]) == pytest.approx(K * 0.02, rel=1e-12)
    cloned = contexts[1].Clone()  # a cloned context carries its own copy of the buffers
    assert tension(cloned) == pytest.approx(K * 0.01, rel=1e-12)
    plant.SetPositions(plant.GetMyContextFromRoot(cloned), [-1.03])
    assert tension(cloned) == pytest.approx(K * 0.02, rel=1e-12)
    assert tension(contexts[1]) == pytest.approx(K * 0.01, rel=1e-12)
