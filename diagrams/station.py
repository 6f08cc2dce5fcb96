"""The chapter-8 station: a :class:`~tensdrake.diagrams.scenario.Scenario` -> ``build_station`` -> one Diagram with named ports.
Modelled on Drake's manipulation station (``MakeHardwareStation``). ``build_station`` wires, with ``controller``:

``none``          plant + cables at constant rest lengths (the passive runs of ``tensdrake simulate``)
``ctc``           + the reference trajectory and computed-torque control of the CTC cables
                  (``ctc.replay``: the rest-length history of the law along the reference, open loop)
``ctc+<law>``     + force sensors -> the loop law (``iff``, ``dvf``, ``ppf``, ``central``) -> piezos on the
                  loop cables (thesis: IFF on cables 7-12, CTC on the other 12)
``iff`` / <law>   the loop law alone, rest lengths held (vibration tests at an operating point)

Exported ports (names say what flows; the top wrench in the thesis's w1 order [Fx Fy Fz Tx Ty Tz], as
``tensdrake.systems.disturbances`` gives it and the vibration plants take it; world frame):

=========================  ======  ===========================================================
``plant.state``            out     the plant's state (Drake order)
``cable.tensions``         out     N, every cable            ``cable.lengths``  out  m
``platform.pose``          out     the top platform's free-joint coordinates [roll pitch yaw x y z]
``platform.velocity``      out     its generalised velocities [w (3), v (3)] (world)
``disturbance.top_wrench`` in/out  [Fx Fy Fz Tx Ty Tz] on the top platform frame origin: an output of the
                                   disturbance source, or an input when the scenario has none
``reference.q``            out     the reference coordinates (model order), with a CTC
``ctc.rest_lengths``       out     commanded rest lengths (every cable), ``ctc.status`` [misses, residual]
``sensor.tensions``        out     N, the loop cables' sensed tensions (high-pass, noise, range)
``iff.strokes``            out/in  commanded strokes (m): an input when the loop is opened (``open_loop``)
``piezo.strokes``          out     applied strokes (m), ``piezo.stroke_rates`` (m/s)
=========================  ======  ===========================================================

Linear blocks follow the plant: continuous with a continuous plant (``time_step`` 0, linearisation),
sampled at the plant's step (ZOH) with a discrete one, so a step costs one discrete update and one call
of the cable system. The disturbances (band-limited noise, pulse, base motion) come from
``tensdrake.systems.disturbances``; a scenario without a top-wrench source exports the wrench as an input
port, and a base motion replaces the welded base by a driven one (``tensdrake.diagrams.disturbances``).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import BsplineBasis
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, Demultiplexer, MatrixGain, Multiplexer, PassThrough, TrajectorySource
from pydrake.trajectories import BsplineTrajectory

from tensdrake import cable_law, cache, kinematics, trajectory
from tensdrake.control import registry
from tensdrake.io import dump_yaml
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.systems import disturbances as dist, trajectory_source
from tensdrake.systems.actuators.piezo import add_piezos
from tensdrake.systems.cable_visuals import CableVisuals, frame_view
from tensdrake.systems.controllers.computed_torque import ComputedTorqueController, ControllerSettingError, CtcGains, replay_rest_lengths
from tensdrake.systems.controllers.iff import controller_block, piezo_cables
from tensdrake.systems.controllers.loop import add_fused_loop, fusable
from tensdrake.systems.faults import add_cable_snaps, add_piezo_faults, add_sensor_faults, check_faults
from tensdrake.systems.platform_io import BodyPose, BodyVelocity
from tensdrake.systems.reference_ghost import ReferenceGhost
from tensdrake.systems.sensors.force import add_force_sensor
from tensdrake.systems.trajectory_source import ReferenceTrajectorySource, build_tables

from . import trajectory_loads
from .disturbances import apply_top_wrench, driven_base_plant
from .equilibrium import home_rest_lengths
from .plant import add_cables, add_generalized_forces, build_plant, platform_shape
from .scenario import (
    MotionConfig,
    Scenario,
    ScenarioError,
    check_scenario,
    has_base_motion,
    has_top_wrench,
    loop_law_name,
    scenario_model,
    typed_loop,
    uses_ctc,
)
from .trajectory_loads import motion_from_config

# --------------------------------------------------------------------------------------------------
# The station
# --------------------------------------------------------------------------------------------------

@dataclass
class Station:
    """A built station (:func:`build_station`): the diagram, its parts and what it was built from.

    Args:
        diagram: the built Drake diagram (its named output ports: ``plant.state``, ``cable.tensions``, ...).
        scenario: the settings it was built from.
        model: the structure it runs (piezo stacks where the scenario put them).
        model_plant: the plant (:class:`tensdrake.diagrams.plant.ModelPlant`).
        cables: the cable-force system.
        rest_lengths: the constant rest lengths, m (the CTC's undriven cables hold them).
        rest_lengths_source: where they come from (``given``, the model's, inverse statics).
        bilateral: cables may push.
        ctc: the computed-torque controller, or None.
        reference: the reference-trajectory source, or None.
        loop_cables: the vibration loop's cables, 1-based.
        ctc_cables: the cables the CTC drives, 1-based.
        loop_block: the loop law's block in the block chain (a continuous plant, faults), or None.
        fused_loop: the fused loop's ports (:class:`tensdrake.systems.controllers.loop.LoopPorts`), or None.
        notes: what the station said about its set-up.
        meshcat_visualizer: the Meshcat visualiser, or None.
        top_platform: the platform on a free joint to the world, or None.
        driven_base: the driven base (:class:`tensdrake.diagrams.disturbances.DrivenBase`) when the base
            moves, else None.
        disturbed_body: the body the top wrench acts on (the top platform by default).
    """
    diagram: object
    scenario: Scenario
    model: Tensegrity
    model_plant: object
    cables: object
    rest_lengths: np.ndarray           # the constant rest lengths (the CTC's undriven cables hold them)
    rest_lengths_source: str
    bilateral: bool
    ctc: object = None
    reference: object = None
    loop_cables: list[int] = field(default_factory=list)
    ctc_cables: list[int] = field(default_factory=list)
    loop_block: object = None          # the loop law's block in the block chain (a continuous plant, faults)
    fused_loop: object = None          # tensdrake.systems.controllers.loop.LoopPorts when the loop is fused
    notes: list[str] = field(default_factory=list)
    meshcat_visualizer: object = None
    top_platform: str | None = None
    driven_base: object = None         # tensdrake.diagrams.disturbances.DrivenBase when the base moves
    disturbed_body: str | None = None  # the body the top wrench acts on (the top platform by default)

    @property
    def plant(self):
        """The MultibodyPlant."""
        return self.model_plant.plant

    def port(self, name: str):
        """An output port of the diagram by name.

        Args:
            name: the port's name (``cable.tensions``, ...).

        Returns:
            The output port.
        """
        return self.diagram.GetOutputPort(name)

    def has_output(self, name: str) -> bool:
        """Whether the diagram has an output port of this name.

        Args:
            name: the port's name.

        Returns:
            True if it has one.
        """
        return self.diagram.HasOutputPort(name)


def top_platform(model: Tensegrity) -> tuple[str | None, str | None]:
    """(body, joint) of the platform on a free joint to the world: the 'top platform' of the ports.

    Args:
        model: the structure.

    Returns:
        ``(body, joint)``, or ``(None, None)`` without one.
    """
    for j in model.joints:
        if j.kind == "free" and j.parent == "world" and j.child in {p.name for p in model.platforms}:
            return j.child, j.name
    return None, None


def operating_rest_lengths(model: Tensegrity, scenario: Scenario,
                           kinematics: Kinematics | None = None) -> tuple[np.ndarray, bool, str, str]:
    """(rest lengths, bilateral, source, note): given, the model's, or inverse statics at the model pose.

    Args:
        model: the structure.
        scenario: the scenario (its ``rest_lengths`` and ``bilateral``).
        kinematics: the model's :class:`~tensdrake.kinematics.Kinematics`, or None (built here).

    Returns:
        ``(rest_lengths, bilateral, source, note)``: m per cable, the cable law the rest lengths hold for,
        where they come from and a note for the user (may be empty).

    Raises:
        ScenarioError: ``rest_lengths`` of the wrong size.
    """
    if scenario.rest_lengths:
        rl = np.asarray(scenario.rest_lengths, float)
        if rl.shape != (len(model.cables),):
            raise ScenarioError(f"rest_lengths: {rl.size} values for {len(model.cables)} cables")
        return rl, scenario.bilateral, "given", ""
    op = home_rest_lengths(model, scenario.bilateral, kinematics)
    rl = op.rest_lengths if op.rest_lengths is not None else [c.rest_length for c in model.cables]
    return np.asarray(rl, float), op.bilateral, op.source, op.note


def _wrench_map(mp, body: str) -> np.ndarray:
    """Generalised forces (plant order) of a wrench [force, torque] (world frame) at ``body``'s frame
    origin: J^T with J the body's spatial-velocity Jacobian [w; v], constant for a body on a free joint
    whose frame origin is the joint's (checked at two poses). A constant matrix (C++ MatrixGain) instead
    of a spatial-force list built in Python at every step (tensdrake.systems.platform_io.BodyWrench; a test holds
    the two equal)."""
    plant = mp.plant
    frame = mp.bodies[body].body_frame()
    ctx = plant.CreateDefaultContext()
    J0 = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, np.zeros(3), plant.world_frame(),
                                           plant.world_frame())
    q = plant.GetPositions(ctx) + 0.05
    plant.SetPositions(ctx, q)
    J1 = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, np.zeros(3), plant.world_frame(),
                                           plant.world_frame())
    if not np.allclose(J0, J1, atol=1e-12):
        raise ScenarioError(f"the wrench on {body!r} needs its frame at the free joint's origin")
    return J0.T[:, np.r_[3:6, 0:3]]


def _hertz(f: float) -> str:
    """A frequency with its SI prefix (5 MHz, not 5e+06 Hz)."""
    for scale, unit in ((1e9, "GHz"), (1e6, "MHz"), (1e3, "kHz")):
        if f >= scale:
            return f"{f / scale:g} {unit}"
    return f"{f:g} Hz"


def _selector(rows: int, cols: int, pick, transpose: bool = False) -> np.ndarray:
    S = np.zeros((rows, cols))
    S[np.arange(rows), np.asarray(pick, int)] = 1.0
    return S.T if transpose else S


def build_station(scenario: Scenario, model: Tensegrity | None = None, meshcat=None, open_loop: bool = False,
                  tension_scale: float | None = None, visual_publish_period: float = 1.0 / 64.0,
                  fast: bool = True) -> Station:
    """The Drake diagram of a scenario, with the named ports of the module docstring.

    Args:
        scenario: What to build (:class:`~tensdrake.diagrams.scenario.Scenario`); checked first.
        model: The structure, instead of loading ``scenario.structure`` from the catalog or its file.
        meshcat: A ``pydrake.geometry.Meshcat`` to draw the structure, its cables by tension and the
            reference pose as a ghost; None draws nothing.
        open_loop: Leave the loop law out: the loop cables' sensed tensions are the output
            ``sensor.tensions`` and the strokes the input ``iff.strokes`` (what the linearisation of the
            loop uses).
        tension_scale: N of the cable colour scale's top (None: from the home tensions).
        visual_publish_period: s between Meshcat frames.
        fast: The cable system's compiled path and, with a discrete plant, the loop fused into one or
            two LinearSystems (:mod:`tensdrake.systems.controllers.loop`); False: the generic path and the
            block chain (to compare them).

    Returns:
        The :class:`Station`: its ``diagram``, the ``model`` and plant, the operating rest lengths (m),
        the loop and CTC cables (1-based), and ``notes`` on how it was set up.

    Raises:
        ScenarioError: A setting that cannot be built, in one line naming it.
    """
    scenario = typed_loop(scenario)
    check_scenario(scenario)
    model = scenario_model(scenario, model)
    s = scenario
    n = len(model.cables)
    dt = float(s.plant.time_step)
    try:
        check_faults(s.faults, n, list(s.loop.cables) if loop_law_name(s.controller) else [], dt)
    except ControllerSettingError as e:
        raise ScenarioError(str(e)) from None
    kin = Kinematics(model)      # once per station: the rest lengths, the plant and the ghost share it
    rl, bilateral, source, note = operating_rest_lengths(model, s, kin)
    notes = [note] if note else []
    notes += [f"fault: {line}" for line in s.faults.describe()]
    builder = DiagramBuilder()
    options = dict(visuals=meshcat is not None, plant_config=s.plant)   # every key of Drake's config
    driven = None
    if has_base_motion(s):
        driven = driven_base_plant(builder, model, dt, s.base_motion, **options)
        mp = driven.model_plant
        base_ports = dist.add_base_motion(builder, s.base_motion, s.duration, dt)
        builder.Connect(base_ports[dist.BASE_COMMAND_PORT], driven.command)
        for name in (dist.BASE_POSE_PORT, dist.BASE_VELOCITY_PORT):
            builder.ExportOutput(base_ports[name], name)
        notes.append(f"the base moved as prescribed by a stiff velocity servo (tuned {_hertz(s.base_motion.drive_frequency)}, "
                     f"far above the structure's modes: tensdrake.diagrams.disturbances)")
    else:
        mp = build_plant(builder, model, dt, kinematics=kin, **options)
    plant = mp.plant
    cables = add_cables(builder, mp, bilateral=bilateral, rest_lengths=rl, fast=fast)
    if s.faults.cable_snaps:
        add_cable_snaps(builder, cables.GetInputPort("intact"), s.faults.cable_snaps, n)
    builder.ExportOutput(plant.get_state_output_port(), "plant.state")
    builder.ExportOutput(cables.GetOutputPort("tensions"), "cable.tensions")
    builder.ExportOutput(cables.GetOutputPort("lengths"), "cable.lengths")

    top, top_joint = top_platform(model)
    body = s.disturbed_body or top
    if s.disturbed_body and s.disturbed_body not in model.bodies:
        raise ScenarioError(f"disturbed_body {s.disturbed_body!r}: {model.name} has bodies {', '.join(model.bodies)}")
    if top is not None:
        joint = mp.joints[top_joint][0]
        nq, nv = plant.num_positions(), plant.num_velocities()
        # the platform's 6 positions and 6 velocities cut out of the state by one Demultiplexer
        cuts = [0, joint.position_start(), joint.position_start() + 6, nq + joint.velocity_start(),
                nq + joint.velocity_start() + 6, nq + nv]
        sizes = np.diff(cuts)
        keep = sizes > 0
        split = builder.AddSystem(Demultiplexer([int(k) for k in sizes[keep]]))
        split.set_name("platform_coordinates")
        builder.Connect(plant.get_state_output_port(), split.get_input_port())
        index = np.cumsum(keep) - 1       # output port of each cut
        builder.ExportOutput(split.get_output_port(int(index[1])), "platform.pose")
        builder.ExportOutput(split.get_output_port(int(index[3])), "platform.velocity")
    if body is not None and body == top:
        # the top wrench as generalised forces (a constant J^T, C++): no Python in the step loop
        wrench = builder.AddSystem(MatrixGain(_wrench_map(mp, top)))
        wrench.set_name("top_wrench")
        # summed in C++ with the cables' generalised forces and a driven base's servo
        add_generalized_forces(builder, plant, wrench.get_output_port())
        wrench_in = wrench.get_input_port()
    elif body is not None:
        # another body (a strut of a structure without platforms): the wrench at its frame origin as a
        # spatial force (exact at any pose), its pose and velocity as the performance outputs
        through = builder.AddSystem(PassThrough(6))
        apply_top_wrench(builder, mp, through.get_output_port(), body=body)
        wrench_in = through.get_input_port()
        bp = builder.AddSystem(BodyPose(mp.body_indices[body], plant.num_bodies()))
        bv = builder.AddSystem(BodyVelocity(mp.body_indices[body], plant.num_bodies()))
        builder.Connect(plant.get_body_poses_output_port(), bp.get_input_port())
        builder.Connect(plant.get_body_spatial_velocities_output_port(), bv.get_input_port())
        builder.ExportOutput(bp.get_output_port(), "body.pose")
        builder.ExportOutput(bv.get_output_port(), "body.velocity")     # [v (3), w (3)], world
        notes.append(f"the disturbance acts on {body} (disturbed_body), whose pose and velocity are the outputs "
                     f"body.pose and body.velocity")
    if body is not None:
        if has_top_wrench(s):
            src = dist.add_top_wrench(builder, s.top_wrench, s.duration, dt)[dist.TOP_WRENCH_PORT]
            builder.Connect(src, wrench_in)
            builder.ExportOutput(src, dist.TOP_WRENCH_PORT)
        else:
            builder.ExportInput(wrench_in, dist.TOP_WRENCH_PORT)
    elif has_top_wrench(s):
        raise ScenarioError(f"{model.name}: no platform on a free joint for the disturbance to act on: name the "
                            f"body it acts on (disturbed_body: one of {', '.join(model.bodies)})")

    station = Station(None, scenario, model, mp, cables, rl, source, bilateral, notes=notes, top_platform=top,
                      driven_base=driven, disturbed_body=body)
    law_name = loop_law_name(s.controller)
    strokes_full = rates_full = None
    if law_name is not None:
        try:
            loop = piezo_cables(model, s.loop.cables)
        except ControllerSettingError as e:
            raise ScenarioError(str(e)) from None
        station.loop_cables = loop
        na = len(loop)
        law = None if open_loop else _loop_law(model, loop, s, rl)
        if law is not None and fast and fusable(law, s.sensor, s.faults, dt, open_loop):
            # a sampled loop without anything between its linear blocks: one or two LinearSystems (loop.py),
            # the piezo's also integrating the spool speed of a CTC that holds it between samples
            spools = rl if (uses_ctc(s.controller) and s.ctc.hold == "rate" and s.ctc.sample_period > 0
                            and not s.ctc.replay and s.piezo.half_range > 0) else None
            fused = add_fused_loop(builder, cables.GetOutputPort("tensions"), np.array(loop) - 1, s.sensor, law,
                                   s.piezo, dt, name=law_name, spools=spools)
            station.fused_loop = fused
            for port, name in ((fused.sensed, "sensor.tensions"), (fused.volts, "sensor.voltage"),
                               (fused.command, "iff.strokes"), (fused.applied, "piezo.strokes"),
                               (fused.rates, "piezo.stroke_rates")):
                builder.ExportOutput(port, name)
            strokes_full, rates_full = fused.strokes_full, fused.rates_full
        else:
            sensed, volts = add_force_sensor(builder, cables.GetOutputPort("tensions"), np.array(loop) - 1, s.sensor,
                                             time_period=dt)
            sensed = add_sensor_faults(builder, sensed, loop, s.faults.sensors, dt)   # what the law reads
            builder.ExportOutput(sensed, "sensor.tensions")
            builder.ExportOutput(volts, "sensor.voltage")
            if open_loop:
                command = builder.AddSystem(PassThrough(na)).get_output_port()
                builder.ExportInput(command.get_system().get_input_port(), "iff.strokes")
            else:
                blk = controller_block(law, time_period=dt, name=law_name)
                station.loop_block = blk
                builder.AddSystem(blk.system)
                law_in = sensed
                if law.ninputs > na:
                    # the law reads the applied strokes too (back-calculation): [tensions; applied strokes]
                    both = builder.AddSystem(Multiplexer([na, na]))
                    builder.Connect(sensed, both.get_input_port(0))
                    law_in = both.get_output_port()
                builder.Connect(law_in, blk.input_port)
                command = blk.output_port
                builder.ExportOutput(command, "iff.strokes")
            applied, rates = add_piezos(builder, add_piezo_faults(builder, command, loop, s.faults.piezos, s.piezo, dt),
                                        s.piezo, time_period=dt)
            if not open_loop and law.ninputs > na:
                builder.Connect(applied, both.get_input_port(1))
            builder.ExportOutput(applied, "piezo.strokes")
            builder.ExportOutput(rates, "piezo.stroke_rates")
            scatter = _selector(na, n, np.array(loop) - 1, transpose=True)
            to_strokes, to_rates = builder.AddSystem(MatrixGain(scatter)), builder.AddSystem(MatrixGain(scatter))
            builder.Connect(applied, to_strokes.get_input_port())
            builder.Connect(rates, to_rates.get_input_port())
            strokes_full, rates_full = to_strokes.get_output_port(), to_rates.get_output_port()
        builder.Connect(strokes_full, cables.GetInputPort("strokes"))
        builder.Connect(rates_full, cables.GetInputPort("stroke_rates"))

    if uses_ctc(s.controller):
        _add_ctc(builder, station, strokes_full, rates_full)

    if meshcat is not None:
        params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=visual_publish_period)
        station.meshcat_visualizer = MeshcatVisualizer.AddToBuilder(builder, mp.scene_graph, meshcat, params)
        cviz = builder.AddSystem(CableVisuals(meshcat, mp.attachments, [c.name for c in model.cables],
                                              publish_period=visual_publish_period, tension_scale=tension_scale))
        frame_view(meshcat, model.positions())
        cviz.set_name("cable_visuals")
        builder.Connect(plant.get_body_poses_output_port(), cviz.GetInputPort("body_poses"))
        builder.Connect(cables.GetOutputPort("tensions"), cviz.GetInputPort("tensions"))
        if station.reference is not None and top is not None:
            ghost = builder.AddSystem(ReferenceGhost(meshcat, platform_shape(model.body(top)), kin.q_names,
                                                     top_joint, publish_period=visual_publish_period))
            builder.Connect(station.reference.GetOutputPort("q_desired"), ghost.get_input_port())

    station.diagram = builder.Build()
    station.diagram.set_name(f"{model.name}_station")
    return station


def _loop_law(model: Tensegrity, loop: list[int], s: Scenario, rest_lengths: np.ndarray):
    """The loop law's StateSpace from its settings (``tensdrake.control.registry``): inputs y_<cable>,
    outputs u_<cable>, on the loop cables' k_s and axial stiffness at the station's rest lengths."""
    idx = np.array(loop) - 1
    k_s, _, l_a00, c_a = cable_law.cable_parameters(model)
    axial = cable_law.series_stiffness(rest_lengths[idx], k_s[idx], l_a00[idx], c_a[idx])   # N/m at rest
    cables = registry.LoopCables([model.cables[i].name for i in idx], k_s[idx], axial)
    try:
        return registry.build(s.loop, cables)
    except ControllerSettingError as e:
        raise ScenarioError(str(e)) from None


def _reference_at(ref, expand=None):
    """t -> (q_d, v_d, a_d) of a reference source, read off its tables (the numbers its ports give, without
    a context: the CTC's look-ahead, the replay), mapped by ``expand`` (D, y0) onto a driven base's
    coordinates."""
    tables = ref.tables

    def at(t: float):
        q, v, a = tables.at(t)
        if expand is not None:
            D, y0 = expand
            q, v, a = D @ q + y0, D @ v, D @ a
        return q, v, a
    return at


def _base_expansion(station: Station):
    """(D, y0): the welded model's coordinates into the driven-base model's (base rows at home, at rest)."""
    db = station.driven_base
    n_all = len(station.model_plant.kinematics.q0)
    others = np.setdiff1d(np.arange(n_all), db.coordinates)
    D = np.zeros((n_all, len(others)))
    D[others, np.arange(len(others))] = 1.0
    y0 = np.zeros(n_all)
    y0[db.coordinates] = db.home
    return D, y0


_TABLES: dict = {}
# the code the tables come from: part of their disk-cache key (a changed formula is a new entry)
TABLES_SOURCE = cache.source_text(kinematics, trajectory, trajectory_source, trajectory_loads)


def reference_tables(model: Tensegrity, amplitude: float = 1.0, motion: MotionConfig | None = None):
    """The precomputed reference of ``model`` (Drake velocities) along the scenario's ``motion`` (default:
    the chapter-8 motion), built once: the tables take seconds (a Newton solve per grid time) and a
    station is built in many tests and sweeps, so they are kept per process and on disk
    (``tensdrake.cache``, keyed by the model's YAML, the amplitude, the motion and the code that solves it).

    Args:
        model: the structure.
        amplitude: the size of the motion, x the thesis's.
        motion: the scenario's motion (None: the chapter-8 motion).

    Returns:
        The reference's tables (:func:`tensdrake.systems.trajectory_source.build_tables`).
    """
    motion = MotionConfig() if motion is None else motion
    key = (dump_yaml(model), float(amplitude), repr(motion))
    if key not in _TABLES:
        # thesis: its cable-length command from this model's home, on its original cables (for the thesis
        # manipulator the ch. 8 trajectory itself); otherwise the scenario's own motion
        reference = motion_from_config(model, motion, amplitude)
        built = []

        def solve():
            built.append(build_tables(reference, velocity_convention="drake"))
            return built[0].grid
        grid = cache.arrays("reference-tables", "\n".join([key[0], repr(key[1]), key[2], TABLES_SOURCE]), solve)
        _TABLES[key] = built[0] if built else build_tables(reference, velocity_convention="drake", grid=grid)
    return _TABLES[key]


def _add_ctc(builder, station: Station, strokes_full, rates_full) -> None:
    s, model, mp = station.scenario, station.model, station.model_plant
    n = len(model.cables)
    both = s.ctc.drive_loop_cables
    driven = list(s.ctc.cables) or [k for k in range(1, n + 1) if both or k not in station.loop_cables]
    overlap = sorted(set(driven) & set(station.loop_cables))
    if overlap and not both:
        raise ScenarioError(f"cables {overlap} are driven by both the CTC and the loop law: give disjoint sets, "
                            f"or ctc.drive_loop_cables: true to command their rest lengths too")
    station.ctc_cables = driven
    try:
        ref = builder.AddSystem(ReferenceTrajectorySource(tables=reference_tables(model, s.ctc.amplitude, s.motion)))
    except ModelError as e:
        raise ScenarioError(f"CTC: {e}") from None
    ref.set_name("reference")
    station.reference = ref
    ref_ports = {p: ref.GetOutputPort(p) for p in ("q_desired", "v_desired", "a_desired")}
    expand, prescribed = None, ()
    if station.driven_base is not None:
        # the reference moves the structure; the base rows follow their home (the PD servo moves them)
        expand = _base_expansion(station)
        D, y0 = expand
        for p in ref_ports:
            aff = builder.AddSystem(AffineSystem(D=D, y0=y0 if p == "q_desired" else np.zeros(len(y0))))
            builder.Connect(ref_ports[p], aff.get_input_port())
            ref_ports[p] = aff.get_output_port()
        prescribed = mp.v_index[station.driven_base.coordinates]
    builder.ExportOutput(ref_ports["q_desired"], "reference.q")
    try:
        ctc = ComputedTorqueController(
            mp.plant, mp.attachments, cable_law.cable_parameters(model), station.rest_lengths, mp.q_index,
            mp.v_index, driven, CtcGains(s.ctc.kp, s.ctc.ki, s.ctc.kd), s.ctc.sample_period,
            bilateral=station.bilateral, t_min=s.ctc.t_min, t_max=s.ctc.t_max if s.ctc.t_max > 0 else math.inf,
            hold=s.ctc.hold if s.ctc.sample_period > 0 else "value", plant_step=float(s.plant.time_step),
            reference=_reference_at(ref, expand), invert_at=s.ctc.invert_at, prescribed_velocities=prescribed,
            loop_strokes=s.ctc.loop_strokes)
    except ControllerSettingError as e:
        raise ScenarioError(str(e)) from None
    station.ctc = ctc
    if s.ctc.replay:
        step = s.ctc.sample_period or 1e-3
        times = np.arange(0.0, s.duration + step + 1e-12, step)
        history = replay_rest_lengths(ctc, _reference_at(ref, expand), times)
        # linear between the samples as an order-2 B-spline (C++; ~8 B per value where a first-order-hold
        # PiecewisePolynomial keeps a Polynomial per value and segment; the same line to 1e-15)
        knots = np.r_[times[0], times, times[-1]]
        src = builder.AddSystem(TrajectorySource(BsplineTrajectory(BsplineBasis(2, knots),
                                                                   [row.reshape(-1, 1) for row in history])))
        src.set_name("ctc_replay")
        builder.Connect(src.get_output_port(), station.cables.GetInputPort("rest_lengths"))
        builder.ExportOutput(src.get_output_port(), "ctc.rest_lengths")
        station.notes.append(f"CTC replay: the law's rest lengths along the reference, every {step:g} s, "
                             f"applied open loop")
        return
    builder.AddSystem(ctc)
    ctc.set_name("ctc")
    builder.Connect(mp.plant.get_state_output_port(), ctc.GetInputPort("state"))
    for port in ("q_desired", "v_desired", "a_desired"):
        builder.Connect(ref_ports[port], ctc.GetInputPort(port))
    if strokes_full is not None:
        builder.Connect(strokes_full, ctc.GetInputPort("strokes"))
        builder.Connect(rates_full, ctc.GetInputPort("stroke_rates"))
    fused = station.fused_loop
    if ctc.hold == "rate" and ctc.period > 0 and fused is not None and fused.spool_rates is not None:
        # the held spool speed integrated at the plant's step, in the loop's piezo block
        builder.Connect(ctc.GetOutputPort("rest_length_rates"), fused.spool_rates)
        builder.Connect(fused.rest_lengths, ctc.GetInputPort("rest_lengths"))
        commanded = fused.rest_lengths
    elif ctc.hold == "rate" and ctc.period > 0:
        # the held spool speed integrated at the plant's step: rest lengths = rest0 + sum(rate dt)
        dt, n_c = float(s.plant.time_step), len(model.cables)
        eye = np.eye(n_c)
        ramp = AffineSystem(eye if dt > 0 else np.zeros((n_c, n_c)), eye * (dt if dt > 0 else 1.0),
                            np.zeros(n_c), eye, np.zeros((n_c, n_c)), station.rest_lengths, dt)
        ramp.set_name("ctc_spools")
        builder.AddSystem(ramp)
        builder.Connect(ctc.GetOutputPort("rest_length_rates"), ramp.get_input_port())
        builder.Connect(ramp.get_output_port(), ctc.GetInputPort("rest_lengths"))
        commanded = ramp.get_output_port()
    else:
        commanded = ctc.GetOutputPort("rest_lengths")
    builder.Connect(commanded, station.cables.GetInputPort("rest_lengths"))
    builder.ExportOutput(commanded, "ctc.rest_lengths")
    builder.ExportOutput(ctc.GetOutputPort("status"), "ctc.status")
