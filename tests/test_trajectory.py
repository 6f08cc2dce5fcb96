"""The chapter-8 reference trajectory, its kinematics, the Drake source system and `tensdrake trajectory`.

Truths used: the closed-form length profile; the inverse map q -> lengths (round trips); finite
differences in time of the Newton solutions; Drake's RollPitchYaw and scipy's rotation log for the
platform orientation and angular velocity; rigid struts; the symmetry and periodicity of the cosine.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RollPitchYaw, RotationMatrix
from scipy.spatial.transform import Rotation

from tensdrake import catalog
from tensdrake.cli import main
from tensdrake.diagrams.trajectory_loads import default_motion, reference_motion
from tensdrake.kinematics import Kinematics
from tensdrake.systems.trajectory_source import ReferenceTrajectorySource, build_tables, interpolation_error
from tensdrake.trajectory import JointMotion, ReferenceMotion, ReferenceTrajectory, TrajectoryError

pytestmark = pytest.mark.slow   # a long module: make test-fast leaves it out

# times inside the motion, away from t0 and t_end (where the acceleration jumps), including the peak
INSIDE = (0.63, 0.81, 1.0, 1.17, 1.41)


@pytest.fixture(scope="module")
def model():
    return catalog.load("manipulator")


@pytest.fixture(scope="module")
def motion(model):
    return ReferenceMotion(model)


@pytest.fixture(scope="module")
def source(motion):
    return ReferenceTrajectorySource(motion)


def five_point(f, t, h):
    """First and second derivatives by 5-point central differences (errors h^4 f^(5)/30, h^4 f^(6)/90)."""
    fm2, fm1, f0, fp1, fp2 = (f(t + k * h) for k in (-2, -1, 0, 1, 2))
    d1 = (fm2 - 8 * fm1 + 8 * fp1 - fp2) / (12 * h)
    d2 = (-fm2 + 16 * fm1 - 30 * f0 + 16 * fp1 - fp2) / (12 * h * h)
    return d1, d2


# --------------------------------------------------------------------------------------------------
# The length profile
# --------------------------------------------------------------------------------------------------

def test_reference_values_and_home_lengths(model):
    tr = ReferenceTrajectory.from_reference()
    assert tr.n_cables == 18 and tr.t0 == 0.5 and tr.t_end == 1.5
    assert tr.period == pytest.approx(1.0, rel=1e-15)
    assert np.all(tr.amp[6:12] == 0)
    # the reference file's l_b are the home-pose cable lengths (printed with 15 digits)
    assert np.max(np.abs(tr.home_length_mismatch(model))) < 1e-12


def test_lengths_closed_form_and_derivatives():
    tr = ReferenceTrajectory.from_reference()
    l, ld, ldd = tr.lengths(0.2)
    assert np.array_equal(l, tr.l_b) and not ld.any() and not ldd.any()
    np.testing.assert_allclose(tr.lengths(1.0)[0], tr.l_b + tr.amp, atol=1e-15)      # peak at t0 + T/2
    np.testing.assert_allclose(tr.lengths(1.5)[0], tr.l_b, atol=1e-15)
    assert not tr.lengths(2.0)[1].any()                                                # held after t_end
    for t in INSIDE:
        d1, d2 = five_point(lambda s: tr.lengths(s)[0], t, 1e-3)
        # h^4 (2 pi)^5 amp / 60 ~ 1e-12 truncation; rounding 1e-16 / h^2 ~ 1e-10
        np.testing.assert_allclose(tr.lengths(t)[1], d1, atol=1e-10)
        np.testing.assert_allclose(tr.lengths(t)[2], d2, atol=1e-8)


def test_fold_time_has_the_same_lengths():
    tr = ReferenceTrajectory.from_reference(t_end=None)
    for t in (0.7, 1.3, 2.2, 7.91):
        np.testing.assert_allclose(tr.lengths(tr.path_time(t))[0], tr.lengths(t)[0], atol=1e-14)
        assert tr.t0 <= tr.path_time(t) <= tr.t0 + tr.period / 2


def test_trajectory_parameters_are_checked():
    with pytest.raises(TrajectoryError, match="t_end"):
        ReferenceTrajectory.from_reference(t_end=0.4)
    with pytest.raises(TrajectoryError, match="om"):
        ReferenceTrajectory.from_reference(om=[-1.0])
    with pytest.raises(TrajectoryError, match="amp: 3 values for 18"):
        ReferenceTrajectory.from_reference(amp=[0.1, 0.2, 0.3])
    with pytest.raises(TrajectoryError, match="unknown trajectory parameter"):
        ReferenceTrajectory.from_reference(omega=1.0)
    with pytest.raises(TrajectoryError, match="time nan"):
        ReferenceTrajectory.from_reference().lengths(float("nan"))
    # overrides work: a slower cycle peaks later
    slow = ReferenceTrajectory.from_reference(period=2.0, t_end=2.5)
    np.testing.assert_allclose(slow.lengths(1.5)[0], slow.l_b + slow.amp, atol=1e-15)


# --------------------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------------------

def test_round_trip_on_random_poses_near_home(motion):
    fk = motion.fk
    rng = np.random.default_rng(8)
    scale = np.r_[np.full(3, 0.05), np.full(3, 0.01), np.full(12, 0.05)]      # rad, m, rad
    for _ in range(5):
        q_true = fk.kin.q0 + scale * rng.uniform(-1, 1, 18)
        sol = fk.solve(fk.lengths(q_true))
        # Newton stops at 1e-12 m; / smallest singular value ~0.07 -> ~1.5e-11 in q
        np.testing.assert_allclose(sol.q, q_true, atol=1e-10)
        assert sol.residual <= 1e-12
        v = rng.normal(size=18)
        a = rng.normal(size=18)
        v2, a2 = fk.rates(sol.q, fk.length_rates(q_true, v), fk.length_accelerations(q_true, v, a))
        np.testing.assert_allclose(v2, v, atol=1e-9)
        np.testing.assert_allclose(a2, a, atol=1e-7)


def test_jdot_v_against_finite_differences_of_the_jacobian(motion):
    fk = motion.fk
    s = motion.state(0.8)
    g = lambda e: fk.length_rates(s.q + e * s.v, s.v)          # J(q + e v) v, exact per e (complex step)
    d1, _ = five_point(g, 0.0, 1e-3)
    # 5-point truncation ~1e-12 * |f^(5)|; complex-step second derivative O(h^4) + eps/h ~ 1e-12
    np.testing.assert_allclose(fk.jdot_v(s.q, s.v), d1, atol=1e-8)


def test_home_before_the_motion(motion):
    q0 = motion.fk.kin.q0
    for t in (0.0, 0.25, 0.5):
        s = motion.state(t)
        np.testing.assert_allclose(s.q, q0, atol=1e-9)
        assert not s.v.any() and not s.a.any()
    # Newton genuinely finds home from elsewhere: l_b from a perturbed start
    rng = np.random.default_rng(3)
    sol = motion.fk.solve(motion.trajectory.l_b, q0 + 0.03 * rng.uniform(-1, 1, 18))
    np.testing.assert_allclose(sol.q, q0, atol=1e-9)


def test_rates_against_finite_differences_of_the_newton_solutions(motion):
    h = 1e-3
    for t in INSIDE:
        s = motion.state(t)
        d1, d2 = five_point(lambda x: motion.pose(x)[0], t, h)
        # q is solved to ~1e-11: rounding ~1e-11/h = 1e-8 (v), 1e-11/h^2 = 1e-5 (a); truncation h^4 q^(5)/30
        # grows near the peak (fold of the length map): measured max 3e-7 (v), 2e-5 (a)
        np.testing.assert_allclose(s.v, d1, atol=2e-6, err_msg=f"t = {t}")
        np.testing.assert_allclose(s.a, d2, atol=2e-4, err_msg=f"t = {t}")


def test_platform_pose_and_velocities(motion):
    kin = motion.fk.kin
    b = kin.body_names.index("upper")
    rot = lambda t: kin.body_poses(motion.pose(t)[0])[0][b]
    h = 1e-3
    for t in INSIDE:
        s = motion.state(t)
        R, p = (x[b] for x in kin.body_poses(s.q))
        np.testing.assert_allclose(s.position, p, atol=0)
        # Drake's RollPitchYaw: R = Rz(yaw) Ry(pitch) Rx(roll)
        rpy = RollPitchYaw(RotationMatrix(R)).vector()
        np.testing.assert_allclose(s.euler_zyx_deg, np.degrees(rpy[::-1]), atol=1e-10)
        dp, ddp = five_point(lambda x: kin.body_poses(motion.pose(x)[0])[1][b], t, h)
        np.testing.assert_allclose(s.velocity, dp, atol=2e-6)
        np.testing.assert_allclose(s.acceleration, ddp, atol=2e-4)
        # angular velocity in world: rotation vector of R(t + h) R(t - h)^T over 2h (error h^2 |w_ddot|)
        w_fd = Rotation.from_matrix(rot(t + 1e-4) @ rot(t - 1e-4).T).as_rotvec() / 2e-4
        np.testing.assert_allclose(s.angular_velocity, w_fd, atol=1e-5)
        # angular acceleration: 5-point derivative of the (exact) angular velocities; the peak's fold makes
        # the truncation h^4 w^(5)/30 reach 1e-4 at h = 1e-3, so h = 3e-4 (measured 1e-6 there)
        dw, _ = five_point(lambda x: motion.state(x).angular_velocity, t, 3e-4)
        np.testing.assert_allclose(s.angular_acceleration, dw, atol=1e-5)


def test_nodes_keep_struts_rigid_and_cables_at_their_commanded_lengths(motion, model):
    struts = model.strut_node_indices()
    cables = model.cable_node_indices()
    for t in (0.0,) + INSIDE:
        x = motion.node_positions(t)
        np.testing.assert_allclose(np.linalg.norm(x[struts[:, 1]] - x[struts[:, 0]], axis=1), 0.36, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(x[cables[:, 1]] - x[cables[:, 0]], axis=1),
                                   motion.trajectory.lengths(t)[0], atol=1e-11)


def test_cycle_returns_to_home_following_the_branch(model, motion):
    """Continuation through the whole cycle (no fold) comes back to home and agrees with the folded path."""
    unfolded = ReferenceMotion(model, fold=False)
    times = np.linspace(0.5, 1.5, 51)
    s = unfolded.sample(times)
    np.testing.assert_allclose(s.q[-1], s.q[0], atol=1e-9)                       # q(1.5) == q(0.5)
    np.testing.assert_allclose(s.q, motion.sample(times).q, atol=1e-9)
    # symmetric about the peak, rates antisymmetric
    np.testing.assert_allclose(s.q, s.q[::-1], atol=1e-9)
    np.testing.assert_allclose(s.v, -s.v[::-1], atol=1e-8)


def test_the_motion_is_a_sensible_bending(motion, model):
    s = motion.sample(np.linspace(0.5, 1.5, 41))
    home = s.position[0]
    d = s.position - home
    # the top platform leans sideways (about 0.34 m at the peak) and turns by some 25 deg, no flips
    lateral = np.linalg.norm(d[:, :2], axis=1)
    assert 0.2 < lateral.max() < 0.5 and abs(d[:, 2]).max() < 0.05
    assert np.all(np.abs(s.euler_zyx_deg) < 45)
    assert np.argmax(lateral) == 20                                                # largest at the peak t = 1 s
    # nothing dips below the lower platform; the cable Jacobian stays invertible
    for t in (0.75, 1.0):
        assert motion.node_positions(t)[:, 2].min() > 0.03
    sv = np.linalg.svd(motion.fk.kin.cable_jacobian(motion.pose(1.0)[0]), compute_uv=False)
    assert sv[-1] > 0.01


def test_bad_kinematics_input_is_refused(motion, model):
    fk = motion.fk
    tr = motion.trajectory
    with pytest.raises(TrajectoryError, match="expected 18 values"):
        fk.solve(tr.l_b[:17])
    with pytest.raises(TrajectoryError, match="finite and positive"):
        fk.solve(np.r_[tr.l_b[:17], -0.1])
    with pytest.raises(TrajectoryError, match="not reachable"):
        fk.solve(tr.l_b + 1.2 * tr.amp)                   # beyond the fold just past the peak
    with pytest.raises(TrajectoryError, match="not reachable"):
        fk.solve(3 * tr.l_b)
    with pytest.raises(TrajectoryError, match="expected 18 values"):
        fk.lengths(np.zeros(5))
    with pytest.raises(TrajectoryError, match="not reachable"):
        ReferenceMotion(model, ReferenceTrajectory.from_reference(amp=1.2 * tr.amp)).state(1.0)
    with pytest.raises(TrajectoryError, match="does not start where"):
        ReferenceMotion(model, ReferenceTrajectory.from_reference(l_b=1.01 * tr.l_b))
    with pytest.raises(TrajectoryError, match="15 cables"):
        ReferenceMotion(catalog.load("tower"))
    with pytest.raises(TrajectoryError, match="all finite"):
        motion.sample([0.6, float("inf")])


# --------------------------------------------------------------------------------------------------
# The Drake source
# --------------------------------------------------------------------------------------------------

def test_source_outputs_match_the_exact_motion(source, motion):
    ctx = source.CreateDefaultContext()
    for t in (0.0, 0.5) + INSIDE + (0.7377, 1.5, 2.0):
        ctx.SetTime(t)
        s = motion.state(t)
        port = lambda name: source.GetOutputPort(name).Eval(ctx)
        # default tolerances at segment midpoints: 1e-9 (q), 1e-7 (v), 1e-4 (a)
        np.testing.assert_allclose(port("q_desired"), s.q, atol=2e-9, err_msg=f"t = {t}")
        np.testing.assert_allclose(port("v_desired"), s.v, atol=2e-7, err_msg=f"t = {t}")
        np.testing.assert_allclose(port("a_desired"), s.a, atol=2e-4, err_msg=f"t = {t}")
        np.testing.assert_allclose(port("cable_lengths_desired"), s.lengths, atol=1e-15)


def test_source_interpolation_error_between_breaks(source):
    br = np.array(source.tables.q_pp.get_segment_times())
    h = np.diff(br)
    times = (br[:-1] + 0.3 * h)[::7]                       # off the midpoints the tolerances were set on
    err = interpolation_error(source, times)
    assert err["q"] < 2e-9 and err["v"] < 2e-7 and err["a"] < 2e-4 and err["cable_lengths"] == 0


def test_source_scalar_conversion_and_drake_velocities(source, motion):
    ad = source.ToAutoDiffXd()
    ctx = ad.CreateDefaultContext()
    ctx.SetTime(AutoDiffXd(0.9))
    q_ad = np.array([x.value() for x in ad.GetOutputPort("q_desired").Eval(ctx)])
    c = source.CreateDefaultContext()
    c.SetTime(0.9)
    np.testing.assert_array_equal(q_ad, source.GetOutputPort("q_desired").Eval(c))
    drake_v = ReferenceTrajectorySource(motion, velocity_convention="drake", tolerances=(1e-7, 1e-5, 1e-2))
    c = drake_v.CreateDefaultContext()
    c.SetTime(0.9)
    s = motion.state(0.9)
    v = drake_v.GetOutputPort("v_desired").Eval(c)
    np.testing.assert_allclose(v[:3], s.angular_velocity, atol=1e-5)    # free joint: world angular velocity
    np.testing.assert_allclose(v[3:], s.v[3:], atol=1e-5)


def test_source_refuses_bad_settings(motion):
    with pytest.raises(TrajectoryError, match="dt"):
        build_tables(motion, dt=0.0)
    with pytest.raises(TrajectoryError, match="velocity_convention"):
        build_tables(motion, velocity_convention="rpy")


# --------------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------------

def test_cli_trajectory_json(capsys, motion):
    assert main(["trajectory", "manipulator", "--time", "0.8", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("position_m", "euler_zyx_deg", "cable_lengths_m", "q", "q_names", "velocity_m_s",
                "angular_velocity_rad_s", "q_dot"):
        assert key in d
    s = motion.state(0.8)
    assert len(d["cable_lengths_m"]) == 18 and len(d["q"]) == 18 and d["q_names"][0] == "top.roll"
    np.testing.assert_allclose(d["position_m"], s.position, atol=1e-9)
    np.testing.assert_allclose(d["euler_zyx_deg"], s.euler_zyx_deg, atol=1e-7)
    np.testing.assert_allclose(d["cable_lengths_m"], s.lengths, atol=1e-15)


def test_cli_trajectory_of_the_prestressed_design_is_the_joint_space_motion(capsys):
    # from another home the ch. 8 motion is the thesis's in joint space: the top platform's free-joint
    # coordinates move by the same displacement (x, y, z and the rpy angles), to the Newton tolerance
    def state(structure, t):
        assert main(["trajectory", structure, "--time", str(t), "--json"]) == 0
        return json.loads(capsys.readouterr().out)
    for name in ("manipulator", "manipulator-prestressed"):
        a, b = state(name, 0.5), state(name, 0.8)
        if name == "manipulator":
            thesis = np.subtract(b["q"], a["q"])
        else:
            np.testing.assert_allclose(np.subtract(b["q"], a["q"]), thesis, atol=1e-9)
            assert len(b["cable_lengths_m"]) == 23


@pytest.mark.parametrize("argv, words", [
    (["trajectory", "manipulator", "--time", "-1"], "--time"),
    (["trajectory", "manipulator", "--time", "nan"], "--time"),
    (["trajectory", "tower", "--time", "1"], "does not have the joint tree"),
])
def test_cli_trajectory_bad_input(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_non_finite_coordinates_are_refused(motion):
    q = motion.fk.kin.q0.copy()
    q[3] = np.nan
    with pytest.raises(TrajectoryError, match="coordinates: every value must be finite"):
        motion.fk.solve(motion.trajectory.l_b, q_start=q)
    with pytest.raises(TrajectoryError, match="finite"):
        motion.fk.lengths(q)


def test_cli_trajectory_table_has_units(capsys):
    assert main(["trajectory", "manipulator", "--time", "0.8"]) == 0
    out = capsys.readouterr().out
    assert "q (rad or m)" in out and "q_dot (per s)" in out and "rate m/s" in out and " deg" in out


# --------------------------------------------------------------------------------------------------
# The motion carried to another home in joint space
# --------------------------------------------------------------------------------------------------

def test_joint_motion_equals_the_length_motion_on_the_thesis_manipulator(model, motion):
    """On the thesis manipulator the joint-space definition q_home + (q_ref(t) - q_ref(t0)) is the
    cable-length command itself. On the same solved reference every field agrees to 1e-12 (q_home and
    the pose solved at l_b differ by ~1e-15; lengths by the 1e-12 m Newton bound; accelerations to the
    complex-step second derivative's round-off). The default joint-space motion solves its own reference:
    there the poses of two continuations agree to the Newton bound over sigma_min (1e-12 m / 0.02 ~ 5e-11)."""
    assert default_motion(model) == "lengths"
    times = [0.2, *INSIDE, 1.6]
    a = motion.sample(times)
    b = JointMotion(model, motion).sample(times)
    for f, tol in (("q", 1e-12), ("v", 1e-12), ("a", 1e-9), ("lengths", 1e-11), ("length_rates", 1e-12),
                   ("length_accelerations", 1e-12), ("position", 1e-12), ("euler_zyx_deg", 1e-10),
                   ("velocity", 1e-12), ("angular_velocity", 1e-12), ("acceleration", 1e-10),
                   ("angular_acceleration", 1e-10)):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=0, atol=tol, err_msg=f)
    jm = reference_motion(model, motion="joints")
    assert isinstance(jm, JointMotion)
    c = jm.sample(times)
    for f, tol in (("q", 1e-10), ("v", 1e-9), ("a", 1e-7), ("lengths", 1e-11), ("position", 1e-10)):
        np.testing.assert_allclose(getattr(c, f), getattr(a, f), rtol=0, atol=tol, err_msg=f)
    np.testing.assert_allclose(jm.cable_lengths(1.0), motion.cable_lengths(1.0), atol=1e-11)


def test_joint_motion_at_another_home_moves_by_the_thesis_excursions(motion):
    """manipulator-prestressed (23 cables, another home): its default motion is the joint-space one; the
    coordinates move by exactly the thesis's excursions, every one of its 23 cables has the length its
    nodes give, and the lengths' rates match finite differences in time."""
    design = catalog.load("manipulator-prestressed")
    assert default_motion(design) == "joints"
    jm = reference_motion(design)
    kin = Kinematics(design)
    s, r = jm.sample([0.0, 0.8]), motion.sample([0.0, 0.8])
    np.testing.assert_allclose(s.q - kin.q0, r.q - r.q[0], atol=1e-12)
    np.testing.assert_allclose(s.v, r.v, atol=0)
    assert s.lengths.shape == (2, 23)
    np.testing.assert_allclose(s.lengths[1], kin.cable_lengths(s.q[1]), atol=1e-15)
    h = 1e-5
    fd = (jm.cable_lengths(0.8 + h) - jm.cable_lengths(0.8 - h)) / (2 * h)
    np.testing.assert_allclose(s.length_rates[1], fd, atol=1e-8)     # O(h^2) ~ 1e-10 * l''' ~ 1e-9 m/s


def test_joint_motion_needs_the_same_joint_tree():
    with pytest.raises(TrajectoryError, match="joint tree"):
        JointMotion(catalog.load("tower"))
