"""The nonlinear statics behind placement: the nodal static solve against Drake's, the S3 response
table and its readings (ch. 6), the tower's operating points along the spiral (ch. 7)."""

import numpy as np
import pytest

from tensdrake import catalog, fem
from tensdrake.diagrams.equilibrium import solve_equilibrium
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError
from tensdrake.placement import operating_points as opm, responses as rs
from tensdrake.placement.gramian import clusters
from tensdrake.sweep import SerialExecutor


def test_nodal_statics_matches_drakes_static_solve():
    """The same S3 equilibrium from two formulations: the nodal model (elastic struts, Newton on the
    energy) and Drake's plant + cable system (rigid struts, Levenberg-Marquardt). 1e-5 m: the struts'
    axial give (1e3 N / 2e9 N/m) and Drake's tolerance, against motions of 30 mm."""

    model = catalog.load("s3-simplex")
    kin = Kinematics(model)
    L = np.array([c.rest_length for c in model.cables])
    for j, bilateral in ((4, False), (1, True)):
        Lj = L.copy()
        Lj[j] -= rs.CONTRACTION
        ours = fem.static_equilibrium(model, rest_lengths=Lj, bilateral=bilateral)
        drake = kin.node_positions(solve_equilibrium(model, rest_lengths=Lj, bilateral=bilateral).q)
        assert np.abs(ours.positions - drake).max() < 1e-5
        assert np.abs(ours.positions - model.positions()).max() > 0.005


def test_static_solve_reports_what_it_cannot_do():
    model = catalog.load("s3-simplex")
    with pytest.raises(ModelError, match="rest lengths"):
        fem.static_equilibrium(model, rest_lengths=[0.4] * 11)
    with pytest.raises(ModelError, match="cannot be met"):
        A = np.zeros((1, 18))
        A[0, 0] = 1.0     # node 11 is fixed at x = 0 by its ball joint
        fem.static_equilibrium(model, prescribed=(A, [0.5]))


def test_computed_table_reading_by_reading():
    """Ch. 6's readings, scored against the author's table (correlation per DOF, amplitude ratio):
    tilts, z-rotation and z-extension correlate > 0.9 as computed; the shears only once swapped
    (the author's x-shear is along base Y); scipy's extrinsic "xyz" flips the tilts; the common cable
    stiffness changes nothing (rigid struts, no load: equilibrium is homogeneous in k_s)."""
    levels = {"stiffness_factor": (1.0, 10.0), "shear_axes": ("base", "swapped"), "angles": ("XYZ", "xyz")}
    res = rs.investigate(levels, full=False, sweep_kwargs={"executor": SerialExecutor()})
    d = res["default"]["per_dof"]
    for k in ("xtilt", "ytilt", "zrot", "zext"):
        assert d[k]["correlation"] > 0.9
    assert abs(d["xshear"]["correlation"]) < 0.3 and abs(d["yshear"]["correlation"]) < 0.3
    assert all(0.15 < v["amplitude_ratio"] < 0.45 for v in d.values())   # the 0.2-0.4x of the issue
    by = {(r["varied"], r["reading"][r["varied"]]): r for r in res["one_at_a_time"]}
    sw = by[("shear_axes", "swapped")]["per_dof"]
    assert sw["xshear"]["correlation"] > 0.9 and sw["yshear"]["correlation"] > 0.9
    ext = by[("angles", "xyz")]["per_dof"]
    assert ext["xtilt"]["correlation"] < -0.5 and ext["ytilt"]["correlation"] < -0.5
    stiff = by[("stiffness_factor", 10.0)]["table"].values
    assert np.allclose(stiff, res["default"]["table"].values, atol=1e-3)   # deg / mm


def test_response_table_csv_round_trip_and_errors(tmp_path):
    tab = rs.thesis_table()
    path = tmp_path / "t.csv"
    tab.to_csv(path)
    back = rs.read_csv(path)
    assert back.cables == tab.cables and np.array_equal(back.values, tab.values)
    bad = tmp_path / "bad.csv"
    bad.write_text("cable,xtilt\n1,2\n")
    with pytest.raises(ModelError, match="header"):
        rs.read_csv(bad)
    bad.write_text("cable,xtilt,ytilt,zrot,xshear,yshear,zext\n1,a,0,0,0,0,0\n")
    with pytest.raises(ModelError, match="line 2"):
        rs.read_csv(bad)


@pytest.fixture(scope="module")
def spiral():
    return opm.spiral_operating_points([0.0, 0.5, 1.0], steps=24)


def test_spiral_operating_points_are_equilibria_on_the_spiral(spiral):
    par = catalog.reference("tower_type2")["parameters"]
    for s, sol, x in zip(spiral.fractions, spiral.solutions, spiral.positions):
        centre = x[[6, 7, 8]].mean(axis=0)
        assert np.allclose(centre, opm.spiral_centre(s, par), atol=1e-9)
        assert sol.residual < 1e-3                                 # N, of forces ~1e2-1e3 N
        side = [np.linalg.norm(x[a] - x[b]) for a, b in ((6, 7), (7, 8), (8, 6))]
        assert np.allclose(side, spiral.plate_bars[0].free_length, rtol=1e-5)   # the plate stays rigid (bars 5e7 N/m)
    # the published geometry is not an equilibrium: operating point 1 lies tens of mm away
    assert 0.01 < spiral.distance_from_published < 0.2
    assert spiral.published_residual > 100.0


def test_operating_point_models_are_stable_and_symmetric_at_the_start(spiral):
    plate = opm.operating_point_modal_data(spiral, "plate")
    thesis = opm.operating_point_modal_data(spiral, "thesis")
    assert [d.n_modes for d in plate] == [15] * 3 and [d.n_modes for d in thesis] == [18] * 3
    pairs0 = sum(c.size == 2 for c in clusters(plate[0].omega))
    assert pairs0 >= 4                                                  # 3-fold symmetry at s = 0
    assert all(sum(c.size == 2 for c in clusters(d.omega)) == 0 for d in plate[1:])   # broken along the spiral
    for d in plate:                                                     # slack cables can neither act nor sense
        off = [d.candidates.index(c) for c in d.inactive]
        assert np.all(d.b[:, off] == 0) and np.all(d.gain[off] == 0)


def test_the_authors_placements_lay_on_a_mislabelled_geometry():
    """README erratum: node-log rows 4-9 read as nodes 4-9 swap six struts with six cables."""
    m = opm.mislabelled_elements()
    assert [m[c] for c in ("C5", "C9", "C15")] == ["C15", "C7", "B4"]
    assert sum(k.startswith("C") and v.startswith("B") for k, v in m.items()) == 6
    assert sum(k.startswith("B") and v.startswith("C") for k, v in m.items()) == 6
    assert sorted(m.values()) == sorted(m)     # a relabelling: every real element once
