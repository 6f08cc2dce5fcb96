"""Closed loops: the ch. 7 tower with its top plate (Simscape run), closed by SAP ball constraints in a
discrete plant and by stiff bushings in a continuous one."""


import numpy as np
import pytest

from tensdrake import catalog, statics
from tensdrake.diagrams.simulation import simulate
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def loop_gaps(m, kin, q_rows):
    """Distance between each loop's node as carried by the plate and by the strut, per logged sample."""
    names = kin.body_names
    gaps = []
    for q in q_rows:
        R, p = kin.body_poses(q)
        row = []
        for j in m.loops:
            x = m.positions()[m.node_index(j.node)]
            ends = []
            for side in (j.child, j.parent):
                i = names.index(side)
                local = kin.body_R0[i].T @ (x - kin.body_p0[i])
                ends.append(p[i] + R[i] @ local)
            row.append(np.linalg.norm(ends[0] - ends[1]))
        gaps.append(row)
    return np.array(gaps)


def test_tower_plate_counts_and_round_trip():
    m = catalog.load("tower-plate")
    # 6 strut balls + the plate's ball at node 9 + 2 loop balls; 21 coordinates - 2 x 3 constraints
    assert m.counts() == {"nodes": 9, "struts": 6, "cables": 15, "platforms": 1, "joints": 9, "dof": 15,
                          "coordinates": 21}
    assert Tensegrity.from_dict(m.to_dict()) == m
    with pytest.raises(ModelError, match="statics here work on joint trees"):
        statics.analyse(m)


@pytest.mark.parametrize("time_step", [None, 0.0], ids=["discrete SAP", "continuous bushing"])
def test_the_loops_stay_closed_in_simulation(time_step):
    m = catalog.load("tower-plate")
    kin = Kinematics(m)
    r = simulate(m, 0.1, time_step=time_step, progress=False)
    gaps = loop_gaps(m, kin, r.q)
    # the tower is not at equilibrium (its published geometry is not one): it moves by centimetres
    moved = np.abs(r.q - kin.q0).max()
    assert moved > 1e-2
    # SAP constraints hold to solver tolerance; bushings (1e3 x the stiffest cable) to ~1e-3 of the motion
    assert gaps.max() < (1e-6 if time_step is None else 2e-3 * moved)


def test_loop_joint_rules():
    d = catalog.load("tower-plate").to_dict()
    d["loops"][0]["node"] = "4"
    with pytest.raises(ModelError, match="loop joint 'Lplate7': node '4' is not on body 'plate'"):
        Tensegrity.from_dict(d)
    d = catalog.load("tower-plate").to_dict()
    d["loops"][0]["parent"] = "world"
    with pytest.raises(ModelError, match="a loop on the ground closes with a tree joint"):
        Tensegrity.from_dict(d)
    d = catalog.load("tower-plate").to_dict()
    d["loops"][0]["kind"] = "universal"
    with pytest.raises(ModelError, match="loops close with ball joints only"):
        Tensegrity.from_dict(d)
