"""Placement of IFF cables on a free-platform structure through the multibody model (tensdrake.diagrams.placement_data)."""

import itertools
import json

import numpy as np
import pytest

import tensdrake.diagrams.placement_data as pd
from tensdrake import catalog
from tensdrake.cli import main
from tensdrake.diagrams.linearization import LinearizationDiagram
from tensdrake.diagrams.placement_data import motion_operating_points, multibody_matrices, multibody_modal_data
from tensdrake.kinematics import Kinematics
from tensdrake.placement import gramian, study
from tensdrake.transforms import with_piezo_cables

pytestmark = [pytest.mark.filterwarnings("ignore::DeprecationWarning"), pytest.mark.slow]   # slow: make test-fast leaves it out


@pytest.fixture(scope="module")
def model():
    return catalog.load("manipulator-prestressed")


@pytest.fixture(scope="module")
def matrices(model):
    return multibody_matrices(model)


@pytest.fixture(scope="module")
def data(model):
    return multibody_modal_data(model)[0]


def test_length_jacobian_matches_finite_differences(model, matrices):
    # J comes from Drake's tension outputs / gain; the truth: central differences of the numpy
    # kinematics' cable lengths along each velocity coordinate (dq = N dtheta). h = 1e-6 rad/m: the
    # truncation error ~ h^2 |L'''| ~ 1e-12 and rounding ~ 1e-16 / h ~ 1e-10, so 1e-7 relative is a test.
    M, K, J, gain, q0, N, _ = matrices
    kin = Kinematics(model)
    h = 1e-6
    fd = np.column_stack([(kin.cable_lengths(q0 + h * N[:, k]) - kin.cable_lengths(q0 - h * N[:, k])) / (2 * h)
                          for k in range(N.shape[1])])
    assert J.shape == (N.shape[1], len(model.cables))
    assert np.abs(J - fd.T).max() <= 1e-7 * np.abs(fd).max()
    assert np.all(gain > 0)
    assert np.all(np.linalg.eigvalsh(K) > 0)          # a stable, prestressed home


def _brute(data: gramian.ModalData, n: int, criterion: str):
    """Every placement of n of the candidates: the criterion from b, g and omega directly (eqs. 7.25,
    7.35 for single modes), normalised by each mode's best value over the same placements."""
    N = data.b.shape[1]
    subsets = list(itertools.combinations(range(N), n))
    P = np.zeros((len(subsets), N))
    for r, s in enumerate(subsets):
        P[r, list(s)] = 1.0
    bc2 = data.b ** 2
    Ec = P @ bc2.T
    if criterion == "degc":
        E = Ec
    else:
        Eo = P @ (bc2 * data.gain[None, :] ** 2 / data.omega[:, None] ** 2).T
        E = np.sqrt(Ec * Eo)
    F = (E / E.max(axis=0)).min(axis=1)
    return float(F.max()), subsets[int(F.argmax())]


@pytest.mark.parametrize("criterion", ["degc", "debi"])
def test_exact_placement_equals_brute_force_over_all_six_cable_subsets(data, criterion):
    # all C(23, 6) = 100947 placements; the modes are distinct, so the per-mode formulas above are the criterion
    assert all(c.size == 1 for c in gramian.clusters(data.omega))
    rec = study.vibration_study([data], criterion, 6, "exact")["records"][0]
    best, subset = _brute(data, 6, criterion)
    assert rec["proven_optimal"]
    assert rec["objective"] == pytest.approx(best, rel=1e-9)
    assert rec["cable_numbers"] == [j + 1 for j in subset]


def test_piezo_moved_variant_keeps_every_home_tension(model):

    moved = with_piezo_cables(model, [3, 4, 6, 9, 16, 18])
    assert [i + 1 for i, c in enumerate(moved.cables) if c.actuation == "piezo"] == [3, 4, 6, 9, 16, 18]
    assert all(c.piezo is None for i, c in enumerate(moved.cables) if i + 1 in (7, 8, 10, 11, 12))
    n = len(moved.cables)
    rest = np.array([c.rest_length for c in moved.cables])
    d = LinearizationDiagram(moved, rest, "upper", bilateral=False, sensed_cables=list(range(1, n + 1)))
    ctx = d.context_at(Kinematics(moved).q0)
    tensions = d.diagram.get_output_port(0).Eval(ctx)[6:]          # Drake's cable system at home
    prestress = np.array([c.prestress for c in model.cables])
    assert np.abs(tensions / prestress - 1.0).max() <= 1e-6
    assert not np.allclose(rest, [c.rest_length for c in model.cables])   # the stacks did change them


def test_place_cli_takes_the_multibody_route_for_a_free_platform(capsys):
    assert main(["place", "manipulator-prestressed", "--criterion", "degc", "--n", "6", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["cables"] == ["C3", "C4", "C6", "C9", "C16", "C18"] and d["proven_optimal"]
    assert d["operating_points"].startswith("the model's home") and len(d["frequencies_Hz"]) == 18
    assert main(["place", "manipulator-prestressed", "--criterion", "degc", "--n", "6", "--bilateral"]) == 2
    assert "own rest lengths" in capsys.readouterr().err


@pytest.mark.parametrize("bad, why", [("7,99", "no cable"), ("C3,3", "twice")])
def test_tune_piezo_cables_bad_input_is_one_line(capsys, bad, why):
    assert main(["tune", "manipulator-prestressed", "--hold", "model", "--piezo-cables", bad]) == 2
    err = capsys.readouterr().err
    assert why in err and "Traceback" not in err


def test_iterated_placement_re_places_on_the_moved_structure(model, capsys):
    """--iterate: round 1 is the plain placement; round k + 1 places on the structure with the stacks on
    round k's choice, checked here by an independent placement on that structure. On this design the
    rounds do not settle: DEGC falls into a two-round cycle (README)."""
    assert main(["place", "manipulator-prestressed", "--criterion", "degc", "--n", "6", "--iterate", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    rounds = d["iterations"]
    assert rounds[0]["piezo_cables"] == [f"C{k}" for k in range(7, 13)]
    assert rounds[0]["cables"] == ["C3", "C4", "C6", "C9", "C16", "C18"]
    for a, b in zip(rounds, rounds[1:]):
        assert b["piezo_cables"] == a["cables"]
    moved = with_piezo_cables(model, rounds[0]["cable_numbers"])
    again = study.vibration_study([multibody_modal_data(moved)[0]], "degc", 6)["records"][0]
    assert again["cable_numbers"] == rounds[1]["cable_numbers"]
    assert again["objective"] == pytest.approx(rounds[1]["objective"], rel=1e-12)
    assert d["self_consistent"] == "cycle" and d["cable_numbers"] == rounds[-1]["cable_numbers"]
    assert rounds[-1]["cable_numbers"] in [r["cable_numbers"] for r in rounds[:-1]]


class _Cable:
    def __init__(self, piezo):
        self.actuation = "piezo" if piezo else "spool"


class _Structure:
    def __init__(self, stacks, n=6):
        self.stacks, self.cables = sorted(stacks), [_Cable(k + 1 in stacks) for k in range(n)]


@pytest.mark.parametrize("choices, status, rounds", [
    ({(1, 2): [3, 4], (3, 4): [3, 4]}, "fixed point", 2),
    ({(1, 2): [3, 4], (3, 4): [5, 6], (5, 6): [3, 4]}, "cycle", 3),
    ({(1, 2): [1, 2]}, "fixed point", 1),
    ({(1, 2): [3, 4], (3, 4): [1, 2]}, "cycle", 2),
])
def test_rounds_stop_at_a_fixed_point_or_a_cycle(monkeypatch, choices, status, rounds):
    """The bookkeeping alone, on a stand-in structure whose choice is a lookup of where its stacks are."""
    monkeypatch.setattr(pd, "multibody_placement_data", lambda s, *a: (s, {}))
    monkeypatch.setattr(pd, "with_piezo_cables", lambda model, chosen: _Structure(chosen))
    out, got = pd.self_consistent_placement(_Structure([1, 2]), lambda s: (choices[tuple(s.stacks)], {}))
    assert got == status and len(out) == rounds
    many = {(k, k + 1): [k + 1, k + 2] for k in range(1, 5)}      # never repeats within 3 rounds
    assert pd.self_consistent_placement(_Structure([1, 2]), lambda s: (many[tuple(s.stacks)], {}),
                                        max_rounds=3)[1] == "not converged"


def test_iterate_bad_input_is_one_line(capsys):
    for args, why in ((["manipulator-prestressed", "--criterion", "degc", "--n", "all"], "one size"),
                      (["manipulator-prestressed", "--criterion", "sensitivity", "--n", "6"], "one size"),
                      (["tower", "--criterion", "degc", "--n", "6"], "nodal FEM")):
        assert main(["place", *args, "--iterate"]) == 2
        err = capsys.readouterr().err
        assert why in err and "Traceback" not in err


# --------------------------------------------------------------------------------------------------
# The thesis's manipulator: no rest lengths of its own, its poses held by inverse statics (bilateral)
# --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def thesis_points():
    return motion_operating_points(catalog.load("manipulator"), 3, bilateral=True)


def test_thesis_operating_points_are_the_motion_held_by_inverse_statics(thesis_points):
    # t0, T/2, t_end of the ch. 8 motion; at T/2 the pose is off home and some cables push
    assert [op.time_s for op in thesis_points] == [0.5, 1.0, 1.5]
    assert np.any(thesis_points[1].tensions < 0)
    assert not np.allclose(thesis_points[1].q, thesis_points[0].q)


def test_thesis_length_jacobian_off_home_matches_finite_differences(thesis_points):
    # as at the prestressed home (same tolerance and why), at the pose of T/2 with bilateral cables
    model = catalog.load("manipulator")
    M, K, J, gain, q0, N, notes = multibody_matrices(model, thesis_points[1], bilateral=True)
    assert notes["home_acceleration_residual"] <= 1e-6 and notes["cable_law"] == "bilateral"
    kin = Kinematics(model)
    h = 1e-6
    fd = np.column_stack([(kin.cable_lengths(q0 + h * N[:, k]) - kin.cable_lengths(q0 - h * N[:, k])) / (2 * h)
                          for k in range(N.shape[1])])
    assert np.abs(J - fd.T).max() <= 1e-7 * np.abs(fd).max()


@pytest.mark.parametrize("criterion", ["degc", "debi"])
def test_thesis_judged_mid_cables_and_optimum_against_brute_force(thesis_points, criterion):
    """At T/2 (distinct modes: the per-mode formulas are the criterion) the exact optimum and the value
    and rank of the thesis's mid cables 7-12 against all C(18, 6) = 18564 placements computed directly."""
    data, _ = multibody_modal_data(catalog.load("manipulator"), op=thesis_points[1], bilateral=True)
    assert all(c.size == 1 for c in gramian.clusters(data.omega))
    best, subset = _brute(data, 6, criterion)
    rec = study.vibration_study([data], criterion, 6, "exact")["records"][0]
    assert rec["proven_optimal"] and rec["objective"] == pytest.approx(best, rel=1e-9)
    assert rec["cable_numbers"] == [j + 1 for j in subset]
    judged = study.judge_placement([data], criterion, range(7, 13))
    N = data.b.shape[1]
    bc2 = data.b ** 2
    P = np.array([[1.0 if j in s else 0.0 for j in range(N)] for s in itertools.combinations(range(N), 6)])
    E = P @ bc2.T if criterion == "degc" else np.sqrt((P @ bc2.T) * (P @ (bc2 * data.gain[None, :] ** 2
                                                                          / data.omega[:, None] ** 2).T))
    F = (E / E.max(axis=0)).min(axis=1)
    mid = F[[k for k, s in enumerate(itertools.combinations(range(N), 6)) if s == tuple(range(6, 12))][0]]
    assert judged["objective"] == pytest.approx(mid, rel=1e-9)
    assert judged["rank"] == 1 + int(np.sum(F > mid * (1 + 1e-9)))
    assert judged["placements"] == 18564


def test_place_thesis_manipulator_cli(capsys):
    assert main(["place", "manipulator", "--criterion", "degc", "--n", "6"]) == 2
    err = capsys.readouterr().err
    assert "--bilateral" in err and "push" in err and "Traceback" not in err
    assert main(["place", "manipulator", "--criterion", "degc", "--n", "6", "--bilateral", "--judge",
                 "7,8,9,10,11,12", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["proven_optimal"] and d["cable_law"] == "bilateral"
    assert d["operating_times_s"] == [0.5, 0.75, 1.0, 1.25, 1.5]      # Table 16
    assert d["judged"]["cables"] == [f"C{k}" for k in range(7, 13)]
    assert d["judged"]["objective"] < d["objective"] and d["judged"]["rank"] > 1
    assert main(["place", "manipulator-prestressed", "--criterion", "degc", "--n", "6", "--ops", "3"]) == 2
    assert "own rest lengths" in capsys.readouterr().err
