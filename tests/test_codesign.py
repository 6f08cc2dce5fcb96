"""Co-design on the linear plants (tensdrake.codesign, tensdrake.diagrams.codesign): the loop's realisation
and closed loop against second formulations, the constraints that reject a design, and the searches
against brute force on small instances."""


import control
import numpy as np
import pytest

from tensdrake import catalog, codesign as cd
from tensdrake.cli import main
from tensdrake.control import tuning
from tensdrake.diagrams import codesign as dc
from tensdrake.diagrams.scenario import load_scenario, preset_path, save_scenario, scenario_model

pytestmark = [pytest.mark.filterwarnings("ignore::DeprecationWarning"), pytest.mark.slow]   # slow: make test-fast leaves it out

MID = [7, 8, 9, 10, 11, 12]
HOME = (0.5,)          # one operating point (the motion's start): enough for the checks, quick


@pytest.fixture(scope="module")
def model():
    return catalog.load("manipulator-prestressed")


@pytest.fixture(scope="module")
def mid(model):
    return dc.design_data(model, MID, 100.0, HOME)


def test_loop_realisation_is_highpass_then_integrator():
    """The controller's state space against the transfer functions built by python-control: plain IFF
    behind the high-pass, (g/k) s / (s^2 + 2 w s + w^2) (the double zero cancels the integrator), and
    the leaky law, (g/k) s^2 / ((s^2 + 2 w s + w^2)(s + w_l)); the sensor output is the high-pass."""
    k = 179e3
    s = control.tf("s")
    for leak in (0.0, 3.0):
        st = cd.LoopSetting([40.0, 90.0], 8.0, leak)
        Ak, Bk, Ck, Sk, Sd = st.controller(2, k)
        w, wl = 2 * np.pi * 8.0, 2 * np.pi * leak
        hp = s * s / (s * s + 2 * w * s + w * w)
        for i, g in enumerate((40.0, 90.0)):
            law = (g / k) * hp / (s + wl)
            om = np.array([3.0, 50.0, 400.0, 3000.0])
            got = np.array([(Ck[i] @ np.linalg.solve(1j * x * np.eye(len(Ak)) - Ak, Bk[:, i])) for x in om])
            assert np.allclose(got, law(1j * om), rtol=1e-9)
            sens = np.array([(Sk[i] @ np.linalg.solve(1j * x * np.eye(len(Ak)) - Ak, Bk[:, i]) + Sd[i, i]) for x in om])
            assert np.allclose(sens, hp(1j * om), rtol=1e-9)


def test_closed_loop_matches_the_tuning_module(mid):
    """close() (with every tension, the pose and the strokes as outputs) against LoopPlant.close, the
    second formulation the gain tuning uses: the same w -> z system."""
    K = cd.LoopSetting([300.0], 5.0, 0.5).controller(6, mid.normaliser)
    p = mid.plants[0]
    cl = cd.close(p, K)
    Ak, Bk, Ck, _, _ = K
    A, B, C, D = p.loop.close(Ak, Bk, Ck, np.zeros((6, 6)))
    assert np.allclose(cl.A, A) and np.allclose(cl.B, B) and np.allclose(cl.Cz, C) and np.allclose(cl.Dz, D)
    # the loop cables' rows of the all-tension output are the measured tensions
    assert np.allclose(p.Ct[mid.loop_index], p.loop.Cy) and np.allclose(p.Dtu[mid.loop_index], p.loop.Dyu)


def test_nominal_tensions_hold_the_floor(model, mid):
    """Along the motion and at the operating point every tension is >= the floor (the CTC's allocation),
    and at the motion's start they are the structure's home prestress at that floor."""
    assert mid.motion_tensions.min() >= 100.0 - 1e-6
    home = np.array([c.prestress for c in model.cables])
    assert np.allclose(mid.plants[0].tensions, home, rtol=1e-6)


def test_a_design_over_the_stroke_limit_is_rejected(mid):
    """The preset's loop (g = 70, 5 Hz): the strokes it commands along the motion alone exceed +-60 um
    (the stations's runs saturate there), so it is not feasible; the tuned loop keeps every stroke in."""
    p = cd.predict(mid, cd.LoopSetting([70.0], 5.0, 0.0), objective="table20")
    assert p.stroke_peak_m["motion"] > 60e-6 and p.margins["stroke_noise"] < 0 and not p.feasible
    r = cd.tune_loop(mid, cd.Limits(), "table20", grid_points=4, polish=0)
    assert r.feasible
    assert max(r.prediction.stroke_peak_m.values()) <= 60e-6 * (1 + 1e-9)


def test_a_design_below_the_tension_floor_is_rejected(mid):
    """The linear pulse slackens a cable (the tension falls below 0 N): with the floor a hard constraint
    (no soft margins) the design is rejected, and the tuner reports it infeasible; lowering the floor far
    enough (-1000 N: slack allowed) makes the same design pass that margin."""
    st = cd.LoopSetting([5.0], 10.0, 0.0)
    p = cd.predict(mid, st, cd.Limits(), "table20")
    assert p.tension_min_N["pulse"] < 0 and p.margins["floor_pulse"] < 0
    hard = cd.tune_loop(mid, cd.Limits(), "table20", soft=(), grid_points=3, polish=0)
    assert not hard.feasible and "floor_pulse" in hard.prediction.binding
    loose = cd.predict(mid, st, cd.Limits(floor_N=-1000.0), "table20")
    assert loose.margins["floor_pulse"] > 0


def test_loop_tuning_against_a_brute_force_grid(mid):
    """Plain IFF (leak held at 0) over gain and high-pass: the tuner's optimum is at least as good as the
    best point of a 13 x 8 grid over the same box (every point predicted), and it is feasible."""
    r = cd.tune_loop(mid, cd.Limits(), "table20", leak=False, grid_points=5, polish=2)
    best = np.inf
    for lg in np.linspace(cd.GAIN_BOUNDS[0], cd.GAIN_BOUNDS[1], 13):
        for lh in np.linspace(*cd.HIGHPASS_BOUNDS, 8):
            p = cd.predict(mid, cd.LoopSetting([10 ** lg], 10 ** lh, 0.0), cd.Limits(), "table20", full=False)
            hard = [v for k, v in p.margins.items() if k not in cd.SOFT]
            if p.stable and min(hard) >= 0:
                best = min(best, p.cost)
    assert np.isfinite(best) and r.feasible
    assert r.prediction.cost <= best + 1e-9


def test_placement_searches_against_brute_force(model):
    """Four candidate cables, three loops: the four placements are all one swap apart, so the swap search
    must end at the exhaustive optimum; the alternating search never ends worse than it started."""

    def evaluate(cables):
        return cd.tune_loop(dc.design_data(model, cables, 100.0, HOME), cd.Limits(), "table20", grid_points=3,
                            polish=0)

    pool = [3, 7, 9, 16]
    ex = cd.exhaustive_search(evaluate, pool, 3)
    ranks = {tuple(k): tuple(cd.rank(v)) for k, v in ex.evaluated.items()}
    assert len(ranks) == 4 and tuple(cd.rank(ex.best[1])) == min(ranks.values())
    memo = dict(ex.evaluated)
    sw = cd.swap_search(lambda c: memo[tuple(sorted(c))], [3, 7, 9], pool)
    assert sw.best[0] == ex.best[0]
    alt = cd.alternating_search(lambda c: memo[tuple(sorted(c))], lambda c: [7, 9, 16], [3, 7, 9])
    assert tuple(cd.rank(alt.best[1])) <= ranks[(3, 7, 9)]


def test_design_scenario_runs_the_design(model):
    """The scenario of a design: the stacks and loops on its cables, its gain and high-pass corner, the
    prestress floor in the structure's name and in the CTC's allocation."""
    s = dc.design_scenario("manipulator-prestressed", [3, 4, 6, 9, 16, 18], cd.LoopSetting([12.0], 15.0, 0.0), 125.0)
    assert s.structure == "manipulator-prestressed:t_min=125" and s.ctc.t_min == 125.0
    assert s.controller == "ctc+siff" and s.loop.leak_hz == 0.0 and s.loop.tracking_hz == dc.TRACKING_HZ
    assert s.loop.cables == [3, 4, 6, 9, 16, 18] and s.loop.gains == [12.0] and s.sensor.highpass_hz == 15.0
    m = scenario_model(s)
    assert [k + 1 for k, c in enumerate(m.cables) if c.actuation == "piezo"] == [3, 4, 6, 9, 16, 18]
    assert min(c.prestress for c in m.cables) == pytest.approx(125.0)


def test_noise_power_matches_the_tuning_module(mid):
    """The stationary mean power the loop takes out under Table 19's noise, against
    tensdrake.control.tuning.energy (a second formulation, on the same loop plant and controller)."""
    st = cd.LoopSetting([30.0], 6.0, 0.0)
    K = st.controller(6, mid.normaliser)
    p = mid.plants[0]
    cl = cd.close(p, K)
    W = np.diag([0.02 if str(n).startswith("w1") else 1e-12 for n in p.loop.w])
    X = cd._covariance(cl, W)
    ours = cd._mean_power(cl, X, mid.loop_index)
    problem = tuning.Problem([p.loop], [0.5], mid.normaliser, np.ones(6))
    Ak, Bk, Ck, _, _ = K
    theirs = tuning.energy(problem, (Ak, Bk, Ck, np.zeros((6, 6))))[0]["total_power_W"]
    assert ours == pytest.approx(theirs, rel=1e-9)


@pytest.mark.parametrize("args, why", [(["--n", "0"], "--n"), (["--seeds", "0"], "--seeds"),
                                       (["--workers", "2", "--scheduler", "tcp://x:1"], "not both"),
                                       (["--floors", ""], "--floors")])
def test_codesign_cli_bad_input_is_one_line(tmp_path, capsys, args, why):
    assert main(["codesign", "manipulator-prestressed", "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert why in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_physical_codesign_preset_is_the_commands_scenario():
    """The preset ``physical-codesign`` is the scenario ``tensdrake codesign manipulator-prestressed`` wrote
    for its design (docs: the prestressable manipulator): built again by the command's own writer
    (design_scenario) from the preset's cables, gains, high-pass, leak and prestress floor, it is the same
    scenario (compared as typed YAML: Drake's configs have no value equality). Not a re-run: the search is pinned by the
    figures the page gives with the command that measures them."""
    s = load_scenario("physical-codesign")
    floor = s.ctc.t_min
    name = "manipulator-prestressed" if floor == catalog.PRESTRESSED_T_MIN else f"manipulator-prestressed:t_min={floor:g}"
    assert s.structure == name and s.controller == "ctc+siff" and s.piezo_cables == s.loop.cables
    setting = cd.LoopSetting(s.loop.gains, s.sensor.highpass_hz, s.loop.leak_hz, s.sensor.highpass_zeta)
    again = dc.design_scenario("manipulator-prestressed", s.loop.cables, setting, floor)
    assert save_scenario(s, None) == save_scenario(again, None)
    assert preset_path("physical-codesign").read_text().lstrip().startswith("#")   # says how it was made
    # the limits the design was searched under are the station's
    physical = load_scenario("physical")
    assert s.piezo == physical.piezo and s.sensor.range_N == physical.sensor.range_N
    assert s.plant.time_step == physical.plant.time_step and s.duration == physical.duration


def test_binding_names_a_slack_the_loop_does_not_cause():
    """The co-design's reasons: a cable slack the CTC alone reaches too is reported as the disturbance's
    (the station's open-loop runs), and not when the CTC alone stays taut."""
    lin = {"best": {"prediction": {"margins": {"stroke_noise": 0.5}}},
           "tradeoff": {"stroke_limit": [], "loop_without_motion_tensions": {}, "prestress_floor": []}}

    def runs(ctc_N, loop_N):
        return {"min_tension_N": [98.0, 95.0, ctc_N, loop_N],
                "runs": ["ctc none seed 0", "ctc+siff none seed 0", "ctc pulse seed 0", "ctc+siff pulse seed 0"]}

    slack = dc.binding_reason(lin, {}, {"pulse": runs(0.0, 0.0)})
    assert any("without the loop too" in r and "0.0 N under the pulse" in r for r in slack)
    taut = dc.binding_reason(lin, {}, {"pulse": runs(40.0, 0.0)})
    assert not any("without the loop" in r for r in taut)
