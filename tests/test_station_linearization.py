"""One model: Drake's linearisation of the station equals python-control's assembly of the linear plant.

At an operating point (the manipulator at home, held by inverse statics, bilateral cables) the station
is built with a continuous plant. Opened at its named ports it is the plant P_2 of Table 15 with the
force sensor's high-pass on y; closed (IFF g on cables 7-12, through the sensor) its linearisation from
the top wrench to the platform velocity equals the positive feedback u = C_IFF HP y of P_2 assembled by
python-control. Compared on the frequency response over 1 Hz - 5 kHz, relative to its peak, to 1e-6
(both are exact linearisations of one model; the residue is round-off in two state orderings)."""

from dataclasses import replace

import control
import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.framework import InputPortIndex, OutputPortIndex
from pydrake.systems.primitives import Linearize

from tensdrake import catalog
from tensdrake.control.filters import highpass
from tensdrake.control.iff import iff_controller
from tensdrake.control.tuning import Problem, SingleIFF
from tensdrake.diagrams.scenario import IffLoop, Scenario, load_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.station_linearization import ctc_loop_plants, ctc_loop_scenario, numeric_linearization
from tensdrake.diagrams.vibration_plants import operating_point, vibration_plant
from tensdrake.systems.actuators.piezo import PiezoConfig
from tensdrake.systems.sensors.force import ForceSensorConfig

CABLES = ["C7", "C8", "C9", "C10", "C11", "C12"]
FREQS = 2 * np.pi * np.geomspace(1.0, 5e3, 60)


@pytest.fixture(scope="module")
def setting():
    m = catalog.load("manipulator")
    op = operating_point(m)
    P = vibration_plant(m, op, "pa2")
    return m, op, P


def _station(m, op, gain, open_loop):
    s = Scenario(controller="iff", plant=MultibodyPlantConfig(time_step=0.0), rest_lengths=op.rest_lengths.tolist(),
                 loop=IffLoop(gains=[gain]), sensor=ForceSensorConfig(highpass_hz=5.0, range_N=0.0),
                 piezo=PiezoConfig(half_range=0.0))
    return build_station(s, model=m, open_loop=open_loop, fast=False)


def _linearize(st, inp, out, fixed):
    d = st.diagram
    ctx = d.CreateDefaultContext()
    for name in fixed:
        d.GetInputPort(name).FixValue(ctx, np.zeros(d.GetInputPort(name).size()))
    d.GetInputPort(inp).FixValue(ctx, np.zeros(d.GetInputPort(inp).size()))
    lin = Linearize(d, ctx, InputPortIndex(d.GetInputPort(inp).get_index()),
                    OutputPortIndex(d.GetOutputPort(out).get_index()), equilibrium_check_tolerance=np.inf)
    return control.ss(lin.A(), lin.B(), lin.C(), lin.D())


def _response(sys):
    return np.stack([control.evalfr(sys, 1j * w) for w in FREQS])


def _relative_gap(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_open_station_is_the_linear_plant_with_the_sensor(setting):
    m, op, P = setting
    st = _station(m, op, 70.0, open_loop=True)
    G = _linearize(st, "iff.strokes", "sensor.tensions", fixed=["disturbance.top_wrench"])
    u = [P.input_labels.index(f"u_{c}") for c in CABLES]
    y = [P.output_labels.index(f"y_{c}") for c in CABLES]
    Pyu = control.ss(P.A, np.asarray(P.B)[:, u], np.asarray(P.C)[y], np.asarray(P.D)[np.ix_(y, u)])
    truth = control.series(Pyu, highpass(6, 5.0, 1.0))
    assert _relative_gap(_response(G), _response(truth)) < 1e-6


@pytest.mark.parametrize("gain", [70.0, 4e3])
def test_closed_station_is_the_positive_feedback_of_plant_and_iff(setting, gain):
    m, op, P = setting
    st = _station(m, op, gain, open_loop=False)
    G = _linearize(st, "disturbance.top_wrench", "platform.velocity", fixed=[])
    # python-control: P_2 (w1 = [F, T], u) -> (z1 = v, z2 = w, y); u = IFF(HP(y)), positive feedback
    hp = highpass(6, 5.0, 1.0, inputs=[f"y_{c}" for c in CABLES], outputs=[f"f_{c}" for c in CABLES])
    C = iff_controller(gain, [m.cables[6].specific_stiffness] * 6, CABLES)
    C = control.ss(C.A, C.B, C.C, C.D, inputs=[f"f_{c}" for c in CABLES], outputs=[f"u_{c}" for c in CABLES])
    w = [f"w1_{n}" for n in ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")]
    z = ["z1_vx", "z1_vy", "z1_vz", "z2_wx", "z2_wy", "z2_wz"]
    closed = control.interconnect([P, hp, C], inplist=w, outlist=z, check_unused=False)
    # the station's platform velocity is the free joint's [w, v]; its wrench is w1 = [F, T] as P's
    truth = _response(closed)[:, np.r_[3:6, 0:3]]
    assert _relative_gap(_response(G), truth) < 1e-6
    # IFF keeps the loop stable; the integrators behind the high-pass's double zero at DC stay at s = 0
    poles = np.linalg.eigvals(np.asarray(G.A))
    assert np.max(poles.real) < 1e-9 * np.max(np.abs(poles))


def test_numeric_linearization_equals_drakes_where_both_apply(setting):
    """tensdrake.diagrams.station.numeric_linearization (central differences; what passes through the CTC, a
    Python system Drake cannot differentiate) against Drake's autodiff Linearize on the open station at
    home (strokes -> sensed tensions, high-pass included): the frequency responses agree to 1e-6 relative
    (measured ~1e-9: steps of 1e-7 relative, truncation O(h^2), round-off ~1e-16 / h of the stiff cables'
    forces)."""
    m, op, _ = setting
    st = _station(m, op, 70.0, open_loop=True)
    truth = _linearize(st, "iff.strokes", "sensor.tensions", fixed=["disturbance.top_wrench"])
    A, B, C, D = numeric_linearization(st, 0.0, ["iff.strokes"], ["sensor.tensions"])
    assert _relative_gap(_response(control.ss(A, B, C, D)), _response(truth)) < 1e-6


def test_the_ctc_closed_plant_closed_by_the_tuner_is_the_closed_station():
    """One model through the CTC: the plant of ``ctc_loop_plants`` (thesis station, CTC closed, loop open)
    closed by the tuner's law (IFF g = 70 behind the 5 Hz high-pass, tensdrake.control.tuning) has the
    poles of the whole station closed (CTC + sensor high-pass + IFF, linearised numerically on its own),
    at the cycle's peak t = 1 s; and both are stable there (the first mode, 16 Hz at the peak, damped
    from 0.5 to 12 1/s). Poles compared up to 1e-6 of the largest (finite differences on both sides)."""
    plants, st_open = ctc_loop_plants([1.0])
    law = SingleIFF(Problem.from_statespaces(plants, [1.0], 179e3, 1e6), highpass=True)
    lp = law.problem.plants[0]
    A_tuner = lp.close(*law.matrices([70.0]))[0]
    s = ctc_loop_scenario(load_scenario("thesis-ctc"))
    s = replace(s, sensor=replace(s.sensor, highpass_hz=5.0), loop=replace(s.loop, gains=[70.0]))
    A_station = numeric_linearization(build_station(s, fast=False), 1.0, [], [])[0]
    p1, p2 = (np.sort_complex(np.linalg.eigvals(A)) for A in (A_tuner, A_station))
    scale = np.abs(p2).max()
    # the station keeps the six integrators the high-pass's double zero cancels (poles at s = 0, the
    # strokes' constant offsets); the tuner's law is realised without them
    zero = np.abs(p2) < 1e-9 * scale
    assert zero.sum() == 6 and len(p1) == len(p2) - 6
    p2 = p2[~zero]
    assert max(np.abs(p1 - p2[np.argmin(np.abs(p2[None, :] - p1[:, None]), axis=1)])) < 1e-6 * scale
    slow = p1[(np.abs(p1) > 1e-6) & (p1.real > -50.0)]
    assert np.all(slow.real < 0)
