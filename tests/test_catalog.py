"""The catalog against the thesis and its reference files."""

import math

import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.inertia import cylinder_inertia, platform_inertia, platform_mass
from tensdrake.model import ModelError


def test_names_and_counts():
    expected = {
        "planar": dict(nodes=4, struts=1, cables=2, platforms=0, joints=1, dof=1),
        "s3-simplex": dict(nodes=6, struts=3, cables=12, platforms=0, joints=3, dof=12),
        "tower": dict(nodes=9, struts=6, cables=15, platforms=0, joints=6, dof=18),
        # ch. 8: 18 DOF = 12 universal-joint angles + 6 platform coordinates; 6 universal joints.
        "manipulator": dict(nodes=12, struts=6, cables=18, platforms=2, joints=6, dof=18),
    }
    for name, counts in expected.items():
        # a tree: the coordinates are the degrees of freedom
        assert catalog.load(name).counts() == {**counts, "coordinates": counts["dof"]}, name


def test_unknown_name_lists_the_catalog():
    with pytest.raises(ModelError, match="unknown structure 'towr'.*manipulator"):
        catalog.load("towr")


def test_manipulator_matches_reference():
    ref = catalog.reference("manipulator_type1")
    m = catalog.load("manipulator")
    # struts 0.36 m (thesis ch. 8.1), masses as the reference's Simscape values
    for s in m.struts:
        assert m.strut_length(s) == pytest.approx(0.36, rel=1e-12)
        assert m.strut_mass(s) == pytest.approx(ref["derived_inertia"]["strut_mass_kg"], rel=1e-12)
        I = cylinder_inertia(m.strut_mass(s), s.diameter, 0.36)
        assert I[0] == pytest.approx(ref["derived_inertia"]["strut_Ixx_Iyy_about_center"], rel=1e-9)
        assert I[2] == pytest.approx(ref["derived_inertia"]["strut_Izz"], rel=1e-9)
    for p in m.platforms:
        assert platform_mass(p) == pytest.approx(ref["derived_inertia"]["platform_mass_kg"], rel=1e-12)
        I = platform_inertia(p)
        assert I[2] == pytest.approx(ref["derived_inertia"]["platform_Izz"], rel=1e-9)
        assert I[0] == pytest.approx(ref["derived_inertia"]["platform_Ixx_Iyy"], rel=1e-9)
    # cable lengths at home equal the reference trajectory's l_b, and cables 7-12 are the piezo ones
    lb = np.array(ref["reference_trajectory"]["l_b_m"])
    assert np.allclose(m.cable_lengths(), lb, atol=1e-12)
    assert [c.actuation for c in m.cables] == ["spool"] * 6 + ["piezo"] * 6 + ["spool"] * 6
    assert m.cables[6].piezo.stiffness == 11.86e6 and m.cables[6].piezo.rest_length == 0.061
    assert all(c.specific_stiffness == 179e3 and c.specific_damping == 17 for c in m.cables)
    # upper platform frame 0.04 m above its attachment points (h_ub)
    up = next(p for p in m.platforms if p.name == "upper")
    assert up.position[2] == pytest.approx(0.46 + 0.04, abs=1e-12)


def test_tower_labels_and_groups():
    m = catalog.load("tower")
    assert [c.name for c in m.cables] == [f"C{k}" for k in range(1, 16)]
    assert [s.name for s in m.struts] == [f"B{k}" for k in range(1, 7)]
    assert m.cables[0].nodes == ("1", "4") and m.cables[14].nodes == ("6", "7")
    assert {c.group for c in m.cables[:6]} == {"vertical"} and {c.group for c in m.cables[6:9]} == {"horizontal"}
    lengths = m.cable_lengths()
    assert np.allclose([c.rest_length for c in m.cables], 0.9 * lengths, rtol=1e-12)
    # lower struts are 0.3 m long (thesis); the published initial geometry has shorter upper struts
    assert [round(m.strut_length(s), 4) for s in m.struts] == [0.3] * 3 + [0.2877] * 3


def test_s3_geometry():
    m = catalog.load("s3-simplex")
    x = m.positions()
    assert np.allclose(x[[0, 2, 4], 2], 0.0) and np.allclose(x[[1, 3, 5], 2], 0.5)
    # node 11 -> 21 along the base X axis (the line constraint)
    d = x[2] - x[0]
    assert abs(d[1]) < 1e-12 and abs(d[2]) < 1e-12
    for s in m.struts:
        assert m.strut_length(s) == pytest.approx(0.6951641356349267, rel=1e-12)
    with pytest.raises(ModelError, match="strut_force must be one of"):
        catalog.s3_simplex(strut_force=42.0)


def test_planar_parameters():
    m = catalog.planar(a=0.5, cable_contraction=0.01)
    assert m.cables[0].rest_length == pytest.approx(math.sqrt(2) * 0.5 - 0.01)
    with pytest.raises(ModelError, match="cable contraction must lie in"):
        catalog.planar(a=0.5, cable_contraction=1.0)
    with pytest.raises(ModelError, match="characteristic length"):
        catalog.planar(a=-1.0)


def test_catalog_parameters_from_a_name():
    """`planar:a=0.5,cable_contraction=0.01` works wherever a catalog name does (the CLI too)."""
    m = catalog.load("planar:a=0.5,cable_contraction=0.01")
    assert m == catalog.planar(a=0.5, cable_contraction=0.01)
    assert catalog.load("s3-simplex:strut_force=1000") == catalog.s3_simplex(strut_force=1000.0)
    with pytest.raises(ModelError, match="parameter 'b=1' not understood; planar takes a, cable_contraction"):
        catalog.load("planar:b=1")
    with pytest.raises(ModelError, match="strut_force must be a number"):
        catalog.load("s3-simplex:strut_force=abc")
    with pytest.raises(ModelError, match="tower takes top_plate"):
        catalog.load("tower:x=1")
    with pytest.raises(ModelError, match="manipulator takes no parameters"):
        catalog.load("manipulator:x=1")
