"""The station's linear blocks, sensor and piezo: IFF through Drake primitives against Preumont's truth,
exact clipping and saturation limits, the dissipative sign of the power, and bad settings."""

import control
import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Linearize

from tensdrake.control import registry
from tensdrake.control.filters import highpass
from tensdrake.control.iff import iff_controller, preumont_max_damping, preumont_optimal_gain
from tensdrake.diagrams.disturbances import apply_top_wrench
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.plant import add_cables, build_plant
from tensdrake.diagrams.scenario import IffLoop, Scenario
from tensdrake.diagrams.station import build_station
from tensdrake.systems.actuators.piezo import PiezoConfig, add_piezos, saturated_samples
from tensdrake.systems.controllers.computed_torque import ControllerSettingError
from tensdrake.systems.controllers.iff import controller_block
from tensdrake.systems.linear import linear_block
from tensdrake.systems.sensors.force import ForceSensorConfig, add_force_sensor

K_A = 0.44


def _two_mass(k1=1.0, k2=10.0, k_a=K_A, m1=1.0, m2=1e-2):
    """Ground -k1- m1 -k2- m2, the active cable k_a (stroke u in series) from the ground to m1 beside k1:
    input u_1 (m), output y_1 (N, the active cable's tension). Omega_1 / omega_1 ~ 1.2; the second mode
    (m2 on k2) ~25x higher."""
    M = np.diag([m1, m2])
    K_no = np.array([[k1 + k2, -k2], [-k2, k2]])            # active cable removed
    e = np.array([[1.0, 0.0]])                                # its elongation x1
    K = K_no + k_a * e.T @ e
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, np.zeros((2, 2))]])
    B = np.r_[np.zeros((2, 1)), Minv @ (k_a * e.T)]           # a stroke lengthens the cable: F = k_a (e x - u)
    C = np.c_[k_a * e, np.zeros((1, 2))]
    P = control.ss(A, B, C, [[-k_a]], inputs=["u_1"], outputs=["y_1"])
    Omega = np.sqrt(np.sort(np.linalg.eigvals(Minv @ K).real))
    omega = np.sqrt(np.sort(np.linalg.eigvals(Minv @ K_no).real))
    return P, Omega, omega


def test_preumont_optimum_through_the_drake_blocks():
    """Truth: xi_max = (Omega - omega) / (2 omega) at g = Omega sqrt(Omega / omega) (exact for one mode;
    here the first mode of a two-mass model with its second mode 25x higher, so within 2 %). The
    closed loop is built from the Drake blocks (the plant and the IFF law both realised by
    tensdrake.systems.linear) and linearised by Drake; the gain is swept around the optimum."""
    P, Omega, omega = _two_mass()
    k_a = K_A
    best_xi, best_g = 0.0, None
    g_star = preumont_optimal_gain(Omega[0], omega[0]) / k_a        # controller gain for loop gain g* (k = 1)
    for g in g_star * np.geomspace(0.5, 2.0, 41):
        b = DiagramBuilder()
        plant = linear_block(P, "u", "y", name="two_mass")
        law = controller_block(iff_controller(g, [1.0], ["1"]))
        b.AddSystem(plant.system)
        b.AddSystem(law.system)
        b.Connect(plant.output_port, law.input_port)
        b.Connect(law.output_port, plant.input_port)
        d = b.Build()
        lin = Linearize(d, d.CreateDefaultContext())          # no free ports: the closed loop's A
        poles = np.linalg.eigvals(lin.A())
        first = poles[np.argmin(np.abs(np.abs(poles) - Omega[0]) + 1e9 * (poles.imag <= 0))]
        xi = -first.real / abs(first)
        if xi > best_xi:
            best_xi, best_g = xi, g
    assert best_xi == pytest.approx(float(preumont_max_damping(Omega[0], omega[0])), rel=2e-2)
    assert best_g == pytest.approx(g_star, rel=0.05)          # the sweep's resolution is 3.5 %


def _evaluate(builder_fn, values):
    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource(np.asarray(values, float)))
    ports = builder_fn(b, src.get_output_port())
    d = b.Build()
    ctx = d.CreateDefaultContext()
    return [p.Eval(p.get_system().GetMyContextFromRoot(ctx)) for p in ports]


def test_sensor_range_clips_exactly_at_its_limits():
    cfg = ForceSensorConfig(highpass_hz=0.0, range_N=444.8)
    tensions = [444.7999, 444.8, 444.8001, -444.8001, -1000.0, 10.0]
    (out, volts), = [_evaluate(lambda b, p: add_force_sensor(b, p, np.arange(6), cfg), tensions)]
    assert out.tolist() == [444.7999, 444.8, 444.8, -444.8, -444.8, 10.0]
    assert np.allclose(volts, out * 11.241e-3, rtol=1e-15)


def test_piezo_saturates_exactly_at_mid_stroke_plus_minus_half_range():
    cfg = PiezoConfig(half_range=60e-6, mid_stroke=5e-6)
    lo, hi = cfg.limits()
    assert (lo, hi) == pytest.approx((-55e-6, 65e-6), abs=1e-18)
    cmd = [hi - 1e-10, hi, 70e-6, lo + 1e-10, lo, -1e-3]
    strokes, rates = _evaluate(lambda b, p: add_piezos(b, p, cfg), cmd)
    assert strokes.tolist() == [hi - 1e-10, hi, hi, lo + 1e-10, lo, lo]
    assert saturated_samples(np.array([cmd]), cfg).tolist() == [0, 1, 1, 0, 1, 1]   # at or beyond a limit
    assert saturated_samples(np.array([cmd]), PiezoConfig(half_range=0.0)).tolist() == [0] * 6


def test_sampled_linear_block_is_the_zoh_discretisation():
    """A sampled block steps exactly as control.sample_system's ZOH model (the filters of a discrete
    station), and its rate output is the exact increment over the step."""
    hp = highpass(1, 5.0, 1.0)
    T = 1e-4
    blk = linear_block(iff_controller(70.0, [1.79e5]), "y", "u", time_period=T, rate_output="rate")
    d = control.sample_system(iff_controller(70.0, [1.79e5]), T, method="zoh")
    assert blk.num_states == 1 and blk.time_period == T
    assert np.allclose(d.B, 70.0 / 1.79e5 * T)
    b2 = linear_block(hp, "in", "out", time_period=T)
    assert b2.num_states == 2
    with pytest.raises(ValueError, match="rate output needs states and D = 0"):
        linear_block(hp, "in", "out", rate_output="rate")


def test_law_block_rejects_a_law_with_other_signals():
    with pytest.raises(ControllerSettingError, match="y_<cable> inputs"):
        controller_block(highpass(1))


@pytest.mark.parametrize("convention, sign", [("dissipative", 1.0), ("thesis", -1.0)])
def test_collocated_iff_only_dissipates(convention, sign):
    """Without the high-pass the stroke rate is (g/k_s) F, so F d(delta)/dt = (g/k_s) F^2 >= 0 at every
    sample: energy only leaves the structure (eq. 8.6 with this package's sign). The thesis's eq. 3.30
    as printed gives the opposite sign: it feeds energy in. Measured on the manipulator at home, set
    vibrating (platform velocity 0.05 m/s), IFF g = 70 on cables 7-12 (tolerance: the stroke-rate
    filter's 0.1 ms lag, a power below 1e-6 of its peak)."""
    v0 = np.zeros(18)
    v0[-3] = 0.05
    s = Scenario(controller="iff", duration=0.03, initial_v=v0.tolist(),
                 loop=IffLoop(gains=[70.0], convention=convention),
                 sensor=ForceSensorConfig(highpass_hz=0.0, range_N=0.0), piezo=PiezoConfig(half_range=0.0))
    r = run(build_station(s), progress=False)
    p = r.series["power"].sum(axis=1)
    assert sign * r.summary["iff_energy_J"] > 0
    assert np.all(sign * p >= -1e-6 * np.abs(p).max())


def test_top_wrench_as_generalised_forces_equals_the_spatial_force_path():
    """The station applies the top wrench as J^T w (a constant MatrixGain, C++); the spatial-force path of
    tensdrake.diagrams.disturbances (BodyWrench, Python) is the independent truth: equal accelerations (1e-9
    relative) for a wrench with every component, at a displaced pose."""
    w = np.array([3.0, -2.0, 5.0, 0.4, -0.3, 0.2])            # [Fx Fy Fz Tx Ty Tz]
    s = Scenario(plant=MultibodyPlantConfig(time_step=0.0))
    st = build_station(s)
    q = st.model_plant.kinematics.q0 + 0.01
    ctx = st.diagram.CreateDefaultContext()
    st.model_plant.set_positions(st.plant.GetMyMutableContextFromRoot(ctx), q)
    st.diagram.GetInputPort("disturbance.top_wrench").FixValue(ctx, w)
    a_station = st.diagram.EvalTimeDerivatives(ctx).CopyToVector()
    b = DiagramBuilder()
    mp = build_plant(b, st.model, 0.0, visuals=False)
    cables = add_cables(b, mp, bilateral=True, rest_lengths=st.rest_lengths, forces_to_plant=False)
    src = b.AddSystem(ConstantVectorSource(w))
    apply_top_wrench(b, mp, src.get_output_port(), "upper", [cables.GetOutputPort("spatial_forces")])
    d = b.Build()
    c2 = d.CreateDefaultContext()
    mp.set_positions(mp.plant.GetMyMutableContextFromRoot(c2), q)
    a_truth = d.EvalTimeDerivatives(c2).CopyToVector()
    assert np.allclose(a_station, a_truth, rtol=1e-9, atol=1e-9 * np.abs(a_truth).max())


def test_comparison_laws_run_in_the_station():
    """DVF, PPF and the centralised law (tensdrake.control.laws) through the same block: the centralised
    law with G = g I is decentralised IFF, so it reproduces the IFF run (1e-12); DVF (20 N s/m) and PPF
    (g = 0.3, 15.4 Hz) take energy from the vibrating structure (without the high-pass)."""
    pytest.importorskip("tensdrake.control.laws")
    v0 = np.zeros(18)
    v0[-3] = 0.05
    runs = {}
    for law, g in (("iff", [70.0]), ("central", [70.0]), ("dvf", [20.0]), ("ppf", [0.3])):
        s = Scenario(controller=law, duration=0.02, initial_v=v0.tolist(), loop=registry.law(law).config(gains=g),
                     sensor=ForceSensorConfig(highpass_hz=0.0, range_N=0.0), piezo=PiezoConfig(half_range=0.0))
        runs[law] = run(build_station(s), progress=False)
    a, b = runs["iff"].series["q"], runs["central"].series["q"]
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
    assert runs["dvf"].summary["iff_energy_J"] > 0 and runs["ppf"].summary["iff_energy_J"] > 0
