"""tensdrake simulate STRUCTURE --duration T [--time-step DT] [--meshcat [--wait]] [--record FILE.html] --out DIR.

With any of --controller, --disturbance, --preset, --scenario or --gain the run is the chapter-8 station
(tensdrake.diagrams.station: CTC, IFF, force sensor, piezo, disturbances) from a scenario (the default one, a
preset or a file, then the flags on top); it writes timeseries.npz, scenario.yaml and summary.json.
Without them it is the passive run of tensdrake.diagrams.simulation (through the same station and runner)."""

from __future__ import annotations

import copy
import math
import sys
import time

from .common import CLIError, add_command, add_output, emit, load_structure

# the station's choices, spelled here so that --help needs no Drake import
CONTROLLERS = ("none", "ctc", "ctc+iff", "ctc+dvf", "ctc+ppf", "ctc+central", "iff", "dvf", "ppf", "central")
DISTURBANCES = ("none", "noise", "noise-top", "pulse", "base")
PRESETS = ("thesis", "thesis-unlimited", "physical")   # files in tensdrake/data/scenarios

_sleep = time.sleep   # the replay loop's wait (a test replaces it to press Ctrl-C)


def register(sub):
    p = add_command(sub, "simulate", "Drake simulation: passive from the model's initial state, or the ch. 8 "
                                     "closed loop (--controller, --disturbance, --preset, --scenario); writes the "
                                     "time series (npz), the scenario and summary.json", run)
    p.add_argument("--duration", type=float, required=True, help="simulated time, s (> 0)")
    p.add_argument("--time-step", default="auto",
                   help="discrete plant step in s; 0 = continuous plant with an error-controlled integrator; "
                        "'auto' (default) = a stable step from the modes (1 / omega_max, at most 0.9 of the limit). "
                        "A step above the explicit stability limit is refused unless --force")
    p.add_argument("--force", action="store_true",
                   help="run a discrete step above the explicit stability limit anyway (it will likely diverge)")
    p.add_argument("--bilateral", action="store_true", help="cables may push (the thesis's model)")
    p.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat (real-time pace)")
    p.add_argument("--wait", action="store_true",
                   help="with --meshcat: after the run keep the server up, replaying the recording, until Ctrl-C")
    add_output(p, "--record", directory=False, suffixes=(".html", ".htm"), metavar="FILE.html",
               help="write a self-contained HTML replay of the run")
    add_output(p, "--out", directory=True, required=True, help="output directory")
    p.add_argument("--log-period", type=float, default=1e-3, help="sampling period of the time series, s")
    p.add_argument("--integrator", default=None,
                   help="continuous plant only (--time-step 0): Drake scheme name (default runge_kutta3)")
    p.add_argument("--accuracy", type=float, default=None,
                   help="continuous plant only: integrator accuracy (default 1e-3)")
    p.add_argument("--max-step", type=float, default=None,
                   help="continuous plant only: largest integrator step, s (default 1e-3; the step of a "
                        "fixed-step scheme such as semi_explicit_euler)")
    p.add_argument("--perturb", type=float, default=0.0, metavar="DQ",
                   help="start displaced: add DQ to every coordinate (rad for angles, m for slides and "
                        "positions); 0 (default) starts at the model configuration at rest")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    g = p.add_argument_group("closed loop (chapter 8 station)")
    g.add_argument("--controller", choices=CONTROLLERS, default=None,
                   help="none | ctc | ctc+iff | ctc+dvf | ctc+ppf | ctc+central (or a loop law alone: iff ...)")
    g.add_argument("--disturbance", choices=DISTURBANCES, default=None,
                   help="noise (Table 19: top wrench and base motion), noise-top, pulse (148 N, +x), base, none")
    g.add_argument("--gain", type=float, default=None, metavar="G",
                   help="loop gain g in m/s, one for every loop (IFF: C0 = g / (s k_s)); thesis g = 70")
    g.add_argument("--preset", choices=PRESETS, default=None,
                   help="a scenario shipped with the package: thesis (bilateral, g = 70, 5 Hz high-pass, +-60 um "
                        "stroke limit), thesis-unlimited (the same without the limit: the thesis's model) or "
                        "physical (manipulator-prestressed, tension-only, stroke and sensor ranges, bounded CTC)")
    g.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="a scenario file (Drake typed YAML; a run's scenario.yaml reproduces it)")


def _time_step(text: str) -> float | None:
    if text == "auto":
        return None
    try:
        v = float(text)
    except ValueError:
        raise CLIError(f"--time-step: expected a number of seconds or 'auto', got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise CLIError(f"--time-step must be >= 0 s (0 = continuous, or 'auto'), got {text}")
    return v


def _check_arguments(args) -> float | None:
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise CLIError(f"--duration must be a positive number of seconds, got {args.duration}")
    if not (math.isfinite(args.log_period) and args.log_period > 0):
        raise CLIError(f"--log-period must be positive, got {args.log_period}")
    for flag, v in (("--accuracy", args.accuracy), ("--max-step", args.max_step)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise CLIError(f"{flag} must be positive, got {v}")
    if not math.isfinite(args.perturb):
        raise CLIError(f"--perturb must be a finite offset, got {args.perturb}")
    if args.wait and not args.meshcat:
        raise CLIError("--wait keeps the Meshcat server up after the run: give --meshcat too")
    dt = _time_step(args.time_step)
    continuous_only = [f for f, v in (("--integrator", args.integrator), ("--accuracy", args.accuracy),
                                      ("--max-step", args.max_step)) if v is not None]
    if continuous_only and dt != 0.0:
        raise CLIError(f"{', '.join(continuous_only)} set the continuous plant's integrator: add --time-step 0 "
                       f"(the discrete plant, --time-step {args.time_step}, steps at a fixed step with Drake's "
                       f"SAP solver and has no integrator)")
    if args.integrator is not None:
        from pydrake.systems.analysis import GetIntegrationSchemes
        if args.integrator not in GetIntegrationSchemes():
            raise CLIError(f"--integrator must be one of {', '.join(GetIntegrationSchemes())} "
                           f"(got {args.integrator!r})")
    return dt


MAX_LOG_BYTES = 2e9   # the time series are held in memory, then written: refuse what would not fit


def _station_wanted(args) -> bool:
    return any(v is not None for v in (args.controller, args.disturbance, args.preset, args.scenario, args.gain))


def run(args):
    dt = _check_arguments(args)
    model = load_structure(args.structure)
    samples = args.duration / args.log_period + 1
    size = 8.0 * samples * (1 + 2 * model.dof + 2 * len(model.cables))   # t, q, v, tensions, lengths
    if _station_wanted(args):
        size *= 2       # the station logs about as much again (reference, strokes, rates, power, wrench)
    if size > MAX_LOG_BYTES:
        raise CLIError(f"--log-period {args.log_period:g} s over --duration {args.duration:g} s logs {samples:.3g} "
                       f"samples ({size / 1e9:.3g} GB of time series, more than {MAX_LOG_BYTES / 1e9:g} GB): take a "
                       f"longer --log-period")
    if _station_wanted(args):
        return _run_station(args, dt, model)

    from tensdrake.diagrams.simulation import SimulationError, TimeStepError, simulate, write_outputs
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(port=None if args.meshcat else 0))
        if args.meshcat:
            print(f"tensdrake simulate: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    try:
        res = simulate(model, args.duration, time_step=dt, bilateral=args.bilateral, meshcat=meshcat,
                       record=bool(args.record or args.wait), progress=not args.no_progress,
                       log_period=args.log_period, integrator=args.integrator, accuracy=args.accuracy,
                       max_step=args.max_step, realtime_rate=1.0 if args.meshcat else 0.0,
                       perturb=args.perturb, force=args.force)
    except TimeStepError as e:
        lim = e.limit
        raise CLIError(f"--time-step {e.time_step:g} s is above the explicit stability limit {lim.limit:.3g} s of "
                       f"{model.name}'s discrete plant (cable forces are explicit; the {lim.frequency_Hz:.4g} Hz mode, "
                       f"damping ratio {lim.damping_ratio:.3g}, sets it): use --time-step auto "
                       f"({lim.stable:.3g} s), a step below the limit, 0 (continuous), or --force") from None
    except SimulationError as e:
        extra = " (a smaller --perturb)" if e.cause == "initial_state" and args.perturb else ""
        raise CLIError(f"{e}{extra}") from None
    try:
        summary = write_outputs(res, args.out, args.record,
                                extra={"command_line": _arguments(args)})
    except OSError as e:
        raise CLIError(f"cannot write the results: {e}") from None
    emit(args, summary, _text)
    if args.wait:
        _replay_until_interrupted(meshcat)
    elif args.meshcat:
        print("tensdrake simulate: the Meshcat server closes with the command (--wait keeps it up, replaying "
              "the run, until Ctrl-C)", file=sys.stderr)


def _arguments(args) -> dict:
    """Every command-line setting, as given (the summary records what produced the run)."""
    return {k: v for k, v in vars(args).items() if not k.startswith("_") and k != "func"}


def _replay_until_interrupted(meshcat, poll_s: float = 0.5) -> None:
    """Loop the run's recording in the open Meshcat page until Ctrl-C (then return normally: the results
    are already written, so interrupting the replay is the expected way out, exit code 0)."""
    rec = meshcat.get_mutable_recording()
    rec.set_loop_mode(rec.LoopMode.kLoopRepeat)
    rec.set_repetitions(1_000_000)   # three.js counts repetitions; a million is "until Ctrl-C"
    rec.set_autoplay(True)
    meshcat.PublishRecording()
    print(f"tensdrake simulate: replaying the run at {meshcat.web_url()} until Ctrl-C", file=sys.stderr)
    try:
        while True:
            _sleep(poll_s)
    except KeyboardInterrupt:
        print("tensdrake simulate: Meshcat closed", file=sys.stderr)


def _text(d) -> str:
    s = d["settings"]
    step = "continuous (" + str(s["integrator"]) + ")" if s["time_step"] == 0 else f"discrete, dt {s['time_step']:.4g} s"
    if s.get("step_limit") is not None:
        step += f" (explicit limit {s['step_limit']:.3g} s{', forced above it' if s.get('forced') else ''})"
    lines = [f"{d['structure']}: {d['sim_time_s']:.4g} s simulated in {d['wall_s']:.3g} s wall "
             f"(real-time factor {d['realtime_factor']:.3g}), {d['steps']} steps, {step}",
             f"  start: {s['initial_state']}",
             f"  cables {'bilateral' if s['bilateral'] else 'tension-only'}; rest lengths: {s['rest_lengths_source']}",
             f"  tensions {d['tension_range_N'][0]:.4g} .. {d['tension_range_N'][1]:.4g} N",
             f"  files: {', '.join(d['files'].values())}"]
    if s["note"]:
        lines.append(f"  note: {s['note']}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# The closed-loop station
# --------------------------------------------------------------------------------------------------

def _scenario(args, dt):
    from dataclasses import replace

    from tensdrake.diagrams.scenario import Scenario, ScenarioError, load_scenario, with_disturbance
    if args.preset and args.scenario:
        raise CLIError("give --preset or --scenario, not both")
    if args.perturb:
        raise CLIError("--perturb is for passive runs; a scenario sets its start with initial_q")
    if args.scenario and not args.scenario.lower().endswith((".yaml", ".yml")):
        raise CLIError(f"--scenario: expected a .yaml file, got {args.scenario!r}")
    try:
        s = load_scenario(args.scenario or args.preset) if (args.scenario or args.preset) else Scenario()
        if (args.scenario or args.preset) and s.structure != args.structure:
            # a preset's structure is part of it (physical's cables only hold manipulator-prestressed)
            what = f"--preset {args.preset}" if args.preset else f"--scenario {args.scenario}"
            raise CLIError(f"{what} runs structure {s.structure!r}, not {args.structure!r}: name that structure, "
                           "or copy the scenario and change its 'structure'")
        s = replace(s, structure=args.structure, duration=args.duration, log_period=args.log_period)
        if args.controller is not None:
            s = replace(s, controller=args.controller)
        if args.disturbance is not None:
            s = with_disturbance(s, args.disturbance)
        if args.gain is not None:
            if not (math.isfinite(args.gain) and args.gain >= 0):
                raise CLIError(f"--gain must be a finite gain >= 0 m/s, got {args.gain}")
            s = replace(s, loop=replace(s.loop, gains=[float(args.gain)]))
        if args.bilateral:
            s = replace(s, bilateral=True)
        if dt is not None:
            plant = copy.deepcopy(s.plant)          # a pybind struct, not a dataclass
            plant.time_step = dt
            s = replace(s, plant=plant)
        if args.integrator or args.accuracy or args.max_step:
            sim = copy.deepcopy(s.simulator)        # a pybind struct too
            sim.integration_scheme = args.integrator or sim.integration_scheme
            sim.accuracy = args.accuracy or sim.accuracy
            sim.max_step_size = args.max_step or sim.max_step_size
            s = replace(s, simulator=sim)
    except ScenarioError as e:
        raise CLIError(str(e)) from None
    return s


def _run_station(args, dt, model):
    from tensdrake.diagrams.experiments.run import RunError, run as run_station, write_results
    from tensdrake.diagrams.scenario import ScenarioError
    from tensdrake.diagrams.station import build_station
    scenario = _scenario(args, dt)
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(port=None if args.meshcat else 0))
        if args.meshcat:
            print(f"tensdrake simulate: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    t0 = time.perf_counter()
    try:
        station = build_station(scenario, model=model, meshcat=meshcat)
        res = run_station(station, progress=not args.no_progress, meshcat=meshcat, record=bool(args.record or args.wait),
                          realtime_rate=1.0 if args.meshcat else 0.0, build_s=time.perf_counter() - t0)
    except (ScenarioError, RunError) as e:
        raise CLIError(str(e)) from None
    res.summary["command_line"] = _arguments(args)
    try:
        summary = write_results(res, args.out, args.record)
    except OSError as e:
        raise CLIError(f"cannot write the results: {e}") from None
    emit(args, summary, _station_text)
    if not summary.get("complete", True):
        # the partial results are written; the run's failure is one line and a non-zero exit
        print(f"tensdrake simulate: {summary['stopped']['diagnostic']} (partial results in {args.out})",
              file=sys.stderr)
        raise SystemExit(1)
    if args.wait:
        _replay_until_interrupted(meshcat)


def _fmt(x, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _station_text(d) -> str:
    lines = [f"{d['structure']} ({d['controller']}, disturbance {d['disturbance']}): {d['sim_time_s']:.4g} s "
             f"simulated in {d['wall_s']:.3g} s wall (real-time factor {d['realtime_factor']:.3g}), {d['steps']} steps",
             f"  tracking error: {_fmt(d['max_tracking_error_m'] and d['max_tracking_error_m'] * 1e3, '.4g')} mm, "
             f"{_fmt(d['max_tracking_error_deg'], '.4g')} deg (largest over the run)",
             f"  tensions {d['min_tension_N']:.4g} .. {d['max_tension_N']:.4g} N; cables "
             f"{'bilateral' if d['bilateral'] else 'tension-only'}",
             f"  IFF energy {_fmt(d['iff_energy_J'], '.4g')} J (> 0: dissipated); stroke saturations "
             f"{d['stroke_saturations']} samples",
             f"  files: {', '.join(d['files'].values())}"]
    lines += [f"  note: {n}" for n in d["notes"]]
    return "\n".join(lines)
