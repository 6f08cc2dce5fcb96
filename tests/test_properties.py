"""Property-based checks (hypothesis) of the data model and the kinematics on arbitrary inputs."""

import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from tensdrake import catalog
from tensdrake.io import dump_yaml
from tensdrake.kinematics import Kinematics, matrix_rpy, rpy_matrix
from tensdrake.model import ModelError, Tensegrity

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

MANIPULATOR = catalog.load("manipulator")
KIN = Kinematics(MANIPULATOR)
STRUTS = MANIPULATOR.strut_node_indices()

finite = st.floats(min_value=-0.3, max_value=0.3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=18, max_size=18))
def test_struts_stay_rigid_and_cables_match_nodes(dq):
    """Any coordinates: struts keep 0.36 m, and cable lengths are the node distances."""
    q = KIN.q0 + np.array(dq)
    x = KIN.node_positions(q)
    assert np.allclose(np.linalg.norm(x[STRUTS[:, 1]] - x[STRUTS[:, 0]], axis=1), 0.36, rtol=1e-12)
    assert np.allclose(KIN.cable_lengths(q), MANIPULATOR.cable_lengths(x), rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(-1.55, 1.55), st.floats(-3.1, 3.1))
def test_rpy_inverts(roll, pitch, yaw):
    R = rpy_matrix((roll, pitch, yaw))
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.allclose(rpy_matrix(matrix_rpy(R)), R, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 5.0), st.floats(0.0, 0.9), st.floats(1e2, 1e6))
def test_planar_family_round_trips_and_stays_valid(a, contraction, k):
    m = catalog.planar(a=a, cable_contraction=contraction * np.sqrt(2) * a, cable_stiffness=k)
    assert Tensegrity.from_dict(yaml.safe_load(dump_yaml(m))) == m


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 11), st.sampled_from(["specific_stiffness", "rest_length"]),
       st.sampled_from([0.0, -1.0, float("nan"), float("inf")]))
def test_any_bad_cable_number_is_named(i, field, value):
    """Whatever cable gets a bad value, the error names that cable and the quantity."""
    d = catalog.load("s3-simplex").to_dict()
    d["cables"][i][field] = value
    with pytest.raises(ModelError) as e:
        Tensegrity.from_dict(d)
    assert f"cable 'C{i + 1}'" in str(e.value) and field.replace("_", " ").split()[-1] in str(e.value)
