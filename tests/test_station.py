"""The chapter-8 station: scenario files, the CTC law against inverse dynamics, tracking, bad settings."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tensdrake import cable_law, catalog
from tensdrake.diagrams.experiments.run import run, run_to
from tensdrake.diagrams.inverse_dynamics import InverseDynamics
from tensdrake.diagrams.scenario import CtcConfig, IffLoop, Scenario, ScenarioError, load_scenario, preset_names, save_scenario, with_disturbance
from tensdrake.diagrams.station import build_station
from tensdrake.systems.actuators.piezo import PiezoConfig
from tensdrake.systems.sensors.force import ForceSensorConfig
from tensdrake.trajectory import ReferenceMotion

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

THESIS_CTC_CABLES = [1, 2, 3, 4, 5, 6, 13, 14, 15, 16, 17, 18]


def test_scenario_round_trips_through_typed_yaml(tmp_path):
    s = Scenario(controller="ctc+iff", duration=0.25, ctc=CtcConfig(kp=200.0, cables=[1, 2], sample_period=5e-4),
                 loop=IffLoop(gains=[1.0, 2.0]), sensor=ForceSensorConfig(highpass_hz=3.0, noise_rms_N=0.1),
                 piezo=PiezoConfig(half_range=3e-5), seed=7, note="a test")
    path = tmp_path / "s.yaml"
    save_scenario(s, path)
    assert save_scenario(load_scenario(str(path)), None) == save_scenario(s, None)
    path.write_text(path.read_text() + "no_such_setting: 1\n")
    with pytest.raises(ScenarioError, match="no_such_setting"):
        load_scenario(str(path))


def test_presets_load():
    assert {"thesis", "thesis-ctc", "thesis-ctc-unlimited", "physical"} <= set(preset_names())
    # the author's set-up: the CTC's history of all 18 rest lengths replayed, IFF in series, no stroke limit
    thesis = load_scenario("thesis")
    assert thesis.bilateral and thesis.loop.gains == [70.0] and thesis.sensor.highpass_hz == 5.0
    assert thesis.sensor.highpass_zeta == 1.0 and thesis.controller == "ctc+iff" and thesis.piezo.half_range == 0.0
    assert thesis.ctc.replay and thesis.ctc.cables == [] and thesis.ctc.drive_loop_cables
    assert thesis.loop.cables == [7, 8, 9, 10, 11, 12] and thesis.ctc.kp == 300.0
    # the CTC in feedback on the 12 spool cables, with the piezo's +-60 um; the unlimited one the same without
    ctc = load_scenario("thesis-ctc")
    assert not ctc.ctc.replay and ctc.ctc.cables == THESIS_CTC_CABLES and ctc.piezo.half_range == 60e-6
    unlimited = load_scenario("thesis-ctc-unlimited")
    assert unlimited.piezo.half_range == 0.0
    assert save_scenario(replace(unlimited, piezo=ctc.piezo, note=ctc.note), None) == save_scenario(ctc, None)
    physical = load_scenario("physical")
    assert not physical.bilateral and physical.piezo.half_range == 60e-6 and physical.sensor.range_N == 444.8
    assert physical.structure == "manipulator-prestressed" and physical.ctc.t_min > 0


@pytest.fixture(scope="module")
def ctc_station():
    return build_station(Scenario(controller="ctc", duration=0.7, ctc=CtcConfig(cables=THESIS_CTC_CABLES)))


def test_ctc_law_equals_inverse_dynamics_on_the_reference():
    """Independent truth: tensdrake.diagrams.inverse_dynamics (complex-step Jacobian, its own plant). With every
    cable driven, measured inversion and the state on the reference, the law's rest lengths are the
    inverse-dynamics rest lengths (unique: the Jacobian is square). Tolerance 1e-9 m: two Jacobians that
    agree to round-off, and a fixed point converged to 1e-15."""
    m = catalog.load("manipulator")
    st = build_station(Scenario(controller="ctc", duration=0.1, ctc=CtcConfig(invert_at="measured", sample_period=0.0)),
                       model=m)
    ctc, mp = st.ctc, st.model_plant
    inv, motion = InverseDynamics(m), ReferenceMotion(m)
    for t in (0.62, 0.93):
        s_ = motion.state(t)
        v, vdot = inv.velocities(s_.q, s_.v, s_.a)
        L0, _ = inv.rest_lengths(s_.q, v, vdot)
        x = np.r_[mp.q_to_plant(s_.q), mp.v_to_plant(v)]
        z = np.zeros(len(m.cables))
        rl, _, al = ctc.law(x, s_.q, v, vdot, z, z, np.zeros(len(v)))
        assert al.held and np.abs(rl - L0).max() < 1e-9


def test_ctc_tracks_the_reference_without_disturbances(ctc_station):
    """The thesis's CTC (Kp = 300, 12 spool cables, 1 kHz, spool rate held) on 0.2 s of the motion: the
    platform stays within 0.1 mm and 0.02 deg of the reference (measured 0.03 mm, 0.004 deg; the
    thesis's Figs. 54-55 are plots without printed values). Without CTC the same rest lengths held
    constant leave the platform at home: the error is then the motion itself (centimetres)."""
    r = run(ctc_station, progress=False)
    s = r.summary
    assert s["sim_time_s"] == pytest.approx(0.7)
    assert s["max_tracking_error_m"] < 1e-4 and s["max_tracking_error_deg"] < 0.02
    assert s["ctc"]["cables"] == THESIS_CTC_CABLES
    moved = np.abs(r.series["q_reference"][-1] - r.series["q_reference"][0]).max()
    assert moved > 0.01       # the reference did move (rad): the test is not at rest
    assert len(r.t) == pytest.approx(0.7 / 1e-3 + 1, abs=1)


def test_replay_applies_the_law_along_the_reference_open_loop():
    st = build_station(Scenario(controller="ctc", duration=0.6, ctc=CtcConfig(replay=True)))
    r = run(st, progress=False)
    # every cable driven, no feedback: the open-loop history tracks, less tightly than the loop
    assert r.summary["max_tracking_error_m"] < 2e-3
    assert "replay" in " ".join(r.summary["notes"])


@pytest.mark.parametrize("change, what", [
    (dict(controller="pid"), "controller 'pid'"),
    (dict(duration=-1.0), "duration"),
    (dict(ctc=CtcConfig(kp=-1.0)), "CTC gain kp"),
    (dict(ctc=CtcConfig(sample_period=-1e-3)), "CTC sample period"),
    (dict(ctc=CtcConfig(ki=1.0, sample_period=0.0)), "Ki > 0 needs a sample period"),
    (dict(controller="ctc", ctc=CtcConfig(cables=[0, 19])), "CTC cables"),
    (dict(controller="ctc", ctc=CtcConfig(hold="ramp")), "CTC hold"),
    (dict(controller="ctc+iff", ctc=CtcConfig(cables=[7, 1])), "driven by both"),
    (dict(controller="iff", loop=IffLoop(cables=[1, 7])), "cable 1 of manipulator is not a piezo cable"),
    (dict(controller="iff", loop=IffLoop(cables=[7, 7])), "twice"),
    (dict(controller="iff", loop=IffLoop(gains=[-70.0])), "gains"),
    (dict(controller="iff", loop=IffLoop(gains=[1.0, 2.0])), "give one, or one per loop"),
    (dict(controller="iff", loop=IffLoop(convention="magic")), "convention"),
    (dict(sensor=ForceSensorConfig(highpass_hz=-5.0)), "highpass_hz"),
    (dict(sensor=ForceSensorConfig(range_N=-1.0)), "range_N"),
    (dict(sensor=ForceSensorConfig(highpass_zeta=0.0)), "highpass_zeta"),
    (dict(piezo=PiezoConfig(half_range=-6e-5)), "half_range"),
    (dict(piezo=PiezoConfig(bandwidth_hz=math.nan)), "bandwidth_hz"),
    (dict(piezo_cables=[3, 3]), "piezo_cables"),
    (dict(piezo_cables=[1.5]), "piezo_cables"),
])
def test_bad_settings_are_named_in_one_line(change, what):
    with pytest.raises(ScenarioError) as e:
        build_station(Scenario(**{"duration": 0.01, **change}))
    msg = str(e.value)
    assert what in msg and "\n" not in msg


def test_run_to_checks_the_folder_before_running(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    st = build_station(Scenario(duration=0.01))
    with pytest.raises(ValueError, match="is a file"):
        run_to(st, blocker / "out", progress=False)
    summary = run_to(st, tmp_path / "out", progress=False)
    assert (tmp_path / "out" / "summary.json").exists() and summary["sim_time_s"] == pytest.approx(0.01)


def test_base_motion_moves_the_base_under_the_ctc():
    """The thesis's base noise (Table 19) through tensdrake.systems.disturbances' driven base, with the CTC (its
    base rows left to the servo): the base moves (tens of um), the run stays on the reference to well
    within a millimetre over 0.15 s, and the logged base pose is the commanded one."""
    s = with_disturbance(Scenario(controller="ctc", duration=0.15, ctc=CtcConfig(cables=THESIS_CTC_CABLES)), "base")
    r = run(build_station(s), progress=False)
    base = r.series["base_pose"]
    assert np.abs(base).max() > 1e-6 and "prescribed by a stiff velocity servo" in " ".join(r.summary["notes"])
    assert r.summary["max_tracking_error_m"] < 1e-3


def test_ctc_compensating_the_loop_strokes_takes_over_what_twelve_cables_can():
    """``loop_strokes: compensated``: the CTC (inverting at the reference) counts the loop cables' strokes
    in their tensions, so the driven cables take over what the strokes change. Truth: the generalised
    force all 18 cables deliver at the reference state, J^T t, with the force law evaluated outside the
    controller. Without strokes both settings give the same rest lengths (exactly). With strokes on
    cables 7-12 the ignoring law's force is off by the strokes' whole J_u^T dt_u; the compensating one
    by the part of it outside the span of the 12 driven cables' directions, (I - P) J_u^T dt_u with P
    the projector onto range(J_d^T) (least squares), to 1e-6 relative (round-off of the solves). That
    part is most of it here (measured: 69 -> 47 N): the mid cables act on the motions the spool cables
    cannot reach, which is why compensating the strokes does not prevent the collapse of preset
    thesis-ctc-unlimited."""
    m = catalog.load("manipulator")
    laws = {k: build_station(Scenario(controller="ctc+iff", duration=0.1,
                                      ctc=CtcConfig(sample_period=0.0, loop_strokes=k)), model=m).ctc
            for k in ("ignored", "compensated")}
    inv, motion = InverseDynamics(m), ReferenceMotion(m)
    s_ = motion.state(0.93)
    v, vdot = inv.velocities(s_.q, s_.v, s_.a)
    mp = build_station(Scenario(controller="ctc", duration=0.1), model=m).model_plant
    x = np.r_[mp.q_to_plant(s_.q), mp.v_to_plant(v)]
    n = len(m.cables)
    strokes, rates = np.zeros(n), np.zeros(n)
    strokes[6:12] = 50e-6 * np.array([1, -1, 1, -1, 1, -1])
    k_s, b_s, l_a00, c_a = cable_law.cable_parameters(m)

    def delivered(ctc, d):
        rl = ctc.law(x, s_.q, v, vdot, d, rates, np.zeros(len(v)))[0]
        L, L_dot, Jv = ctc.jac(ctc._ctx, x[len(s_.q):])
        t = cable_law.tension(L, L_dot, rl, d, rates, k_s, b_s, l_a00, c_a, bilateral=True)
        return rl, Jv.T @ t, Jv, L, L_dot

    z = np.zeros(n)
    rl_i0, f0, Jv, L, L_dot = delivered(laws["ignored"], z)
    assert np.array_equal(rl_i0, delivered(laws["compensated"], z)[0])
    u, d = np.arange(6, 12), np.r_[0:6, 12:18]
    args = (L[u], L_dot[u], rl_i0[u])
    dt_u = (cable_law.tension(*args, strokes[u], rates[u], k_s[u], b_s[u], l_a00[u], c_a[u], bilateral=True)
            - cable_law.tension(*args, z[u], rates[u], k_s[u], b_s[u], l_a00[u], c_a[u], bilateral=True))
    push = Jv[u].T @ dt_u
    Jd = Jv[d].T
    outside = push - Jd @ np.linalg.lstsq(Jd, push, rcond=None)[0]
    f_ign = delivered(laws["ignored"], strokes)[1]
    f_comp = delivered(laws["compensated"], strokes)[1]
    assert np.linalg.norm(f_ign - f0 - push) < 1e-6 * np.linalg.norm(push)
    assert np.linalg.norm(f_comp - f0 - outside) < 1e-6 * np.linalg.norm(push)
    assert 0.1 * np.linalg.norm(push) < np.linalg.norm(outside) < np.linalg.norm(push)
    with pytest.raises(ScenarioError, match="loop_strokes"):
        build_station(Scenario(controller="ctc+iff", duration=0.1, ctc=CtcConfig(loop_strokes="sometimes")), model=m)


def test_piezo_stacks_moved_to_a_placement_hold_the_home_and_close_the_loops_there():
    """scenario.piezo_cables (IFF on a placement, README): the physical preset with its stacks on DEGC's
    cables sits at home under CTC + IFF (the motion starts at 0.5 s): every cable keeps its home tension
    (eq. 9.30 with the moved stack; 0.01 N, what the loops settle in 50 ms) and the loops are there."""
    degc = [3, 4, 6, 9, 16, 18]
    s = load_scenario("physical")
    s = replace(s, duration=0.05, piezo_cables=degc, loop=replace(s.loop, cables=degc))
    station = build_station(s)
    assert station.loop_cables == degc
    assert [k + 1 for k, c in enumerate(station.model.cables) if c.actuation == "piezo"] == degc
    r = run(station, progress=False)
    home = np.array([c.prestress for c in station.model.cables])
    assert np.abs(np.asarray(r.series["tensions"]) - home).max() < 0.01
    assert r.summary["max_tracking_error_m"] < 1e-6
