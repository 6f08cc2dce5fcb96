"""The runner: advance a station, log its named ports, summarise, write the results complete or not at all.

``run`` wraps the station's diagram with one ``VectorLogSink`` on the ports it has, stacked by one
``Multiplexer`` (publish period ``scenario.log_period``, never every step; one logger, not one per port:
every leaf system costs the step loop ~0.5 us per plant step even when idle), fixes the inputs nobody
drives (the top wrench: zero), applies ``scenario.simulator`` (Drake's ``SimulatorConfig``), seeds
Drake's random sources (sensor noise, a noisy-sensor fault) from ``scenario.seed`` (the disturbance
noises keep their own seeds), advances with a tqdm progress bar and returns the time series and a summary:

``sim_time_s``, ``wall_s``, ``cpu_s``, ``steps``, ``realtime_factor``; ``max_tracking_error_m`` (largest
distance of the top platform frame from the reference) and ``max_tracking_error_deg`` (largest angle of
R_ref^T R), per axis in ``tracking_error``; ``stroke_saturations`` (logged samples with a commanded
stroke at or beyond a limit, all loop cables) and per cable; ``min_tension_N``; ``iff_energy_J`` = the
integral of sum_i F_i d(delta_i)/dt over the run (trapezoid on the logged power; > 0 = dissipated).
Logged quantities are sampled at the log period: counts and integrals are over those samples.

Loss of equilibrium (``scenario.monitor``, :mod:`tensdrake.diagrams.experiments.monitor`: a non-finite state,
energy growth, the pose far from the reference, a slack cable; checked every log period) stops the
run at the check that sees it: the time series up to there are kept, and the summary says
``complete: false`` and ``stopped: {time_s, cause, value, limit, diagnostic}`` (a run that ends
normally: ``complete: true``, ``stopped: null``). Drake's own NaN error becomes the same stop (cause ``non_finite``) when the monitor is on.

``write_results`` writes ``timeseries.npz``, ``scenario.yaml`` (the run reproduces from it alone) and
``summary.json`` last, each atomically; ``check_writable`` fails before a run, not after it.
"""

from __future__ import annotations

import gc
import math
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer
from tqdm import tqdm

from tensdrake import checks
from tensdrake.control.iff import power as iff_power
from tensdrake.errors import RunFailure
from tensdrake.io import atomic_write, check_writable, package_versions, write_json
from tensdrake.kinematics import rpy_matrix
from tensdrake.model import ModelError
from tensdrake.systems.actuators.piezo import saturated_samples
from tensdrake.systems.controllers.loop import settle_fused_highpass
from tensdrake.systems.disturbances import BASE_NAMES
from tensdrake.systems.monitor import Trip
from tensdrake.systems.sensors.force import settle_force_sensor

from ..scenario import Scenario, disturbance_name, disturbance_timing, loop_law_name, save_scenario
from ..station import Station
from .monitor import add_monitor

# exported port -> name in timeseries.npz
LOGGED = {"plant.state": "state", "cable.tensions": "tensions", "cable.lengths": "lengths",
          "platform.pose": "platform_pose", "platform.velocity": "platform_velocity",
          "reference.q": "q_reference", "ctc.rest_lengths": "rest_lengths", "ctc.status": "ctc_status",
          "sensor.tensions": "sensed_tensions", "iff.strokes": "commanded_strokes", "piezo.strokes": "strokes",
          "piezo.stroke_rates": "stroke_rates", "disturbance.top_wrench": "top_wrench",
          "base.pose": "base_pose",
          "body.pose": "body_pose", "body.velocity": "body_velocity"}
RECORDING_FPS = 64.0


class RunError(RunFailure):
    """The run left the physical range (a non-finite state): usually a time step above the stable one.
    ``time``: when Drake stopped (None: found non-finite in the logs afterwards); ``drake``: its words.

    Args:
        message: the one-line explanation.
        time: s, when Drake stopped (None: found in the logs afterwards).
        drake: Drake's own words.
    """

    def __init__(self, message: str, time: float | None = None, drake: str = ""):
        super().__init__(message)
        self.time, self.drake = time, drake


@dataclass
class RunResult:
    """What a station run returns (:func:`run`); :func:`write_results` stores it.

    ``result.column("tensions", "C9")`` is one column by its label.

    Attributes:
        scenario: The settings that ran (:class:`~tensdrake.diagrams.scenario.Scenario`).
        t: Sample times, s (one row of every series each ``scenario.log_period``).
        series: Name -> array (samples, columns): ``q`` and ``v`` (model order, Drake's velocities),
            ``tensions`` (N) and ``lengths`` (m) of every cable, ``platform_pose`` and
            ``platform_velocity``, ``q_reference``, ``rest_lengths``, ``ctc_status``, the loop cables'
            ``sensed_tensions``, ``commanded_strokes``, ``strokes``, ``stroke_rates`` and ``power``, the
            disturbance's ``top_wrench`` and ``base_pose``: those the station has.
        q_names: The coordinates' names (the same as ``names["q"]``).
        summary: The run's figures (the module docstring lists them), as written to summary.json.
        steps: Discrete updates, or integrator steps of a continuous plant.
        html: The Meshcat replay when recorded, else None.
        notes: What the station said about its set-up.
        names: Series name -> one label per column (``tensions``: ``C1`` ..; ``q``: ``top.roll`` ..).
        units: Series name -> its unit, one string, or one per column where they differ (``q``: rad, m).
    """
    scenario: Scenario
    t: np.ndarray
    series: dict[str, np.ndarray]
    q_names: list[str]
    summary: dict
    steps: int
    html: str | None = None
    notes: list[str] = field(default_factory=list)
    names: dict[str, list[str]] = field(default_factory=dict)
    units: dict[str, str | list[str]] = field(default_factory=dict)

    def column(self, series: str, name: str) -> np.ndarray:
        """The column of ``series`` labelled ``name`` (e.g. ``column("tensions", "C9")``).

        Args:
            series: the series' name (a key of ``series``).
            name: the column's label (see ``names``).

        Returns:
            The column, one value per sample, in the series' unit.

        Raises:
            KeyError: no such series or column.
        """
        if series not in self.series:
            raise KeyError(f"no series {series!r} in this run: {', '.join(self.series)}")
        labels = self.names[series]
        if name not in labels:
            raise KeyError(f"{series} has no column {name!r}: {', '.join(labels)}")
        return self.series[series][:, labels.index(name)]


def series_labels(station: Station, keys) -> tuple[dict[str, list[str]], dict[str, str | list[str]]]:
    """(names, units) of the logged series ``keys`` of ``station``: one label per column, and the unit
    (one string, or one per column where they differ).

    Args:
        station: the station that ran.
        keys: the series' names.

    Returns:
        ``(names, units)``: series name -> column labels, and series name -> unit(s).
    """
    kin, model = station.model_plant.kinematics, station.model
    cables = [c.name for c in model.cables]
    loop = [cables[k - 1] for k in station.loop_cables]
    # the platform's pose and velocity under its free joint's names, as in q and v
    top = model.joint_of(station.top_platform).name if station.top_platform else "platform"
    pose = [f"{top}.{a}" for a in ("roll", "pitch", "yaw", "x", "y", "z")]
    velocity = [f"{top}.{a}" for a in ("wx", "wy", "wz", "vx", "vy", "vz")]
    table = {"q": (kin.q_names, kin.q_units), "v": (kin.v_names, kin.v_units),
             "q_reference": (kin.q_names, kin.q_units),
             "tensions": (cables, "N"), "lengths": (cables, "m"), "rest_lengths": (cables, "m"),
             "platform_pose": (pose, ["rad"] * 3 + ["m"] * 3), "platform_velocity": (velocity, ["rad/s"] * 3 + ["m/s"] * 3),
             "ctc_status": (["allocation_misses", "max_residual"], ["samples", "N or N m"]),
             "sensed_tensions": (loop, "N"), "commanded_strokes": (loop, "m"), "strokes": (loop, "m"),
             "stroke_rates": (loop, "m/s"), "power": (loop, "W"),
             "top_wrench": (["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"], ["N"] * 3 + ["N m"] * 3),
             "base_pose": (list(BASE_NAMES), ["m"] * 3 + ["rad"] * 3),
             "body_pose": ([f"{station.disturbed_body}.{a}" for a in ("roll", "pitch", "yaw", "x", "y", "z")],
                           ["rad"] * 3 + ["m"] * 3),
             "body_velocity": ([f"{station.disturbed_body}.{a}" for a in ("vx", "vy", "vz", "wx", "wy", "wz")],
                               ["m/s"] * 3 + ["rad/s"] * 3)}
    names, units = {}, {}
    for key in keys:
        n, u = table[key]
        names[key] = list(n)
        u = u if isinstance(u, str) else list(u)
        units[key] = u[0] if not isinstance(u, str) and len(set(u)) == 1 else u
    return names, units


def labelled(arrays: dict[str, np.ndarray], names: dict, units: dict) -> dict[str, np.ndarray]:
    """``arrays`` with ``X.names`` and ``X.unit`` beside every labelled ``X`` (and ``t.unit``), for np.savez.

    Args:
        arrays: name -> array.
        names: series name -> column labels.
        units: series name -> unit(s).

    Returns:
        The arrays with the label and unit arrays added.
    """
    out = dict(arrays)
    if "t" in arrays:
        out["t.unit"] = np.array("s")
    for key in arrays:
        if key in names:
            out[f"{key}.names"] = np.array(names[key])
            out[f"{key}.unit"] = np.array(units[key])
    return out


def _terminated(status) -> bool:
    return status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition


def _advance(simulator, duration: float, progress: bool) -> None:
    """AdvanceTo in chunks so a progress bar (stderr, after 2 s of wall time) can follow; one call without
    it (chunk ends would make a continuous integrator take extra, shorter steps). Returns early when the
    monitor stops the run."""
    t0 = simulator.get_context().get_time()
    if not progress:
        simulator.AdvanceTo(t0 + duration)
        return
    chunks = 200
    with tqdm(total=duration, unit="s", desc="simulated", file=sys.stderr, delay=2.0,
              bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s sim [{elapsed}<{remaining}]") as bar:
        done = 0.0
        for k in range(1, chunks + 1):
            status = simulator.AdvanceTo(t0 + duration * k / chunks)
            now = simulator.get_context().get_time() - t0
            bar.update(now - done)
            done = now
            if _terminated(status):
                return


@contextmanager
def _no_cyclic_gc():
    """Python's cycle collector off while Drake steps: the step loop's callbacks make only short-lived,
    acyclic objects (freed by reference counting), yet their allocations trigger collections that walk
    every object the imports made (measured: 2-8 % of a closed-loop run). Restored afterwards."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def _initial(model, values, what: str, size: int) -> np.ndarray:
    return checks.vector(values, size, f"{model.name}: initial {what}", ModelError, "the model")


def run(station: Station, progress: bool = True, meshcat=None, record: bool = False,
        realtime_rate: float = 0.0, build_s: float = 0.0) -> RunResult:
    """Advance a station for its scenario's duration from its initial state.

    Args:
        station: What :func:`~tensdrake.diagrams.station.build_station` built.
        progress: A progress bar on stderr (after 2 s of wall time).
        meshcat: The Meshcat the station was built with, to record into.
        record: Record the run in ``meshcat`` and return the replay's HTML.
        realtime_rate: Pace of the simulation (1 = real time, as in a live Meshcat view; 0 = as fast as it goes).
        build_s: Wall time already spent building, s (added to the summary's ``build_s``).

    Returns:
        A :class:`RunResult`: the time series with their column labels and units, and the summary.

    Raises:
        RunError: The run diverged (a non-finite state) and no monitor was there to stop it.
    """
    s, model, mp = station.scenario, station.model, station.model_plant
    t_build = time.perf_counter()
    builder = DiagramBuilder()
    inner = builder.AddSystem(station.diagram)
    logged = {key: inner.GetOutputPort(port) for port, key in LOGGED.items() if inner.HasOutputPort(port)}
    stack = builder.AddSystem(Multiplexer([p.size() for p in logged.values()]))
    stack.set_name("logged_ports")
    for i, p in enumerate(logged.values()):
        builder.Connect(p, stack.get_input_port(i))
    logger = LogVectorOutput(stack.get_output_port(), builder, s.log_period)
    monitor = add_monitor(builder, inner, station, s.monitor, s.log_period, s.duration)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if station.plant.time_step() == 0:
        ApplySimulatorConfig(s.simulator, simulator)
    simulator.set_target_realtime_rate(realtime_rate)
    context = simulator.get_mutable_context()
    diagram.SetRandomContext(context, RandomGenerator(int(s.seed)))
    ictx = inner.GetMyMutableContextFromRoot(context)
    for i in range(inner.num_input_ports()):
        port = inner.get_input_port(i)
        if not port.HasValue(ictx):
            port.FixValue(ictx, np.zeros(port.size()))      # no disturbance: zero wrench
    pctx = station.plant.GetMyMutableContextFromRoot(context)
    if s.initial_q:
        mp.set_positions(pctx, _initial(model, s.initial_q, "q", model.dof))
    if s.initial_v:
        station.plant.SetVelocities(pctx, mp.v_to_plant(_initial(model, s.initial_v, "v",
                                                                 station.plant.num_velocities())))
    if station.loop_cables and s.sensor.start == "settled":
        tensions = inner.GetOutputPort("cable.tensions").Eval(ictx)
        if station.fused_loop is not None:
            settle_fused_highpass(station.fused_loop, context, tensions)
        else:
            settle_force_sensor(station.diagram, context, tensions, np.array(station.loop_cables) - 1, s.sensor)
    build_s += time.perf_counter() - t_build

    if record:
        meshcat.DeleteRecording()
        meshcat.StartRecording(frames_per_second=RECORDING_FPS)
    dt = station.plant.time_step()
    hint = f" with time step {dt:g} s: use a smaller one" if dt > 0 else ""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        with _no_cyclic_gc():
            simulator.Initialize()
            _advance(simulator, s.duration, progress)
    except (RuntimeError, ValueError) as e:
        # a NaN in Drake, or a controller commanding an impossible rest length: both mean divergence
        if "nan" not in str(e).lower() and "commanded rest length" not in str(e):
            raise
        drake = str(e).splitlines()[0].rstrip(".")
        law = loop_law_name(s.controller)
        if law is not None:
            # measured: ctc+dvf at 2000 N s/m diverges at 1e-4 and 2e-5 s alike (docs/guide/station.md)
            hint += (f"{';' if hint else ''} or a {law} gain outside its stable range, which diverges at any step "
                     f"(`tensdrake tune manipulator --plant pa2 --law {law} "
                     f"--with-highpass --with-ctc`)")
        if monitor is None:
            raise RunError(f"{model.name}: the run diverged at t = {context.get_time():.4g} s{hint} (drake: {drake})",
                           float(context.get_time()), drake) from None
        t_stop = float(context.get_time())
        monitor.trip = Trip(t_stop, "non_finite", math.nan, math.nan,
                            f"{model.name}: loss of equilibrium at t = {t_stop:.6g} s (non_finite): the run diverged"
                            f"{hint} (drake: {drake})")
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    trip = monitor.trip if monitor is not None else None
    if trip is not None and trip.cause != "non_finite":
        times = logger.FindLog(context).sample_times()   # the stopping state itself, if the last sample is older
        if not len(times) or times[-1] < context.get_time():
            logger.ForcedPublish(logger.GetMyContextFromRoot(context))
    html = None
    if record:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        html = meshcat.StaticHtml()
    steps = (simulator.get_num_discrete_updates() + simulator.get_num_unrestricted_updates() if dt > 0
             else simulator.get_integrator().get_num_steps_taken())

    log = logger.FindLog(context)
    t = np.array(log.sample_times())
    data, series, row = log.data(), {}, 0
    for key, p in logged.items():
        series[key] = np.ascontiguousarray(data[row:row + p.size()].T)
        row += p.size()
    del data
    nq = station.plant.num_positions()
    X = series.pop("state")
    series["q"], series["v"] = mp.q_from_plant(X[:, :nq].T).T, mp.v_from_plant(X[:, nq:].T).T
    if "stroke_rates" in series:
        # the loops' power F_i d(delta_i)/dt (eq. 8.6) from the logged true tensions and stroke rates
        series["power"] = iff_power(series["tensions"][:, np.array(station.loop_cables) - 1], series["stroke_rates"])
    finite = np.all(np.isfinite(series["q"]), axis=1) & np.all(np.isfinite(series["v"]), axis=1)
    if not finite.all():
        if trip is None:
            raise RunError(f"{model.name}: the state became non-finite{hint}")
        keep = int(np.argmin(finite))          # the samples before the first non-finite one
        t = t[:keep]
        series = {k: v[:keep] for k, v in series.items()}
    summary = summarise(station, t, series)
    summary.update({"complete": trip is None, "stopped": trip.as_dict() if trip else None,
                    "monitor_checks": monitor.checks if monitor is not None else 0})
    summary.update({"sim_time_s": float(context.get_time()), "wall_s": wall, "cpu_s": cpu, "build_s": build_s,
                    "steps": int(steps), "realtime_factor": float(context.get_time()) / wall if wall > 0 else math.inf,
                    "samples": int(len(t)), "duration_s": float(s.duration), "time_step_s": float(dt),
                    "log_period_s": s.log_period, "versions": package_versions()})
    names, units = series_labels(station, series)
    return RunResult(s, t, series, list(mp.kinematics.q_names), summary, int(steps), html, list(station.notes),
                     names, units)


def error_series(q, q_ref, q_names: list[str], joint: str) -> tuple[np.ndarray, np.ndarray]:
    """Per sample: the top platform's position error (m) and roll-pitch-yaw differences (deg) against
    the reference, from the model-order coordinates of its free joint.

    Args:
        q: the coordinates, (samples, nq), model order.
        q_ref: the reference coordinates, same shape.
        q_names: the coordinates' names.
        joint: the top platform's free joint.

    Returns:
        ``(position, rpy)``: (samples, 3) in m and (samples, 3) in deg.
    """
    start = q_names.index(f"{joint}.roll")
    a, r = q[:, start:start + 6], q_ref[:, start:start + 6]
    return a[:, 3:] - r[:, 3:], np.degrees(a[:, :3] - r[:, :3])


def tracking_errors(q, q_ref, q_names: list[str], joint: str) -> dict:
    """Top-platform errors against the reference (model-order coordinates of its free joint): position
    distance (m), rotation angle of R_ref^T R (deg), and per axis (m, and rpy differences in deg).

    Args:
        q: the coordinates, (samples, nq), model order.
        q_ref: the reference coordinates, same shape.
        q_names: the coordinates' names.
        joint: the top platform's free joint.

    Returns:
        ``max_m``, ``max_deg`` and ``axes`` (``x_m``, ``y_m``, ``z_m``, ``roll_deg``, ``pitch_deg``,
        ``yaw_deg``: each the largest absolute error).
    """
    start = q_names.index(f"{joint}.roll")
    a, r = q[:, start:start + 6], q_ref[:, start:start + 6]
    dp, drpy = error_series(q, q_ref, q_names, joint)
    ang = np.array([np.arccos(np.clip((np.trace(rpy_matrix(y).T @ rpy_matrix(x)) - 1.0) / 2.0, -1.0, 1.0))
                    for x, y in zip(a[:, :3], r[:, :3])])
    axes = {f"{k}_m": float(np.max(np.abs(dp[:, i]), initial=0.0)) for i, k in enumerate("xyz")}
    axes.update({f"{k}_deg": float(np.max(np.abs(drpy[:, i]), initial=0.0)) for i, k in enumerate(("roll", "pitch", "yaw"))})
    return {"max_m": float(np.max(np.linalg.norm(dp, axis=1), initial=0.0)),
            "max_deg": float(np.degrees(np.max(ang, initial=0.0))), "axes": axes}


def summarise(station: Station, t: np.ndarray, series: dict) -> dict:
    """The run's figures from its logs (the module docstring lists them), with its warnings.

    Args:
        station: the station that ran.
        t: the sample times, s.
        series: the logged series (``q``, ``tensions``, ...).

    Returns:
        The summary (without the timing and completion entries :func:`run` adds).
    """
    s = station.scenario
    out = {"structure": station.model.name, "controller": s.controller, "disturbance": disturbance_name(s),
           "bilateral": station.bilateral, "rest_lengths_source": station.rest_lengths_source,
           "notes": list(station.notes), "max_tracking_error_m": None, "max_tracking_error_deg": None,
           "tracking_error": None, "stroke_saturations": 0, "stroke_saturations_per_cable": {},
           "iff_energy_J": None}
    tens = series["tensions"]
    out["min_tension_N"] = float(np.min(tens)) if tens.size else None
    out["max_tension_N"] = float(np.max(tens)) if tens.size else None
    if "q_reference" in series and station.top_platform is not None:
        joint = station.model.joint_of(station.top_platform).name
        e = tracking_errors(series["q"], series["q_reference"], station.model_plant.kinematics.q_names, joint)
        out.update(max_tracking_error_m=e["max_m"], max_tracking_error_deg=e["max_deg"], tracking_error=e["axes"])
    if "commanded_strokes" in series:
        sat = saturated_samples(series["commanded_strokes"], s.piezo)
        out["stroke_saturations"] = int(sat.sum())
        out["stroke_saturations_per_cable"] = {str(k): int(c) for k, c in zip(station.loop_cables, sat)}
    if "power" in series and len(t) > 1:
        out["iff_energy_J"] = float(np.trapezoid(series["power"].sum(axis=1), t))
        if "strokes" in series and len(series["strokes"]):
            # the part of it that is the start tensions' work on the strokes' net change: elastic energy
            # the strokes stored or released, not damping
            loop = series["tensions"][0, np.array(station.loop_cables) - 1]
            out["iff_energy_stored_J"] = float(np.sum(loop * (series["strokes"][-1] - series["strokes"][0])))
    if station.ctc is not None and "ctc_status" in series and len(series["ctc_status"]):
        misses, residual = series["ctc_status"][-1]
        out["ctc"] = {"cables": station.ctc_cables, "sample_period_s": s.ctc.sample_period,
                      "allocation_misses": int(misses), "max_residual": float(residual)}
    elif station.ctc is not None:
        out["ctc"] = {"cables": station.ctc_cables, "sample_period_s": s.ctc.sample_period, "replay": s.ctc.replay}
    out["slack_cables"] = ([] if station.bilateral or not tens.size else
                           [k + 1 for k in np.flatnonzero(np.min(tens, axis=0) <= 0.0)])
    out["warnings"] = result_warnings(out, s)
    return out


def injection_cause(scenario: Scenario) -> str:
    """Why a vibration loop may have put energy in, as far as the scenario tells: with the CTC moving the
    structure, the loop also answers the tension swing of the motion, and below the force sensor's high-pass
    corner the high-passed law is no damper (the same loop at rest may well dissipate); otherwise a gain
    outside the law's dissipative range.

    Args:
        scenario: the scenario that ran.

    Returns:
        The reason, one clause (the end of a warning).
    """
    gain = "a gain outside its dissipative range (`tensdrake tune` finds a stable one)"
    hp = scenario.sensor.highpass_hz
    if not moves(scenario):
        # at rest the loop sees only slow tension changes (the settling from the start state)
        return (f"the loop answered a slow tension change (the settling from the start state) below the force "
                f"sensor's high-pass corner ({hp:g} Hz), where the high-passed law is no damper; or {gain}"
                if hp > 0 else gain)
    below = (f", below the force sensor's high-pass corner ({hp:g} Hz), where the high-passed law is no damper"
             if hp > 0 and 1.0 / scenario.motion.period < hp else "")
    return (f"while the CTC moved the structure the loop also answered the loop cables' tension swing along the "
            f"motion (period {scenario.motion.period:g} s){below}; or {gain}")


def moves(scenario: Scenario) -> bool:
    """Whether the run moves the structure along its motion: a CTC, and a run that lasts past the motion's
    start.

    Args:
        scenario: the scenario.

    Returns:
        True if the structure moves.
    """
    return scenario.controller.startswith("ctc") and scenario.duration > scenario.motion.start


def result_warnings(summary: dict, scenario: Scenario) -> list[str]:
    """What in a run's summary contradicts what the run is for, one sentence each: a vibration loop that
    put energy into the structure, tension-only cables that went slack, strokes at the piezo's limit.

    Args:
        summary: the run's summary.
        scenario: the scenario that ran.

    Returns:
        The warnings (also those on the disturbance's timing), one sentence each.
    """
    out = disturbance_timing(scenario)
    if scenario.controller.startswith("ctc") and not moves(scenario):
        out.append(f"the run ends at {scenario.duration:g} s, before the motion starts ({scenario.motion.start:g} s): "
                   f"the CTC held the start pose, nothing was tracked along the motion")
    energy = summary.get("iff_energy_J")
    if energy is not None and energy < 0:
        gains = ", ".join(f"{g:g}" for g in scenario.loop.gains)
        stored = summary.get("iff_energy_stored_J")
        part = (f"; {-stored:.3g} J of it is the start tensions' work on the strokes' net change (stored in the "
                f"structure, not lost)" if stored is not None and stored < 0 else "")
        out.append(f"the {loop_law_name(scenario.controller).upper()} loop injected {-energy:.3g} J into the structure "
                   f"(loop energy < 0) at gain {gains}{part}: {injection_cause(scenario)}")
    if summary.get("slack_cables"):
        k = summary["slack_cables"]
        out.append(f"tension-only cable{'s' if len(k) > 1 else ''} {', '.join(map(str, k))} went slack "
                   f"(tension down to {summary['min_tension_N']:.3g} N)")
    if summary.get("stroke_saturations"):
        per = {c: n for c, n in summary.get("stroke_saturations_per_cable", {}).items() if n}
        out.append(f"the piezo strokes reached their limit (+-{1e6 * scenario.piezo.half_range:.3g} um) in "
                   f"{summary['stroke_saturations']} logged samples (cable{'s' if len(per) > 1 else ''} "
                   f"{', '.join(per)})")
    return out


def run_to(station: Station, out_dir, html_path=None, **run_options) -> dict:
    """Check that ``out_dir`` (and ``html_path``) can be written, run, then write the results; the summary.

    Args:
        station: what :func:`~tensdrake.diagrams.station.build_station` built.
        out_dir: the results folder.
        html_path: the Meshcat replay's file, or None (no recording).
        **run_options: passed to :func:`run`.

    Returns:
        The summary as written to summary.json.

    Raises:
        TensdrakeError: a path cannot be written (before the run).
        RunError: the run diverged and no monitor stopped it.
    """
    check_writable(out_dir, "out", directory=True)
    if html_path is not None:
        check_writable(html_path, "record", directory=False)
    result = run(station, record=html_path is not None, **run_options)
    return write_results(result, out_dir, html_path)


def write_results(result: RunResult, out_dir, html_path=None) -> dict:
    """timeseries.npz, scenario.yaml, the replay (if any), then summary.json: a folder with a summary is
    complete.

    Args:
        result: the run.
        out_dir: the results folder (created if missing).
        html_path: the replay's file, or None.

    Returns:
        The summary as written, with ``files``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "timeseries.npz", "wb") as f:
        np.savez(f, **labelled({"t": result.t, **result.series}, result.names, result.units),
                 q_names=np.array(result.q_names))
    save_scenario(result.scenario, out / "scenario.yaml")
    files = {"timeseries": str(out / "timeseries.npz"), "scenario": str(out / "scenario.yaml")}
    if html_path is not None and result.html is not None:
        with atomic_write(html_path) as f:
            f.write(result.html)
        files["recording"] = str(html_path)
    summary = dict(result.summary)
    summary["files"] = files
    write_json(out / "summary.json", summary)
    return summary
