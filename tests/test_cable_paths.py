"""The cable system in generalised coordinates on every catalog structure: the compiled path, the
generic numpy path and its AutoDiffXd instantiation give the same numbers, and all of them match
Drake's own kinematics and Drake's own projection of spatial forces onto generalised forces."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from tensdrake import catalog
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.plant import add_cables, add_generalized_forces, add_model, build_plant
from tensdrake.diagrams.scenario import Scenario
from tensdrake.diagrams.simulation import simulate
from tensdrake.diagrams.station import build_station
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError
from tensdrake.systems.cables import FAST_KERNELS, OUTPUTS, CableForces, joint_tree
from tensdrake.tree_kernels import tree_motion

# every kind of catalog entry: revolute (planar), ball/ball_on_line/ball_on_plane (S3), ball trees
# with and without a loop (towers), free + universal + weld (manipulators), generated sizes
STRUCTURES = ("planar", "s3-simplex", "tower", "tower-plate", "manipulator", "tower-3", "manipulator-3")


def setup(name: str, bilateral: bool, seed: int = 0):
    """(diagram, plant, plant context, model, strokes, rates): the model's plant at a random state near
    its configuration; rest lengths alternate 1 % short (taut) and 1 % long (slack); random held strokes
    and stroke rates on the piezo cables."""
    rng = np.random.default_rng(seed)
    model = catalog.load(name)
    kin = Kinematics(model)
    L = kin.cable_lengths(kin.q0)
    model = model.with_rest_lengths(L * np.where(np.arange(len(L)) % 2 == 0, 0.99, 1.01))
    builder = DiagramBuilder()
    mp = build_plant(builder, model, 0.0, visuals=False)
    diagram = builder.Build()  # the diagram owns the plant: contexts outlive nothing they refer to
    plant = mp.plant
    pc = plant.GetMyContextFromRoot(diagram.CreateDefaultContext())
    plant.SetPositions(pc, plant.GetPositions(pc) + 0.02 * rng.standard_normal(plant.num_positions()))
    plant.SetVelocities(pc, 0.5 * rng.standard_normal(plant.num_velocities()))
    piezo = np.array([c.piezo is not None for c in model.cables])
    strokes = np.where(piezo, rng.uniform(-6e-5, 6e-5, len(L)), 0.0)
    rates = np.where(piezo, rng.uniform(-1e-2, 1e-2, len(L)), 0.0)
    return diagram, plant, pc, mp, model, strokes, rates


def outputs(system, x, strokes, rates):
    ctx = system.CreateDefaultContext()
    system.GetInputPort("plant_state").FixValue(ctx, x)
    system.GetInputPort("strokes").FixValue(ctx, strokes)
    system.GetInputPort("stroke_rates").FixValue(ctx, rates)
    out = {name: np.array(system.GetOutputPort(name).Eval(ctx)) for name in OUTPUTS}
    out["spatial"] = system.GetOutputPort("spatial_forces").Eval(ctx)
    out["F"] = np.array([f.F_Bq_W.get_coeffs() for f in out["spatial"]])
    return out


@pytest.mark.parametrize("bilateral", [False, True])
@pytest.mark.parametrize("name", STRUCTURES)
def test_compiled_generic_and_autodiff_paths_agree(name, bilateral):
    """1e-12 of each output's largest entry: the paths differ only in the order of floating-point
    operations (observed ~1e-15)."""
    diagram, plant, pc, mp, model, strokes, rates = setup(name, bilateral)
    tree = joint_tree(plant)
    x = plant.GetPositionsAndVelocities(pc)
    ref = outputs(CableForces(model, mp.attachments, tree, bilateral=bilateral, fast=False), x, strokes, rates)
    T = ref["tensions"]
    assert np.sum(T > 0) >= 1 and np.sum(T < 0 if bilateral else T == 0) >= 1  # both regimes present
    ad = CableForces(model, mp.attachments, tree, bilateral=bilateral, fast=False).ToAutoDiffXd()
    got_ad = outputs(ad, x * AutoDiffXd(1.0), strokes * AutoDiffXd(1.0), rates * AutoDiffXd(1.0))
    candidates = [(k, outputs(CableForces(model, mp.attachments, tree, bilateral=bilateral, fast=k), x,
                              strokes, rates)) for k in FAST_KERNELS]
    candidates.append(("autodiff", {k: ExtractValue(v).ravel() if k != "spatial" else v for k, v in got_ad.items()
                                    if k != "F"} | {"F": np.array([ExtractValue(f.F_Bq_W.get_coeffs()).ravel()
                                                                   for f in got_ad["spatial"]])}))
    for label, got in candidates:
        for key in (*OUTPUTS, "F"):
            scale = max(np.abs(ref[key]).max(), 1e-300)
            assert np.abs(got[key] - ref[key]).max() <= 1e-12 * scale, (label, key)


@pytest.mark.parametrize("name", STRUCTURES)
def test_kinematics_and_generalised_forces_match_drake(name):
    """The tree's poses and velocities vs the plant's (1e-13 abs: m and m/s of order 1), and the
    generalised-force output vs MultibodyPlant.CalcGeneralizedForces of the spatial-force output
    (1e-12 of the largest: rounding in two orders of summation)."""
    diagram, plant, pc, mp, model, strokes, rates = setup(name, bilateral=False, seed=1)
    tree = joint_tree(plant)
    x = plant.GetPositionsAndVelocities(pc)
    R, p, w, v, _, _ = tree_motion(tree, x)
    X = plant.get_body_poses_output_port().Eval(pc)
    V = plant.get_body_spatial_velocities_output_port().Eval(pc)
    for b in range(plant.num_bodies()):
        assert np.allclose(R[b], X[b].rotation().matrix(), rtol=0, atol=1e-13)
        assert np.allclose(p[b], X[b].translation(), rtol=0, atol=1e-13)
        assert np.allclose(w[b], V[b].rotational(), rtol=0, atol=1e-13)
        assert np.allclose(v[b], V[b].translational(), rtol=0, atol=1e-13)
    for fast in (*FAST_KERNELS, False):
        out = outputs(CableForces(model, mp.attachments, tree, fast=fast), x, strokes, rates)
        mbf = MultibodyForces(plant)
        for f in out["spatial"]:
            plant.get_body(f.body_index).AddInForceInWorld(pc, f.F_Bq_W, mbf)
        tau = plant.CalcGeneralizedForces(pc, mbf)
        assert np.abs(tau).max() > 0
        assert np.allclose(out["generalized_forces"], tau, rtol=0, atol=1e-12 * np.abs(tau).max()), fast


def test_autodiff_derivatives_match_central_differences_of_the_compiled_path():
    """d(packed outputs)/d(state) on the manipulator, AutoDiffXd (generic path) vs central differences
    of the compiled path (h = 1e-7: truncation ~h^2, rounding ~eps/h; 1e-6 of the largest entry)."""
    diagram, plant, pc, mp, model, strokes, rates = setup("manipulator", bilateral=True, seed=2)
    tree = joint_tree(plant)
    x0 = plant.GetPositionsAndVelocities(pc)
    fast = CableForces(model, mp.attachments, tree, bilateral=True)
    ad = CableForces(model, mp.attachments, tree, bilateral=True, fast=False).ToAutoDiffXd()
    got = outputs(ad, InitializeAutoDiff(x0).ravel(), strokes * AutoDiffXd(1.0), rates * AutoDiffXd(1.0))
    J_ad = np.vstack([ExtractGradient(got[k]) for k in OUTPUTS])
    h = 1e-7
    J_fd = np.zeros_like(J_ad)
    for j in range(len(x0)):
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * h
            out = outputs(fast, x, strokes, rates)
            J_fd[:, j] += sign * np.concatenate([out[k] for k in OUTPUTS]) / (2 * h)
    assert np.abs(J_ad).max() > 1e3
    err = np.abs(J_ad - J_fd).max() / np.abs(J_ad).max()
    assert err < 1e-6, f"AutoDiff vs central differences: {err:.1e} of the largest entry"


def test_generalised_forces_from_several_sources_add_up_in_any_order():
    """add_generalized_forces sums a source connected before the cables and one after with the cables'
    own generalised forces (C++ Adders), exactly; an exported port is refused by name."""
    model = catalog.load("manipulator")
    kin = Kinematics(model)
    rest = 0.99 * kin.cable_lengths(kin.q0)
    builder = DiagramBuilder()
    mp = build_plant(builder, model, 0.0, visuals=False)
    nv = mp.plant.num_velocities()
    before, after = np.arange(nv, dtype=float), -0.5 * np.ones(nv)
    add_generalized_forces(builder, mp.plant, builder.AddSystem(ConstantVectorSource(before)).get_output_port())
    cables = add_cables(builder, mp, rest_lengths=rest)
    add_generalized_forces(builder, mp.plant, builder.AddSystem(ConstantVectorSource(after)).get_output_port())
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    applied = mp.plant.get_applied_generalized_force_input_port().Eval(mp.plant.GetMyContextFromRoot(ctx))
    own = cables.GetOutputPort("generalized_forces").Eval(cables.GetMyContextFromRoot(ctx))
    assert np.abs(own).max() > 1.0
    assert np.allclose(applied, before + own + after, rtol=0, atol=1e-12)
    b2 = DiagramBuilder()
    mp2 = build_plant(b2, model, 0.0, visuals=False)
    b2.ExportInput(mp2.plant.get_applied_generalized_force_input_port(), "tau")
    with pytest.raises(ModelError, match="exported from the diagram"):
        add_cables(b2, mp2, rest_lengths=rest)


def test_live_output_ports_change_no_number_of_a_run():
    """add_model gives a discrete plant live output ports (cheaper steps); the state and tension logs
    of a run are bit-identical to those with Drake's sampled ports."""
    model = catalog.load("manipulator")
    kin = Kinematics(model)
    rest = 0.999 * kin.cable_lengths(kin.q0)
    q0 = kin.q0 + 1e-3 * np.random.default_rng(3).standard_normal(model.dof)
    logs = []
    for sampled in (True, False):
        builder = DiagramBuilder()
        if sampled:
            mp = build_plant(builder, model, 1e-4, visuals=False)
            cables = add_cables(builder, mp, bilateral=True, rest_lengths=rest)
        else:
            md = add_model(builder, model, 1e-4, bilateral=True, rest_lengths=rest)
            mp, cables = md.model_plant, md.cables
        assert mp.plant.has_sampled_output_ports() is sampled
        state = LogVectorOutput(mp.plant.get_state_output_port(), builder, 1e-3)
        tension = LogVectorOutput(cables.GetOutputPort("tensions"), builder, 1e-3)
        sim = Simulator(builder.Build())
        mp.set_positions(mp.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), q0)
        sim.AdvanceTo(0.02)
        logs.append([log.FindLog(sim.get_context()).data() for log in (state, tension)])
    assert logs[0][0].shape[1] == 21 and np.abs(logs[0][1]).max() > 1.0
    for a, b in zip(*logs):
        assert np.array_equal(a, b)


def test_passive_simulate_matches_the_station_with_sampled_ports():
    """simulate() runs the passive station with live output ports (the cheaper step, benchmarks/); its logs
    equal, bit for bit, those of the same station with Drake's sampled ports."""
    model = catalog.load("manipulator")
    kin = Kinematics(model)
    rest = [float(x) for x in 0.999 * kin.cable_lengths(kin.q0)]
    q0 = kin.q0 + 1e-3 * np.random.default_rng(4).standard_normal(model.dof)
    res = simulate(model, 0.01, time_step=1e-4, bilateral=True, rest_lengths=rest, initial_q=q0, progress=False)
    sampled = Scenario(structure="manipulator", bilateral=True, duration=0.01, controller="none",
                       plant=MultibodyPlantConfig(time_step=1e-4, use_sampled_output_ports=True),
                       rest_lengths=rest, initial_q=[float(x) for x in q0])
    ref = run(build_station(sampled, model=model), progress=False)
    assert res.steps == 100 and np.abs(res.tensions).max() > 1.0
    assert np.array_equal(res.q, ref.series["q"]) and np.array_equal(res.tensions, ref.series["tensions"])
