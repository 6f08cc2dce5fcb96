"""Passive simulation of a model (plant + cables, no controller) from its initial state, with logs.

``simulate`` runs a discrete plant (``time_step`` > 0; ``None`` picks a stable step from the modes) or a
continuous one (``time_step`` = 0, Drake's error-controlled integrator). A given discrete step above
the explicit stability limit (:func:`step_limit`) is refused unless forced. It logs q, v (model order),
tensions and lengths at ``log_period``, optionally drives Meshcat and records a replayable HTML, and
reports the cost: wall time, steps and the real-time factor. ``write_outputs`` stores a run atomically.

The run is the passive station (``tensdrake.diagrams.station``, controller ``none``) advanced by the one runner
(``tensdrake.diagrams.experiments.run``), the same code path as the closed-loop runs; this module keeps the
passive command's checks, step choice and messages.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from tensdrake import checks
from tensdrake.cable_law import cable_parameters, tension
from tensdrake.errors import RunFailure
from tensdrake.io import atomic_write, package_versions, write_json
from tensdrake.kinematics import Kinematics
from tensdrake.modal import modal_analysis
from tensdrake.model import ModelError, Tensegrity
from tensdrake.systems.monitor import MonitorConfig

from .equilibrium import EquilibriumError, home_rest_lengths
from .experiments.run import RunError, _initial, labelled, run as run_station
from .modes import linearized_state_matrix, multibody_modes
from .plant import build_diagram
from .scenario import Scenario, scenario_model
from .station import build_station, operating_rest_lengths

# The discrete plant applies cable forces (stiffness and damping) explicitly, with the velocity updated
# before the position (symplectic Euler). For a mode x'' + 2 zeta omega x' + omega^2 x = 0 that map is
# stable iff (omega dt)^2 + 4 zeta omega dt < 4, i.e. omega dt < 2 (sqrt(1 + zeta^2) - zeta): 2 undamped,
# ~1.3 for the damped top modes of the thesis structures (the limit is sharp: tests/test_simulation.py
# runs the planar example at 0.98 and 1.02 of it). The automatic step is 1.0 / omega_max: a margin of
# ~30 % or more below the limit, for the nonlinearity the linear modes do not see, and at most
# STABLE_LIMIT_FRACTION of the limit: a heavily damped top mode (zeta > 0.75) puts 1 / omega above it
# (manipulator-prestressed: 7.26e-5 s against a limit of 6.96e-5 s, and a passive run went slack in 20 ms).
STABLE_OMEGA_DT = 1.0
STABLE_LIMIT_FRACTION = 0.9
MAX_TIME_STEP = 1e-3  # s: the automatic step never exceeds it (the thesis's solver step)
DEFAULT_INTEGRATOR, DEFAULT_ACCURACY, DEFAULT_MAX_STEP = "runge_kutta3", 1e-3, 1e-3   # continuous plant
RECORDING_FPS = 64.0  # = the visualisers' default publish rate, so every frame is a published state
PASSIVE_SERIES = ("q", "v", "tensions", "lengths")


class SimulationError(RunFailure):
    """The run left the physical range (non-finite state). ``cause`` names the likely reason:
    ``"time_step"`` (a given step above the automatic stable one), ``"initial_state"`` (a stable step,
    but the start lies far from the equilibrium), or ``None`` (the motion left the linear range).

    Args:
        message: the one-line explanation.
        cause: ``time_step``, ``initial_state`` or None.
    """

    def __init__(self, message: str, cause: str | None = None):
        super().__init__(message)
        self.cause = cause


class TimeStepError(ModelError):
    """A discrete step above the explicit stability limit (run it anyway with ``force=True``).

    Args:
        message: the one-line explanation.
        limit: the :class:`StepLimit`.
        time_step: the step refused, s.
    """

    def __init__(self, message: str, limit: "StepLimit", time_step: float):
        super().__init__(message)
        self.limit, self.time_step = limit, time_step


@dataclass(frozen=True)
class StepLimit:
    """The discrete plant's step bounds from the linear modes (all cables counted taut).

    Args:
        limit: s: above it the explicit cable forces make the step unstable.
        stable: s: the automatic step (STABLE_OMEGA_DT / omega_max, at most STABLE_LIMIT_FRACTION of the
            limit and MAX_TIME_STEP).
        frequency_Hz: the mode that sets the limit (nan: no elastic mode).
        damping_ratio: its damping ratio.
        source: where the modes were taken.
    """
    limit: float           # s: above it the explicit cable forces make the step unstable
    stable: float          # s: the automatic step (STABLE_OMEGA_DT / omega_max, at most STABLE_LIMIT_FRACTION
                           # of the limit and MAX_TIME_STEP)
    frequency_Hz: float    # the mode that sets the limit (nan: no elastic mode)
    damping_ratio: float
    source: str            # where the modes were taken

@dataclass
class SimulationSettings:
    """The settings of a passive run, as its summary records them.

    Args:
        structure: the structure's name.
        duration: s.
        time_step: s (0: continuous).
        time_step_source: ``given`` or ``stable step from the modes``.
        bilateral: cables may push.
        rest_lengths_source: where the rest lengths come from.
        integrator: the continuous plant's integrator (None: a discrete plant).
        accuracy: its accuracy (None: a discrete plant).
        max_step: its largest step, s (None: a discrete plant).
        log_period: s between logged samples.
        note: what the rest lengths' choice says.
        initial_state: how the run starts, in words.
        perturb: added to every start coordinate, rad or m.
        initial_q: the start coordinates when they are not the model configuration.
        initial_v: the start velocities, when given.
        step_limit: s, the discrete plant's explicit stability limit (None: continuous).
        forced: the step was taken above the limit on purpose.
    """
    structure: str
    duration: float
    time_step: float                # 0: continuous
    time_step_source: str           # "given", "stable step from the modes"
    bilateral: bool
    rest_lengths_source: str
    integrator: str | None
    accuracy: float | None
    max_step: float | None
    log_period: float
    note: str = ""
    initial_state: str = "model configuration at rest"
    perturb: float = 0.0            # added to every start coordinate (rad or m)
    initial_q: list | None = None   # the start coordinates when they are not the model configuration
    initial_v: list | None = None
    step_limit: float | None = None  # s: explicit stability limit of the discrete plant (None: continuous)
    forced: bool = False             # the step was taken above the limit on purpose


@dataclass
class SimulationResult:
    """A passive run (:func:`simulate`).

    Args:
        t: the sample times, s.
        q: the coordinates, (n, dof), model order.
        v: Drake's generalised velocities, (n, dof), model joint order.
        tensions: (n, cables), N.
        lengths: (n, cables), m.
        sim_time_s: the simulated time, s.
        wall_s: the run's wall time, s.
        build_s: the build's wall time, s.
        steps: discrete updates, or integrator steps of a continuous plant.
        settings: the :class:`SimulationSettings`.
        rest_lengths: the rest lengths it ran with, m (None: the model's).
        html: the Meshcat recording, when asked for.
        q_names: the coordinates' names.
        cpu_s: the run's process CPU time, s (wall time counts other processes' load too).
        names: ``q``, ``v``, ``tensions``, ``lengths`` -> one label per column.
        units: the same keys -> the unit (one, or one per column where they differ).
    """
    t: np.ndarray
    q: np.ndarray            # (n, dof) model order
    v: np.ndarray            # (n, dof) Drake generalised velocities, model joint order
    tensions: np.ndarray     # (n, cables) N
    lengths: np.ndarray      # (n, cables) m
    sim_time_s: float
    wall_s: float
    build_s: float
    steps: int               # discrete updates, or integrator steps for a continuous plant
    settings: SimulationSettings
    rest_lengths: np.ndarray | None = None
    html: str | None = None  # the recording, when asked for
    q_names: list[str] = field(default_factory=list)
    cpu_s: float = math.nan  # process CPU time of the run (wall time counts other processes' load too)
    names: dict = field(default_factory=dict)   # q, v, tensions, lengths -> one label per column
    units: dict = field(default_factory=dict)   # ... -> the unit (one, or one per column where they differ)

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall time."""
        return self.sim_time_s / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> dict:
        """The run's figures, as written to summary.json.

        Returns:
            The summary (settings, timing, steps, versions, final speed, tension range, rest lengths).
        """
        return {"structure": self.settings.structure, "settings": asdict(self.settings),
                "sim_time_s": self.sim_time_s, "wall_s": self.wall_s, "build_s": self.build_s,
                "steps": self.steps, "realtime_factor": self.realtime_factor, "cpu_s": self.cpu_s,
                "samples": int(len(self.t)), "versions": package_versions(),
                "final_max_abs_v": float(np.max(np.abs(self.v[-1]), initial=0.0)) if len(self.v) else 0.0,
                "tension_range_N": [float(np.min(self.tensions)), float(np.max(self.tensions))]
                if self.tensions.size else [0.0, 0.0],
                "rest_lengths_m": None if self.rest_lengths is None else self.rest_lengths.tolist()}


def step_limit(model: Tensegrity, rest_lengths=None) -> StepLimit:
    """The explicit stability limit min_i 2 (sqrt(1 + zeta_i^2) - zeta_i) / omega_i over the modes, and
    the automatic step STABLE_OMEGA_DT / omega_max (at most STABLE_LIMIT_FRACTION of the limit and
    MAX_TIME_STEP).

    The modes are the continuous model's with every cable counted taut (a slack cable may tighten
    during the run), at the static equilibrium, or at the model configuration when there is none (a
    structure that falls). A model with loops is closed there by stiff bushings, which the discrete
    plant's SAP constraints do not have: both figures are then conservative.

    Args:
        model: the structure.
        rest_lengths: the cables' rest lengths, m (None: the model's).

    Returns:
        The :class:`StepLimit`.
    """
    source = "modes at the static equilibrium, every cable taut"
    try:
        modes, _ = multibody_modes(model, rest_lengths=rest_lengths, bilateral=True)
    except EquilibriumError:
        md = build_diagram(model, 0.0, bilateral=True, rest_lengths=rest_lengths, visuals=False)
        modes = modal_analysis(linearized_state_matrix(md, md.model_plant.kinematics.q0), model.dof)
        source = "modes at the model configuration (no static equilibrium), every cable taut"
    if model.loops:
        source += "; loops closed by stiff bushings (conservative for the discrete plant)"
    if not len(modes.frequencies_Hz):
        return StepLimit(math.inf, MAX_TIME_STEP, math.nan, math.nan, source)
    w = 2.0 * math.pi * np.asarray(modes.frequencies_Hz, float)
    z = np.asarray(modes.damping_ratios, float)
    limits = 2.0 * (np.sqrt(1.0 + z * z) - z) / w
    i = int(np.argmin(limits))
    stable = min(MAX_TIME_STEP, STABLE_OMEGA_DT / float(w.max()), STABLE_LIMIT_FRACTION * float(limits[i]))
    return StepLimit(float(limits[i]), stable, float(w[i] / (2.0 * math.pi)), float(z[i]), source)


def stable_time_step(model: Tensegrity, rest_lengths=None, bilateral: bool = False) -> float:
    """The automatic discrete step: STABLE_OMEGA_DT / omega_max, at most STABLE_LIMIT_FRACTION of the
    explicit limit and MAX_TIME_STEP (see :func:`step_limit`; every cable counts taut whatever
    ``bilateral`` says).

    Args:
        model: the structure.
        rest_lengths: the cables' rest lengths, m (None: the model's).
        bilateral: not used (every cable counts taut).

    Returns:
        The step, s.
    """
    return step_limit(model, rest_lengths).stable


def station_step_limit(scenario: Scenario, model: Tensegrity | None = None) -> StepLimit:
    """:func:`step_limit` of the structure a station scenario runs, at its operating rest lengths: the
    passive plant's bound. A closed loop adds feedback on top of the same explicit cable forces, so a
    step above it is unstable with the loops too (the thesis preset at 5e-4 s diverges within 3 ms).

    Args:
        scenario: the station's scenario.
        model: the structure, or None (the scenario's).

    Returns:
        The :class:`StepLimit`.
    """
    model = scenario_model(scenario, model)
    rest_lengths, *_ = operating_rest_lengths(model, scenario)
    return step_limit(model, rest_lengths)


def structure_scenario(structure: str, model: Tensegrity | None = None) -> Scenario:
    """The scenario of a station run on ``structure`` when none is named: the structure's own physics,
    not a preset's. Its cables are tension-only (a model without rest lengths that tension-only cables
    cannot hold is then held by bilateral ones from inverse statics, with a note, as its passive run is),
    and the plant steps at the passive run's automatic stable step (:func:`step_limit`); a loop law acts on
    its piezo cables, whose force sensors start settled. The thesis's bilateral cables, 1e-4 s step, loops
    on cables 7-12 and empty sensor filters belong to its presets (``thesis``), which apply only when named.

    Args:
        structure: a catalog name or a structure file.
        model: the structure, or None (loaded from ``structure``).

    Returns:
        The scenario.
    """
    s = Scenario(structure=structure, bilateral=False)
    plant = copy.deepcopy(s.plant)          # a pybind struct, not a dataclass
    plant.time_step = station_step_limit(s, model).stable
    model = scenario_model(s, model)
    piezo = [i + 1 for i, c in enumerate(model.cables) if c.actuation == "piezo"]
    # a loop law acts on the structure's own piezo cables; their force sensors are on before the run (the
    # thesis's empty high-pass, whose step in the static tension the IFF integrates, is its presets')
    return replace(s, plant=plant, loop=replace(s.loop, cables=piezo) if piezo else s.loop,
                   sensor=replace(s.sensor, start="settled"))


def check_station_time_step(scenario: Scenario, model: Tensegrity | None = None, force: bool = False) -> StepLimit | None:
    """Refuse a station scenario whose discrete ``plant.time_step`` is above the explicit stability limit
    (:class:`TimeStepError`, as a passive run is refused) unless ``force``. Returns the limit (None: a
    continuous plant, which has none).

    Args:
        scenario: the station's scenario.
        model: the structure, or None (the scenario's).
        force: run above the limit anyway.

    Returns:
        The :class:`StepLimit`, or None for a continuous plant.

    Raises:
        TimeStepError: the step is above the limit and ``force`` is False.
    """
    dt = float(scenario.plant.time_step)
    if dt == 0:
        return None
    limit = station_step_limit(scenario, model)
    if dt > limit.limit and not force:
        raise TimeStepError(
            f"{scenario.structure}: plant time step {dt:g} s is above the explicit stability limit {limit.limit:.3g} s "
            f"of the discrete plant (set by the {limit.frequency_Hz:.4g} Hz mode, damping ratio "
            f"{limit.damping_ratio:.3g}; the automatic step is {limit.stable:.3g} s): take that step, a smaller "
            f"one, 0 (the continuous plant), or force the run anyway", limit, dt)
    return limit


def _rest_tension_scale(model: Tensegrity, rest_lengths, bilateral: bool) -> float | None:
    """1.5 x the largest |tension| of the cables at the model configuration at rest (None if all slack)."""
    kin = Kinematics(model)
    L0 = np.array([c.rest_length for c in model.cables] if rest_lengths is None else rest_lengths, dtype=float)
    k_s, b_s, l_a00, c_a = cable_parameters(model)
    t = tension(kin.cable_lengths(kin.q0), 0.0, L0, 0.0, 0.0, k_s, b_s, l_a00, c_a, bilateral=bilateral)
    peak = float(np.max(np.abs(t), initial=0.0))
    return 1.5 * peak if peak > 0 else None


def simulate(model: Tensegrity, duration: float, time_step: float | None = None, bilateral: bool = False,
             rest_lengths=None, meshcat=None, record: bool = False, progress: bool = True,
             log_period: float = 1e-3, integrator: str | None = None, accuracy: float | None = None,
             max_step: float | None = None, initial_q=None, initial_v=None, perturb: float = 0.0,
             fast=True, realtime_rate: float = 0.0, force: bool = False) -> SimulationResult:
    """Passive run from the model's initial state (its configuration at rest, or ``initial_q/v``), with
    ``perturb`` (rad or m) added to every start coordinate.

    Rest lengths: given, else the model's, else inverse statics holding the model configuration (see
    :func:`tensdrake.diagrams.equilibrium.home_rest_lengths`; that may switch to bilateral cables, noted in the
    settings). ``record`` records the run into ``meshcat`` (made if None) and returns its HTML.
    A discrete ``time_step`` above the explicit stability limit raises :class:`TimeStepError` unless
    ``force``. ``integrator`` (default runge_kutta3), ``accuracy`` (1e-3) and ``max_step`` (1e-3 s)
    set the continuous plant's integrator; given with a discrete plant they are refused, not ignored.

    Args:
        model: the structure.
        duration: s (> 0).
        time_step: s (0: continuous; None: the automatic stable step).
        bilateral: cables may push.
        rest_lengths: the cables' rest lengths, m (None: see above).
        meshcat: a Meshcat instance to draw in, or None.
        record: record the run and return its HTML.
        progress: a progress bar on stderr.
        log_period: s between logged samples.
        integrator: the continuous plant's integrator (Drake's scheme name), or None.
        accuracy: its accuracy, or None.
        max_step: its largest step, s, or None.
        initial_q: the start coordinates, model order, or None.
        initial_v: the start velocities, Drake's order, or None.
        perturb: added to every start coordinate, rad or m.
        fast: the cables' float kernel (see :class:`tensdrake.systems.cables.CableForces`).
        realtime_rate: the pace (1 = real time; 0 = as fast as it goes).
        force: run a discrete step above the stability limit anyway.

    Returns:
        The :class:`SimulationResult`.

    Raises:
        ModelError: a bad setting.
        TimeStepError: a discrete step above the limit without ``force``.
        SimulationError: the run diverged.
    """
    duration = checks.positive(duration, "duration", ModelError)
    log_period = checks.positive(log_period, "log period", ModelError)
    perturb = checks.number(perturb, "perturb", ModelError)
    if time_step is not None:
        time_step = checks.positive(time_step, "time step", ModelError, zero_ok=True)
    continuous = time_step == 0.0
    if continuous:
        integrator = DEFAULT_INTEGRATOR if integrator is None else integrator
        accuracy = checks.positive(DEFAULT_ACCURACY if accuracy is None else accuracy, "integrator accuracy", ModelError)
        max_step = checks.positive(DEFAULT_MAX_STEP if max_step is None else max_step, "integrator max step", ModelError)
        if integrator not in GetIntegrationSchemes():
            raise ModelError(f"integrator must be one of {', '.join(GetIntegrationSchemes())} (got {integrator!r})")
    else:
        given = [k for k, v in (("integrator", integrator), ("accuracy", accuracy), ("max_step", max_step))
                 if v is not None]
        if given:
            raise ModelError(f"{', '.join(given)} set the continuous plant's integrator (time_step 0); the discrete "
                             f"plant steps at its fixed time step")
    if rest_lengths is None:
        op = home_rest_lengths(model, bilateral)
        rest_lengths, bilateral, source, note = op.rest_lengths, op.bilateral, op.source, op.note
    else:
        source, note = "given", ""
    limit = None if continuous else step_limit(model, rest_lengths)
    if time_step is None:
        time_step, dt_source = limit.stable, "stable step from the modes"
    else:
        dt_source = "given"
        if not continuous and time_step > limit.limit and not force:
            raise TimeStepError(
                f"{model.name}: time step {time_step:g} s is above the explicit stability limit {limit.limit:.3g} s "
                f"of the discrete plant (set by the {limit.frequency_Hz:.4g} Hz mode, damping ratio "
                f"{limit.damping_ratio:.3g}; the automatic step is {limit.stable:.3g} s): take that step, a smaller "
                f"one, 0 (the continuous plant), or force the run anyway", limit, time_step)
    settings = SimulationSettings(model.name, duration, time_step, dt_source, bool(bilateral), source,
                                  integrator if continuous else None, accuracy if continuous else None,
                                  max_step if continuous else None, log_period, note, perturb=perturb,
                                  step_limit=None if limit is None else limit.limit,
                                  forced=bool(force and limit is not None and time_step > limit.limit))

    t_build = time.perf_counter()
    if record and meshcat is None:
        meshcat = Meshcat(MeshcatParams(port=0))
    kin_q0 = Kinematics(model).q0
    q_start = kin_q0 if initial_q is None else _initial(model, initial_q, "q", model.dof)
    q_start = q_start + perturb
    settings.initial_state = _describe_start(initial_q, initial_v, perturb)
    v_start = None
    if initial_q is not None or perturb:
        settings.initial_q = q_start.tolist()
    if initial_v is not None:
        v_start = _initial(model, initial_v, "v", len(kin_q0))
        settings.initial_v = v_start.tolist()
    # the passive station: plant + cables at constant rest lengths, the one runner (tensdrake.diagrams.experiments);
    # live output ports: Drake's sampled ones cost a quarter of the step and change no number of a passive
    # run (tests/test_cable_paths.py)
    scenario = Scenario(structure=model.name, bilateral=bool(bilateral), duration=duration, controller="none",
                        plant=MultibodyPlantConfig(time_step=time_step, use_sampled_output_ports=False),
                        simulator=SimulatorConfig(integration_scheme=integrator or DEFAULT_INTEGRATOR,
                                                  accuracy=accuracy or DEFAULT_ACCURACY,
                                                  max_step_size=max_step or DEFAULT_MAX_STEP, use_error_control=True),
                        rest_lengths=[] if rest_lengths is None else [float(x) for x in rest_lengths],
                        initial_q=settings.initial_q or [], initial_v=settings.initial_v or [],
                        log_period=log_period, monitor=MonitorConfig(enabled=False))
    # (no equilibrium monitor: a passive run has no reference, and its divergence is the error below)
    # colour scale of the cables: the tensions at rest, not those of a perturbed first instant
    scale = _rest_tension_scale(model, rest_lengths, bilateral) if meshcat is not None else None
    station = build_station(scenario, model=model, meshcat=meshcat, tension_scale=scale, fast=fast,
                            visual_publish_period=1.0 / RECORDING_FPS)
    build_s = time.perf_counter() - t_build

    offset = float(np.max(np.abs(q_start - kin_q0), initial=0.0))
    speed = 0.0 if initial_v is None else float(np.max(np.abs(settings.initial_v), initial=0.0))
    cause, hint = _divergence_cause(time_step, limit, offset, speed)
    try:
        run = run_station(station, progress=progress, meshcat=meshcat, record=record, realtime_rate=realtime_rate,
                          build_s=build_s)
    except RunError as e:
        where = f"the run diverged at t = {e.time:.4g} s (drake: {e.drake})" if e.time is not None \
            else "the state became non-finite"
        raise SimulationError(f"{model.name}: {where}; {hint}", cause) from None
    sm = run.summary
    return SimulationResult(run.t, run.series["q"], run.series["v"], run.series["tensions"], run.series["lengths"],
                            sm["sim_time_s"], sm["wall_s"], sm["build_s"], run.steps, settings,
                            None if rest_lengths is None else np.asarray(rest_lengths, float), run.html,
                            run.q_names, sm["cpu_s"],
                            {k: run.names[k] for k in PASSIVE_SERIES}, {k: run.units[k] for k in PASSIVE_SERIES})


def _describe_start(initial_q, initial_v, perturb: float) -> str:
    where = "given q" if initial_q is not None else "model configuration"
    if perturb:
        where += f" + {perturb:g} (rad or m) on every coordinate"
    return where + (", given v" if initial_v is not None else " at rest")


def _divergence_cause(time_step: float, limit: StepLimit | None, offset: float, speed: float):
    """The likely reason a run diverges, named before it does (so the message can say it)."""
    if limit is not None and time_step > limit.stable * (1 + 1e-9):
        return "time_step", (f"the time step {time_step:g} s is above the automatic stable step {limit.stable:.3g} s "
                             f"(explicit limit {limit.limit:.3g} s): use a smaller one (or 'auto')")
    step = "a stable step" if limit is None else f"the time step {time_step:.3g} s is a stable one"
    if offset > 0 or speed > 0:
        start = f"{offset:.3g} (rad or m) from the model configuration" + (f", moving at {speed:.3g}" if speed else "")
        return "initial_state", (f"{step}, so the likely cause is the start, {start}, far outside the range of "
                                 f"the linear modes the step was chosen for: start closer to the equilibrium")
    return None, (f"{step} for the linear modes, but the motion left their range (cables snapping taut, large "
                  f"rotations): try the continuous plant (time step 0) or a smaller step")


def write_outputs(result: SimulationResult, out_dir: str | Path, html_path: str | Path | None = None,
                  extra: dict | None = None) -> dict:
    """timeseries.npz (t, q, v, tensions, lengths, q_names; ``X.names`` and ``X.unit`` beside each) then summary.json, each written atomically
    (temp file + rename), the summary last: a directory with a summary is complete. ``extra`` entries
    (e.g. the command line's settings) go into the summary too.

    Args:
        result: the run.
        out_dir: the folder (created if missing).
        html_path: the recording's file, or None.
        extra: entries added to the summary, or None.

    Returns:
        The summary as written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "timeseries.npz", "wb") as f:
        arrays = {"t": result.t, "q": result.q, "v": result.v, "tensions": result.tensions, "lengths": result.lengths}
        np.savez(f, **labelled(arrays, result.names, result.units), q_names=np.array(result.q_names))
    files = {"timeseries": str(out / "timeseries.npz")}
    if html_path is not None and result.html is not None:
        with atomic_write(html_path) as f:
            f.write(result.html)
        files["recording"] = str(html_path)
    summary = result.summary()
    summary.update(extra or {})
    summary["files"] = files
    write_json(out / "summary.json", summary)
    return summary
