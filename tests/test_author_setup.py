"""The thesis's ch. 8.3 set-up as its author ran it (preset ``thesis``): the CTC's rest-length history of all
18 cables replayed open loop, the IFF strokes of cables 7-12 in series with it, no stroke limit; and Table
20's post-processing (one shared undisturbed run, the windows). Each pinned against an independent truth."""

from dataclasses import replace

import numpy as np
import pytest

from tensdrake import catalog
from tensdrake.diagrams.experiments import attenuation as at
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.inverse_dynamics import InverseDynamics
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.trajectory import ReferenceMotion


def test_the_replay_is_every_cables_inverse_dynamics_rest_length_along_the_reference():
    """Independent truth: tensdrake.diagrams.inverse_dynamics (its own plant and Jacobian) along the
    reference motion. The history the preset replays is, at its grid times, the rest lengths that make
    the cables produce the reference's accelerations, for all 18 cables (the loop cables' too: they move
    by up to 42 um along the motion, cable 9 at t = 1.0 s, the order of the IFF strokes; a history of 12
    would hold them at home). Tolerance 1e-8 m: the law's fixed point and the inverse dynamics agree to
    round-off (1e-9 m in tests/test_station.py), the grid times are exact."""
    s = replace(load_scenario("thesis"), duration=1.0)
    st = build_station(s)
    assert st.ctc_cables == list(range(1, 19))
    src = st.diagram.GetSubsystemByName("ctc_replay")
    ctx = src.CreateDefaultContext()
    m = catalog.load("manipulator")
    inv, motion = InverseDynamics(m), ReferenceMotion(m)
    moved = []
    for t in (0.0, 0.62, 1.0):
        ctx.SetTime(t)
        replayed = src.get_output_port().Eval(ctx)
        st_ = motion.state(t)
        v, vdot = inv.velocities(st_.q, st_.v, st_.a)
        L0, _ = inv.rest_lengths(st_.q, v, vdot)
        assert np.abs(replayed - L0).max() < 1e-8
        moved.append(L0)
    loop = np.array(s.loop.cables) - 1
    assert np.abs(moved[2][loop] - moved[0][loop]).max() > 30e-6     # the loop cables' rest lengths move too


def test_the_strokes_act_in_series_with_the_replay_and_the_state_is_not_fed_back():
    """The IFF strokes reach the cables (in series with the replayed rest lengths), the CTC is not in the
    loop (no CTC system in the diagram), and the replay is the same with and without the IFF: the open
    and the closed loop share their rest-length history, as the author's runs did."""
    s = replace(load_scenario("thesis"), duration=0.05)
    closed = build_station(s)
    opened = build_station(replace(s, controller="ctc"))
    names = {sys.get_name() for sys in closed.diagram.GetSystems()}
    assert "ctc_replay" in names and "ctc" not in names
    a, b = (x.diagram.GetSubsystemByName("ctc_replay") for x in (closed, opened))
    ca, cb = a.CreateDefaultContext(), b.CreateDefaultContext()
    for t in (0.0, 0.031):
        ca.SetTime(t)
        cb.SetTime(t)
        assert np.array_equal(a.get_output_port().Eval(ca), b.get_output_port().Eval(cb))
    assert closed.loop_cables == [7, 8, 9, 10, 11, 12] and closed.scenario.piezo.half_range == 0.0


def test_the_authors_setup_holds_the_whole_motion_at_g70_without_a_stroke_limit():
    """The thesis's g = 70 behind the 5 Hz high-pass, strokes unlimited, on the replayed history: the run
    holds the reference over the whole 1.5 s (measured 0.63 mm, 0.11 deg; the CTC alone 0.012 mm). The
    same loop with the CTC in feedback on 12 cables (preset thesis-ctc-unlimited) collapses at the fold
    (tests/test_collapse.py): the collapse belongs to that set-up, not to the thesis's."""
    r = run(build_station(load_scenario("thesis")), progress=False)
    assert r.summary["complete"] and r.summary.get("stopped") is None
    assert r.summary["max_tracking_error_m"] < 2e-3 and r.summary["max_tracking_error_deg"] < 0.5
    assert np.abs(r.series["commanded_strokes"]).max() > 60e-6      # beyond the piezo's range: unlimited


# --------------------------------------------------------------------------------------------------
# Table 20's post-processing (signal_postproc.m, signal_postproc_f.m)
# --------------------------------------------------------------------------------------------------

def _runs(t, open0, closed0, open_d, closed_d):
    return [{"signals": {w: x[:, None] * np.ones(3) for w in at.SIGNALS}} for x in (open0, closed0, open_d, closed_d)]


def test_one_shared_undisturbed_run_against_each_loops_own():
    """The author subtracts one undisturbed run from both loops; ours (per-loop) each loop's own. With
    undisturbed runs that differ by a slow offset d (the IFF's own answer to the motion) and disturbed
    runs = own undisturbed + n_open / n_closed, per-loop gives 1 - |n_c|^2/|n_o|^2, shared (the open
    loop's run) 1 - (|n_c|^2 + |d|^2)/|n_o|^2 (n, d orthogonal over whole periods), shared-closed
    1 - |n_c|^2/(|n_o|^2 + |d|^2)."""
    t = np.linspace(0.0, 1.0, 20001)
    n_o, n_c, d = 2 * np.sin(2 * np.pi * 40 * t), np.sin(2 * np.pi * 40 * t), np.cos(2 * np.pi * 3 * t)
    o0, c0 = np.zeros_like(t), d
    r = _runs(t, o0, c0, o0 + n_o, c0 + n_c)
    sig = [x["signals"] for x in r]
    table = {conv: at.table20(sig[2], sig[3], *at.reference_runs(conv, sig[0], sig[1]), t, 0.0)
             for conv in at.REFERENCES}
    po, pc, pd = 2.0, 0.5, 0.5
    assert table["per-loop"]["x"]["u"] == pytest.approx(100 * (1 - pc / po), rel=1e-6)
    assert table["shared"]["y"]["phi"] == pytest.approx(100 * (1 - (pc + pd) / po), rel=1e-3)
    assert table["shared-closed"]["z"]["phi_dot"] == pytest.approx(100 * (1 - pc / (po + pd)), rel=1e-3)
    with pytest.raises(at.ExperimentError, match="reference must be one of"):
        at.reference_runs("mine", None, None)


def test_the_windows_are_the_authors():
    """Noise: his logs keep t > 0.5 s (the motion; the noise has acted since 0.1 s), ``onset`` from 0.1 s.
    Pulse: after t = 0.5 + 35/148 s, the falling edge of 148 N x 0.2365 s from 0.5 s, either way."""
    noise = at.Case("thesis", "ctc+iff", "noise", 0, None, 1.5)
    pulse = at.Case("thesis", "ctc+iff", "pulse", 0, None, 1.5)
    assert at.window_start(noise) == 0.5 and at.window_start(noise, "onset") == pytest.approx(0.1)
    assert at.window_start(pulse) == pytest.approx(0.5 + 35 / 148, abs=2e-5)
    assert at.window_start(pulse, "onset") == at.window_start(pulse)
    with pytest.raises(at.ExperimentError, match="window must be one of"):
        at.window_start(noise, "mine")


def test_phi_read_as_the_authors_yaw_pitch_roll_columns():
    table = {a: {"phi": v} for a, v in zip(at.AXES, (1.0, 2.0, 3.0))}
    assert at.phi_as_yaw_pitch_roll(table) == {"x": 3.0, "y": 2.0, "z": 1.0}


@pytest.mark.parametrize("direction, force, torque", [
    ("x", [148.0, 0, 0], [0, 0, 0]), ("z", [0, 0, 148.0], [0, 0, 0]),
    ("all-six", [148.0] * 3, [148.0] * 3)])
def test_the_pulse_directions(direction, force, torque):
    """+x (ours), or the author's scalar pulse expanded onto all six wrench channels (148 N, 148 N m)."""
    s = at.scenario_of(at.Case("thesis", "ctc+iff", "pulse", pulse_direction=direction))
    p = s.top_wrench.pulse
    d = np.asarray(p.direction, float)
    assert np.allclose(p.amplitude * d / np.linalg.norm(d), force) and np.allclose(p.torque, torque)
    assert (p.start, p.duration) == (0.5, 0.2365)
    with pytest.raises(at.ExperimentError, match="pulse direction"):
        at.cases("pulse", "thesis", None, 1, pulse_direction="up")
