"""Generated families tower-n / manipulator-n: counts, validity, prestressed equilibrium, errors."""

import math

import numpy as np
import pytest

from tensdrake import catalog, generators, statics
from tensdrake.cable_law import cable_parameters, tension
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out


def _cable_tensions(m: Tensegrity) -> np.ndarray:
    """Elastic tensions at the model configuration from the rest lengths (eq. 9.27-9.29, stroke 0)."""
    k_s, b_s, l_a00, c_a = cable_parameters(m)
    L0 = np.array([c.rest_length for c in m.cables])
    return tension(m.cable_lengths(), 0.0, L0, 0.0, 0.0, k_s, b_s, l_a00, c_a, bilateral=True)


def _self_stress_residual(m: Tensegrity) -> float:
    """||A t|| / ||t||: the generated prestress must be a self-stress of the joint-tree model."""
    t = _cable_tensions(m)
    return float(np.linalg.norm(statics.equilibrium_matrix(m) @ t) / np.linalg.norm(t))


TOWERS = range(generators.FAMILY_STAGES["tower"][0], generators.FAMILY_STAGES["tower"][1] + 1)
MANIPULATORS = range(generators.FAMILY_STAGES["manipulator"][0], generators.FAMILY_STAGES["manipulator"][1] + 1)


@pytest.mark.parametrize("n", TOWERS)   # every advertised size (tower-7 once failed to form-find)
def test_tower_counts_and_equilibrium(n):
    m = catalog.load(f"tower-{n}")
    p = 3
    assert m.name == f"tower-{n}"
    dof = 3 * p + 6 * p * (n - 1)
    assert m.counts() == {"nodes": 2 * p * n, "struts": p * n, "cables": p * (6 * n - 4), "platforms": 0,
                          "joints": p, "dof": dof, "coordinates": dof}
    assert [j.kind for j in m.joints].count("ball") == p
    # the rest lengths reproduce a self-stress: relative imbalance at round-off level (1e-9 allows for
    # the ~1e-14 relative rest-length round-off amplified by k_s / F ~ 1e3..1e4)
    assert _self_stress_residual(m) < 1e-9
    t = _cable_tensions(m)
    assert np.all(t > 0)
    # real strut masses (ch. 8 material) and the joint tree reproduces the form-found geometry
    s = m.struts[0]
    assert m.strut_mass(s) == pytest.approx(2700 * math.pi * 0.01 ** 2 / 4 * m.strut_length(s))
    kin = Kinematics(m)
    np.testing.assert_allclose(kin.node_positions(kin.q0), m.positions(), atol=1e-12)


def test_tower_statics_counts_match_pin_jointed():
    """Joint-tree counts against the classical nodal equilibrium matrix (bars as elements, the base
    ring fixed), built here from the node positions alone."""
    m = catalog.load("tower-2")
    a = statics.analyse(m)
    x = m.positions()
    idx = m._node_index()
    elems = [s.nodes for s in m.struts] + [c.nodes for c in m.cables]
    free = [i for i, nd in enumerate(m.nodes) if not nd.name.startswith("B1.")]
    A = np.zeros((3 * len(free), len(elems)))
    for e, (na, nb) in enumerate(elems):
        ia, ib = idx[na], idx[nb]
        u = (x[ib] - x[ia]) / np.linalg.norm(x[ib] - x[ia])
        for i, sign in ((ia, 1.0), (ib, -1.0)):
            if i in free:
                k = free.index(i)
                A[3 * k:3 * k + 3, e] = sign * u
    r = np.linalg.matrix_rank(A, tol=1e-9 * np.linalg.norm(A, 2))
    assert a.self_stress_states == len(elems) - r
    assert a.mechanism_count == A.shape[0] - r == 1
    assert a.self_stress_states >= 1


@pytest.mark.parametrize("n", MANIPULATORS)
def test_manipulator_family(n):
    m = catalog.load(f"manipulator-{n}")
    p = 3
    c = m.counts()
    assert (c["struts"], c["cables"], c["platforms"]) == (p * n, p * (6 * n - 5), 2)
    kinds = [j.kind for j in m.joints]
    assert kinds.count("universal") == 2 * p and kinds.count("weld") == 1
    assert kinds.count("free") == 1 + p * (n - 2)  # top platform + middle-stage struts
    assert c["dof"] == 2 * 2 * p + 6 * p * (n - 2) + 6
    assert _self_stress_residual(m) < 1e-9
    assert np.all(_cable_tensions(m) > 0)
    kin = Kinematics(m)
    np.testing.assert_allclose(kin.node_positions(kin.q0), m.positions(), atol=1e-12)


def test_prism_tower_scales_struts_per_stage():
    m = generators.prism_tower(4, struts_per_stage=5, gravity=(0, 0, 0))
    assert len(m.cables) == 5 * (6 * 4 - 4) == 100
    assert _self_stress_residual(m) < 1e-9
    assert "gravity off" in m.description


@pytest.mark.parametrize("name,n", [("tower", 0), ("tower", 11), ("tower", "3"), ("tower", True),
                                    ("manipulator", 1), ("pyramid", 2)])
def test_bad_family_arguments(name, n):
    with pytest.raises(ModelError):
        generators.family(name, n)


def test_bad_catalog_family_name():
    with pytest.raises(ModelError, match="1..10"):
        catalog.load("tower-11")
    with pytest.raises(ModelError, match="prestress"):
        generators.prism_tower(2, prestress=-1.0)


@pytest.mark.parametrize("name", ["tower-1", "tower-3", "manipulator-2"])
def test_generated_mechanism_is_prestress_stable(name):
    """Each generated structure keeps one first-order mechanism (its top stage, as a single prism has);
    the generated self-stress stiffens it, and the reversed (all-compressive) one softens it."""
    m = catalog.load(name)
    t = _cable_tensions(m)
    K = statics.prestress_stiffness(m, t)
    assert K.shape == (1, 1) and K[0, 0] > 1.0          # N m per unit coordinate rate^2, ~30..140 here
    assert statics.prestress_stiffness(m, -t)[0, 0] == pytest.approx(-K[0, 0], rel=1e-6)
