"""The prestress design study (tensdrake.prestress) and the manipulator-prestressed it produced."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydrake.solvers import MathematicalProgram

from tensdrake import catalog, milp, prestress as ps, statics
from tensdrake.cli import main
from tensdrake.diagrams.inverse_dynamics import InverseDynamics
from tensdrake.diagrams.simulation import simulate
from tensdrake.diagrams.trajectory_loads import check_times, motion_loads, reference_motion
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError
from tensdrake.trajectory import JointMotion

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


@pytest.fixture(scope="module")
def thesis():
    return catalog.load("manipulator")


@pytest.fixture(scope="module")
def design():
    return catalog.load("manipulator-prestressed")


@pytest.fixture(scope="module")
def design_motion(design):
    return reference_motion(design)


# --------------------------------------------------------------------------------------------------
# Candidates, poses, loads
# --------------------------------------------------------------------------------------------------

def test_candidates_are_every_pair_that_can_carry_a_cable(thesis):
    """66 node pairs - 6 struts - 18 cables - 6 pairs on one platform (3 + 3) = 36; the excluded platform
    pairs really have constant length (zero Jacobian row), every candidate does not."""
    cands = ps.candidate_cables(thesis)
    assert len(cands) == 36 and len(set(map(frozenset, cands))) == 36
    taken = {frozenset(s.nodes) for s in thesis.struts} | {frozenset(c.nodes) for c in thesis.cables}
    assert not taken & set(map(frozenset, cands))
    rigid = [(a, b) for p in thesis.platforms for a, b in zip(p.attachments, p.attachments[1:] + p.attachments[:1])]
    J = Kinematics(ps.with_added_cables(thesis, cands + rigid)).cable_jacobian(Kinematics(thesis).q0)
    norms = np.linalg.norm(J[18:], axis=1)
    assert np.all(norms[:36] > 1e-3) and np.all(norms[36:] < 1e-12)


def test_added_cables_copy_the_spool_cables(thesis):
    m = ps.with_added_cables(thesis, [("G1", "H3")])
    a, spool = m.cables[-1], thesis.cables[0]
    assert (a.name, a.nodes, a.actuation, a.group) == ("A1", ("G1", "H3"), "spool", ps.ADDED_GROUP)
    assert (a.specific_stiffness, a.specific_damping) == (spool.specific_stiffness, spool.specific_damping)
    assert ps.original_cables(m).cables == tuple(thesis.cables)
    with pytest.raises(ModelError, match="unknown node 'X9'"):
        ps.with_added_cables(thesis, [("G1", "X9")])


def test_model_at_pose_moves_bodies_rigidly(thesis):
    """The moved model's own configuration is the pose asked for, its strut lengths and platform
    attachments are unchanged, and Drake builds the same coordinates."""
    pose = ps.StagePose.from_vector(catalog.PRESTRESSED_POSE)
    q = pose.q(thesis)
    moved = ps.model_at_pose(thesis, q)
    kin = Kinematics(moved)
    np.testing.assert_allclose(kin.q0, q, atol=1e-12)
    np.testing.assert_allclose(kin.node_positions(kin.q0), Kinematics(thesis).node_positions(q), atol=1e-12)
    for s0, s1 in zip(thesis.struts, moved.struts):
        assert math.isclose(thesis.strut_length(s0), moved.strut_length(s1), rel_tol=1e-12)
    inv = InverseDynamics(moved)
    drake_q = inv.model_plant.q_from_plant(inv.plant.GetPositions(inv.plant.CreateDefaultContext()))
    np.testing.assert_allclose(drake_q, q, atol=1e-9)


def test_loads_at_rest_are_gravity(design, design_motion):
    """Before the motion starts, inverse dynamics on the Drake plant gives exactly the numpy generalised
    gravity force of statics (an independent formulation): 1e-9 relative, round-off of both."""
    loads = motion_loads(design, [0.0, 0.2], motion=design_motion)
    Q = statics.generalised_load(design)
    for f in loads.load:
        np.testing.assert_allclose(f, Q, rtol=0, atol=1e-9 * np.linalg.norm(Q))


def test_motion_loads_validate():
    with pytest.raises(ModelError, match="shapes"):
        ps.MotionLoads([0.0, 1.0], np.zeros((1, 18)), np.zeros((1, 18)))
    with pytest.raises(ModelError, match="finite"):
        ps.MotionLoads([0.0], np.zeros((1, 18)), np.full((1, 18), np.nan))


# --------------------------------------------------------------------------------------------------
# Why the thesis's home needs more than cables
# --------------------------------------------------------------------------------------------------

def test_thesis_home_collapses_into_itself(thesis):
    """At the thesis's home some motion shortens every one of the 54 possible cables (the 18 strictly):
    no self-stress tensions them and gravity works on the motion, so no set of added cables holds home
    tension-only. Checked independently: inverse statics with all 36 candidates added is infeasible even
    at t_min = 0."""
    everything = ps.with_added_cables(thesis, ps.candidate_cables(thesis))
    kin = Kinematics(everything)
    dq = ps.collapse_motion(kin, required=range(18))
    assert dq is not None
    rates = kin.cable_jacobian(kin.q0) @ dq
    assert np.all(rates <= 1e-12) and np.all(rates[:18] < -1e-3)
    assert statics.generalised_load(kin) @ dq > 0            # gravity does positive work on it
    assert ps.prestress_margin(kin, required=range(18)) <= 1e-9
    assert not statics.inverse_statics(kin, t_min=0.0).feasible


def test_design_home_has_no_collapse(design):
    kin = Kinematics(design)
    assert ps.collapse_motion(kin) is None
    assert ps.prestress_margin(kin) > 0.01


# --------------------------------------------------------------------------------------------------
# The MILP against brute force, and its solvers against each other
# --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_instance(thesis):
    """The earlier design's home pose (for the cable-length command), two instants (rest and the
    acceleration step at t0, where three cables do: its peak needed five), eight candidates: one symmetric
    orbit that works and five others."""
    moved = ps.model_at_pose(thesis, ps.StagePose.from_vector(catalog.LENGTH_COMMAND_POSE).q(thesis))
    motion = reference_motion(moved, motion="lengths")
    loads = motion_loads(moved, [0.0, motion.trajectory.t0 + 1e-9], motion=motion)
    orbit = [("G4", "H5"), ("H4", "G6"), ("G5", "H6")]
    cands = orbit + [c for c in ps.candidate_cables(moved) if c not in orbit][:5]
    return moved, loads, cands, ps.brute_force_selection(moved, loads, cands, 10.0)


@pytest.mark.parametrize("solver", ["highs", "bnb"])
def test_milp_matches_brute_force(small_instance, solver):
    """Every subset of the candidates checked by LPs, smallest first: the MILP's count is the least
    feasible size, its cables are one of the smallest feasible sets, and among those the shortest
    (to the solver's gap: 1 cm for Drake's branch and bound)."""
    moved, loads, cands, best = small_instance
    sel = ps.select_cables(moved, loads, 10.0, candidates=cands, solver=solver)
    assert sel.feasible and len(best[0]) == 3
    assert len(sel.added) == 3
    assert tuple(sel.added) in {tuple(b) for b in best}
    L = dict(zip(map(tuple, cands), ps.with_added_cables(moved, cands).cable_lengths()[len(moved.cables):]))
    shortest = min(sum(L[c] for c in b) for b in best)
    assert sel.added_length <= shortest + (1e-2 if solver == "bnb" else 1e-6)
    T = sel.tensions
    assert np.all(T >= 10.0 - 1e-6) and np.all(T <= ps.T_MAX + 1e-6)


def test_milp_says_when_nothing_works(thesis):
    """At the thesis's own home not even all 36 candidates help (see the collapse test)."""
    kin = Kinematics(thesis)
    loads = ps.MotionLoads([0.0], [kin.q0], [statics.generalised_load(kin)])
    sel = ps.select_cables(thesis, loads, 10.0)
    assert not sel.feasible and "no set of the 36 candidate cables" in sel.message


def test_milp_bridge_on_a_known_program():
    """A knapsack with a known optimum (max 5a + 4b + 3c, 2a + 3b + c <= 5 -> a = c = 1... and b? 2+3+1 = 6
    > 5, so {a, b} = 9 or {a, c} = 8 or {b, c} = 7: {a, b}) by both solvers."""
    prog = MathematicalProgram()
    x = prog.NewBinaryVariables(3, "x")
    prog.AddLinearConstraint(np.array([[2.0, 3.0, 1.0]]), [-np.inf], [5.0], x)
    prog.AddLinearCost(-np.array([5.0, 4.0, 3.0]), 0.0, x)
    for solver in milp.SOLVERS:
        r = milp.solve(prog, solver)
        assert r.ok and math.isclose(r.cost, -9.0, abs_tol=1e-6)
        np.testing.assert_allclose(r.value(prog, x), [1, 1, 0], atol=1e-6)


# --------------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("t_min,t_max,match", [
    (-1.0, 1000.0, "minimum tension -1.0 N: must be >= 0"),
    (float("nan"), 1000.0, "minimum tension must be a finite number"),
    (10.0, 5.0, "maximum tension 5.0 N must exceed the minimum tension 10.0 N"),
    (10.0, float("inf"), "maximum tension must be a finite number"),
    ("10", 1000.0, "minimum tension must be a finite number"),
])
def test_bad_tension_bounds(t_min, t_max, match):
    with pytest.raises(ModelError, match=match):
        ps.check_tension_bounds(t_min, t_max)


@pytest.mark.parametrize("argv,match", [
    (["--min-tension", "-5"], "minimum tension -5.0 N: must be >= 0"),
    (["--max-tension", "5"], "maximum tension 5.0 N must exceed the minimum tension 10.0 N"),
    (["--samples", "1"], "samples 1: need an integer of at least 2"),
])
def test_cli_bad_input_is_one_line(capsys, argv, match):
    assert main(["prestress", "manipulator", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


def test_cli_refuses_a_design_pose_it_does_not_have(capsys):
    assert main(["prestress", "tower", "--json"]) == 2
    assert "pose design is the stage pose found for the chapter-8 manipulator" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------------
# The design: every tension >= 10 N along the motion, checked by inverse dynamics, not by the MILP
# --------------------------------------------------------------------------------------------------

def test_design_holds_every_tension_along_the_trajectory(design, design_motion):
    """Drake inverse dynamics of manipulator-prestressed at 100 evenly spaced instants of the whole
    joint-space motion [t0, t_end], the tension-bounded allocation at each: every tension >= the design
    floor, 100 N (to the QP's 1e-7 relative tolerance), and the max-min LP shows a floor above it
    everywhere."""
    assert isinstance(design_motion, JointMotion)
    loads = motion_loads(design, check_times(design_motion, 100), motion=design_motion)
    floor = catalog.PRESTRESSED_T_MIN
    check = ps.check_along(design, loads, floor)
    assert check.all_feasible
    assert check.min_tension >= floor - 1e-5 and check.max_tension <= ps.T_MAX + 1e-5
    assert check.best_floor_min >= floor
    # the allocated tensions really produce the motion
    for J, f, t in zip(ps.jacobians(Kinematics(design), loads), loads.load, check.tensions):
        np.testing.assert_allclose(J.T @ t, f, atol=1e-7 * max(1.0, np.linalg.norm(f)))


def test_statics_cli_reports_prestress(capsys):
    assert main(["statics", "manipulator-prestressed", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["self_stress_states"] >= 1 and d["compressive_cables"] == [] and d["feasible"]
    assert d["prestressable"]
    # the model's own rest lengths hold home, every cable at >= 10 N
    assert min(d["rest_length_tensions_N"]) >= 10.0 - 1e-6 and d["rest_length_imbalance"] < 1e-6


def test_passive_run_at_home_keeps_every_cable_taut(design):
    """A short tension-only passive run from home (the model's rest lengths): no cable goes slack, and the
    pose stays (the prestress holds it against gravity). At the physical preset's 5e-5 s step: at 1e-4 s
    this stiffer design (prestress up to 920 N) drifts and a cable goes slack within 20 ms."""
    res = simulate(design, 0.05, time_step=5e-5, progress=False)
    assert not res.settings.bilateral and res.settings.rest_lengths_source == "model"
    assert np.min(res.tensions) > 0.99 * catalog.PRESTRESSED_T_MIN
    assert np.max(np.abs(res.q - res.q[0])) < 1e-4


def test_cli_study_json(capsys):
    """The study end to end on a coarse sampling (4 instants in the MILP, 5 in the check): the figures the
    issue asks for are there and consistent."""
    assert main(["prestress", "manipulator", "--min-tension", "10", "--samples", "3", "--check-samples", "5",
                 "--dense-samples", "101", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["feasible"] and d["collapse_motion_at_original_home"] and d["pose_displacement_m"] > 0.1
    assert d["added_count"] == len(d["added_cables"]) >= 1
    assert all(set(c) == {"name", "nodes", "length_m"} for c in d["added_cables"])
    assert math.isclose(d["added_length_m"], sum(c["length_m"] for c in d["added_cables"]), rel_tol=1e-9)
    assert math.isclose(d["added_mass_kg"], d["added_length_m"] * ps.CABLE_SPECIFIC_MASS, rel_tol=1e-12)
    assert d["check_feasible"] and d["allocated_min_tension_N"] >= 10.0 - 1e-5
    assert d["min_tension_N"] >= d["allocated_min_tension_N"] - 1e-6 and 0.5 <= d["min_tension_time_s"] <= 1.5
    assert d["solve_s"] > 0 and d["solve_cpu_s"] > 0 and d["self_stress_states"] == d["added_count"]
    # the joint-space motion (the default away from the thesis home): all 23 cables' Jacobian conditioned
    # and a tension-only distribution >= 10 N at every dense instant (the cable-length command's fold:
    # tests/test_prestress_tracking.py)
    assert d["amplitude"] == 1.0 and d["motion"] == "joints"
    assert d["conditioning_of"].startswith("all ") and d["conditioning"] > 1e-3
    assert d["dense_feasible"] and d["dense_margin_N"] >= 10.0 and d["dense_infeasible_instants"] == 0
    assert d["holds_motion"]


def test_modes_of_the_design_are_tension_only_at_its_home(capsys):
    """`tensdrake modes` on the design: its own rest lengths, tension-only cables, none slack, the static
    equilibrium at the pose itself, 18 oscillating modes."""
    assert main(["modes", "manipulator-prestressed", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["cables"] == "tension-only" and d["rest_lengths"] == "model" and d["slack_cables"] == []
    assert d["equilibrium_node_offset_m"] < 1e-9
    assert len(d["frequencies_Hz"]) == 18 and min(d["frequencies_Hz"]) > 10.0 and not any(d["overdamped"])
    assert min(d["tensions_N"]) >= 10.0 - 1e-6


def test_refine_pose_moves_toward_home_keeping_the_margin(thesis):
    """On the static load alone (cheap): from the design pose the refinement returns a pose at least as
    near the thesis home, whose margin (recomputed here) meets the target, and it records every evaluation."""
    def gravity_only(moved):
        kin = Kinematics(moved)
        return ps.MotionLoads([0.0], [kin.q0], [statics.generalised_load(kin)])
    start = ps.StagePose.from_vector(catalog.PRESTRESSED_POSE)
    res = ps.refine_pose(thesis, start, gravity_only, 10.0, max_evals=30)
    assert res.evaluations == len(res.history) >= 7
    assert res.displacement <= ps.node_displacement(thesis, start.q(thesis)) + 1e-12
    assert ps.pose_margin(thesis, res.pose, gravity_only) >= 10.0 - 1e-9
    with pytest.raises(ModelError, match="margin target"):
        ps.refine_pose(thesis, start, gravity_only, -1.0)
