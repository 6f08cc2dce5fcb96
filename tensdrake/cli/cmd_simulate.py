"""tensdrake simulate STRUCTURE [--duration T] [--time-step DT] [--meshcat [--wait]] [--record FILE.html] --out DIR.

With any of --controller, --disturbance, --preset, --scenario, --gain or --set the run is the chapter-8 station
(tensdrake.diagrams.station: CTC, IFF, force sensor, piezo, disturbances) from a scenario (the default one, a
preset or a file): every flag given overrides the scenario's setting, a flag not given leaves it; it writes
timeseries.npz, scenario.yaml (the settings that ran) and summary.json (which of them the flags set).
Without them it is the passive run of tensdrake.diagrams.simulation (through the same station and runner),
which has no scenario to take a duration from: --duration is then required."""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time

from ..control import registry
from .common import CLIError, add_command, add_output, cable_numbers, emit, load_structure, parse_floats, same_structure, warn

# the station's choices, spelled here so that --help needs no Drake import
DISTURBANCES = ("none", "noise", "noise-top", "pulse", "base")
PRESETS = ("thesis", "thesis-ctc", "thesis-ctc-unlimited", "physical", "physical-codesign")   # files in tensdrake/data/scenarios

_sleep = time.sleep   # the replay loop's wait (a test replaces it to press Ctrl-C)


def register(sub):
    p = add_command(sub, "simulate", "Drake simulation: passive from the model's initial state, or the ch. 8 "
                                     "closed loop (--controller, --disturbance, --preset, --scenario); writes the "
                                     "time series (npz), the scenario and summary.json", run)
    p.add_argument("--duration", type=float, default=None,
                   help="simulated time, s (> 0); default: the scenario's (a station run), required for a passive run")
    p.add_argument("--time-step", default=None,
                   help="discrete plant step in s; 0 = continuous plant with an error-controlled integrator; "
                        "'auto' = a stable step from the modes (1 / omega_max, at most 0.9 of the limit). Default: "
                        "the scenario's plant.time_step (a station run), 'auto' (a passive run). "
                        "A step above the explicit stability limit is refused unless --force")
    p.add_argument("--force", action="store_true",
                   help="run a discrete step above the explicit stability limit anyway (it will likely diverge)")
    p.add_argument("--bilateral", action=argparse.BooleanOptionalAction, default=None,
                   help="cables may push (the thesis's model); --no-bilateral: tension-only. Default: the "
                        "scenario's (a station run), tension-only (a passive run)")
    p.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat (real-time pace)")
    p.add_argument("--wait", action="store_true",
                   help="with --meshcat: after the run keep the server up, replaying the recording, until Ctrl-C")
    add_output(p, "--record", directory=False, suffixes=(".html", ".htm"), metavar="FILE.html",
               help="write a self-contained HTML replay of the run")
    add_output(p, "--out", directory=True, required=True, help="output directory")
    p.add_argument("--log-period", type=float, default=None,
                   help="sampling period of the time series, s; default: the scenario's log_period (a station "
                        "run), 1e-3 (a passive run)")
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
    laws = registry.laws()
    g.add_argument("--controller", choices=registry.controller_names(), default=None,
                   help="none | ctc | " + " | ".join(f"ctc+{law.name}" for law in laws) + " (or a loop law alone: "
                        + ", ".join(law.name for law in laws) + "); another law than the scenario's starts from its "
                        "own default settings on the same loop cables")
    g.add_argument("--disturbance", choices=DISTURBANCES, default=None,
                   help="noise (Table 19: top wrench and base motion), noise-top, pulse (148 N, +x), base, none")
    g.add_argument("--gain", type=float, default=None, metavar="G",
                   help="loop gain g, one for every loop, in the law's unit ("
                        + ", ".join(f"{law.name}: {law.units}" for law in laws) + "); IFF: C0 = g / (s k_s), thesis g = 70")
    g.add_argument("--preset", choices=PRESETS, default=None,
                   help="a scenario shipped with the package: thesis (the author's set-up: bilateral cables, the CTC's "
                        "rest lengths replayed open loop on all 18 cables, IFF g = 70 behind the 5 Hz high-pass, no stroke "
                        "limit), thesis-ctc (the CTC in feedback on 12 cables, the piezo's +-60 um), thesis-ctc-unlimited "
                        "(the same without the limit), physical (manipulator-prestressed, tension-only, stroke and "
                        "sensor ranges, bounded CTC) or physical-codesign (the same with the loop `tensdrake codesign "
                        "manipulator-prestressed` designs: its piezo cables, gains, high-pass and the stroke-limited IFF)")
    g.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="a scenario file (Drake typed YAML; a run's scenario.yaml reproduces it); FILE.yaml:NAME for "
                        "one of the scenarios a file holds under top-level names")
    g.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                   help="change one scenario setting, a nested key with dots and the value as in a scenario file "
                        "(repeatable): --set loop.gains=[120] --set ctc.kp=500 --set sensor.highpass_hz=2")
    g.add_argument("--loop-cables", metavar="LIST", default=None,
                   help="the vibration loops' cables, numbers, ranges or names (default: the scenario's; without "
                        "one, the structure's piezo cables); cables without a piezo stack get the stacks moved "
                        "there, every cable keeping its home tension (scenario piezo_cables)")
    d = p.add_argument_group("disturbance size and timing (on top of --disturbance or the scenario's)")
    d.add_argument("--pulse-amplitude", type=float, metavar="N", help="force pulse amplitude, N (thesis 148)")
    d.add_argument("--pulse-start", type=float, metavar="S", help="when the pulse starts, s (thesis 0.5)")
    d.add_argument("--pulse-duration", type=float, metavar="S", help="how long it lasts, s (thesis 0.2365)")
    d.add_argument("--pulse-direction", metavar="X,Y,Z", help="its direction, world frame (thesis 1,0,0)")
    d.add_argument("--noise-rms", type=float, metavar="N",
                   help="the top-wrench noise's rms per channel, N and N m (Table 19: 35)")
    d.add_argument("--noise-start", type=float, metavar="S", help="when the noise starts, s (Table 19: 0.1)")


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


PASSIVE_LOG_PERIOD = 1e-3   # s: a passive run's sampling period unless --log-period (a station run: its scenario's)


def _check_arguments(args) -> None:
    """Each flag given, on its own (a station run's resolved settings are checked with its scenario)."""
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise CLIError(f"--duration must be a positive number of seconds, got {args.duration}")
    if args.log_period is not None and not (math.isfinite(args.log_period) and args.log_period > 0):
        raise CLIError(f"--log-period must be positive, got {args.log_period}")
    for flag, v in (("--accuracy", args.accuracy), ("--max-step", args.max_step)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise CLIError(f"{flag} must be positive, got {v}")
    if not math.isfinite(args.perturb):
        raise CLIError(f"--perturb must be a finite offset, got {args.perturb}")
    if args.wait and not args.meshcat:
        raise CLIError("--wait keeps the Meshcat server up after the run: give --meshcat too")
    if args.time_step is not None:
        _time_step(args.time_step)
    if args.integrator is not None:
        from pydrake.systems.analysis import GetIntegrationSchemes
        if args.integrator not in GetIntegrationSchemes():
            raise CLIError(f"--integrator must be one of {', '.join(GetIntegrationSchemes())} "
                           f"(got {args.integrator!r})")


def _check_continuous_only(args, dt: float | None, where: str) -> None:
    continuous_only = [f for f, v in (("--integrator", args.integrator), ("--accuracy", args.accuracy),
                                      ("--max-step", args.max_step)) if v is not None]
    if continuous_only and dt != 0.0:
        raise CLIError(f"{', '.join(continuous_only)} set the continuous plant's integrator: add --time-step 0 "
                       f"(the discrete plant, {where}, steps at a fixed step with Drake's SAP solver and has no "
                       f"integrator)")


def _check_sampling(duration: float, log_period: float, time_step: float | None, where: str) -> None:
    """A log period the run cannot fill is refused; a --log-period finer than the plant's step is said
    (samples repeat)."""
    if log_period > duration:
        raise CLIError(f"{where} {log_period:g} s is longer than the run ({duration:g} s): the time series would "
                       f"hold one sample; take a period below the duration")
    if time_step and log_period < time_step and where == "--log-period":
        warn("simulate", f"{where} {log_period:g} s is shorter than the plant step {time_step:g} s: consecutive "
                         f"samples repeat a state")


MAX_LOG_BYTES = 2e9   # the time series are held in memory, then written: refuse what would not fit


def _station_wanted(args) -> bool:
    return any(v is not None for v in (args.controller, args.disturbance, args.preset, args.scenario, args.gain,
                                       args.set, args.loop_cables, args.pulse_amplitude, args.pulse_start,
                                       args.pulse_duration, args.pulse_direction, args.noise_rms, args.noise_start))


def _check_log_size(duration: float, log_period: float, model, station: bool) -> None:
    samples = duration / log_period + 1
    size = 8.0 * samples * (1 + 2 * model.dof + 2 * len(model.cables))   # t, q, v, tensions, lengths
    if station:
        size *= 2       # the station logs about as much again (reference, strokes, rates, power, wrench)
    if size > MAX_LOG_BYTES:
        raise CLIError(f"a log period of {log_period:g} s over {duration:g} s logs {samples:.3g} samples "
                       f"({size / 1e9:.3g} GB of time series, more than {MAX_LOG_BYTES / 1e9:g} GB): take a longer "
                       f"--log-period")


def run(args):
    _check_arguments(args)
    model = load_structure(args.structure)
    if _station_wanted(args):
        return _run_station(args, model)
    if args.duration is None:
        raise CLIError("--duration: a passive run has no scenario to take it from; give the simulated time in s "
                       "(a station run, with --preset, --scenario or --controller, takes its scenario's)")
    dt = _time_step(args.time_step or "auto")
    _check_continuous_only(args, dt, f"--time-step {args.time_step or 'auto'}")
    log_period = PASSIVE_LOG_PERIOD if args.log_period is None else args.log_period
    _check_sampling(args.duration, log_period, dt, "--log-period" if args.log_period is not None else
                    f"the log period (default {PASSIVE_LOG_PERIOD:g} s)")
    _check_log_size(args.duration, log_period, model, station=False)

    from tensdrake.diagrams.simulation import TimeStepError, simulate, write_outputs
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(port=None if args.meshcat else 0))
        if args.meshcat:
            print(f"tensdrake simulate: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    try:
        res = simulate(model, args.duration, time_step=dt, bilateral=bool(args.bilateral), meshcat=meshcat,
                       record=bool(args.record or args.wait), progress=not args.no_progress,
                       log_period=log_period, integrator=args.integrator, accuracy=args.accuracy,
                       max_step=args.max_step, realtime_rate=1.0 if args.meshcat else 0.0,
                       perturb=args.perturb, force=args.force)
    except TimeStepError as e:     # say which setting gave the step: the flag or its default
        raise CLIError(_step_message(e, model, f"--time-step {e.time_step:g} s")) from None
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


def _step_message(e, model, what: str) -> str:
    lim = e.limit
    return (f"{what} is above the explicit stability limit {lim.limit:.3g} s of {model.name}'s discrete plant "
            f"(cable forces are explicit; the {lim.frequency_Hz:.4g} Hz mode, damping ratio {lim.damping_ratio:.3g}, "
            f"sets it): use --time-step auto ({lim.stable:.3g} s), a step below the limit, 0 (continuous), or --force")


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

def _base_scenario(args, model=None):
    """(scenario, where it came from) before any flag: a file, a preset, or the default scenario."""
    from tensdrake.diagrams.scenario import load_scenario, split_name
    if args.preset and args.scenario:
        raise CLIError("give --preset or --scenario, not both")
    if args.scenario and not split_name(args.scenario)[0].lower().endswith((".yaml", ".yml")):
        raise CLIError(f"--scenario: expected a .yaml file, got {args.scenario!r}")
    if not (args.scenario or args.preset):
        # the structure's own cable model and stable step: a preset's settings only when it is named
        from tensdrake.diagrams.simulation import structure_scenario
        return structure_scenario(args.structure, model), "structure's own scenario (its cable model, the automatic step)"
    s = load_scenario(args.scenario or args.preset)
    # a preset's structure is part of it (physical's cables only hold manipulator-prestressed)
    same_structure(s.structure, args.structure, f"--preset {args.preset}" if args.preset else f"--scenario {args.scenario}")
    return s, (f"preset {args.preset}" if args.preset else f"scenario file {args.scenario}")


def _scenario(args, model=None):
    """The run's scenario: the base one with every flag given on top; and {scenario key: value} of what
    the flags set (recorded in summary.json)."""
    from dataclasses import replace

    from tensdrake.diagrams.scenario import with_controller, with_disturbance
    if args.perturb:
        raise CLIError("--perturb is for passive runs; a scenario sets its start with initial_q")
    s, source = _base_scenario(args, model)
    flags, from_set = {}, {}
    if args.set:
        from tensdrake.diagrams.scenario import assignments, changed
        changes = assignments(args.set)
        s, from_set = changed(s, changes, "--set"), dict(_dotted(changes))
    if args.duration is not None:
        s, flags["duration"] = replace(s, duration=args.duration), args.duration
    if args.log_period is not None:
        s, flags["log_period"] = replace(s, log_period=args.log_period), args.log_period
    if args.controller is not None:
        s, flags["controller"] = with_controller(s, args.controller), args.controller
    if args.disturbance is not None:
        s, flags["disturbance"] = with_disturbance(s, args.disturbance), args.disturbance
    sizes = {k: getattr(args, k) for k in ("pulse_amplitude", "pulse_start", "pulse_duration", "noise_rms",
                                           "noise_start") if getattr(args, k) is not None}
    if args.pulse_direction is not None:
        sizes["pulse_direction"] = parse_floats(args.pulse_direction, "--pulse-direction")
        if len(sizes["pulse_direction"]) != 3:
            raise CLIError(f"--pulse-direction: three numbers X,Y,Z, got {args.pulse_direction!r}")
    if sizes:
        from tensdrake.diagrams.scenario import with_disturbance_settings
        s = with_disturbance_settings(s, **sizes)
        flags.update({f"disturbance.{k}": v for k, v in sizes.items()})
    if args.loop_cables is not None:
        cables = cable_numbers(model if model is not None else load_structure(s.structure), args.loop_cables,
                               "--loop-cables")
        base = model if model is not None else load_structure(s.structure)
        moved = [k for k in cables if base.cables[k - 1].actuation != "piezo"]
        s = replace(s, loop=replace(s.loop, cables=cables), piezo_cables=cables if moved else s.piezo_cables)
        flags["loop.cables"] = cables
    if args.gain is not None:
        s = replace(s, loop=replace(s.loop, gains=[float(args.gain)]))
        flags["loop.gains"] = [float(args.gain)]
    if args.bilateral is not None:
        s, flags["bilateral"] = replace(s, bilateral=args.bilateral), args.bilateral
    if args.time_step is not None:
        dt = _time_step(args.time_step)
        if dt is None:
            from tensdrake.diagrams.simulation import station_step_limit
            dt = station_step_limit(s).stable
        plant = copy.deepcopy(s.plant)          # a pybind struct, not a dataclass
        plant.time_step = dt
        s, flags["plant.time_step"] = replace(s, plant=plant), dt
    if args.integrator or args.accuracy or args.max_step:
        sim = copy.deepcopy(s.simulator)        # a pybind struct too
        for key, value in (("integration_scheme", args.integrator), ("accuracy", args.accuracy),
                           ("max_step_size", args.max_step)):
            if value is not None:
                setattr(sim, key, value)
                flags[f"simulator.{key}"] = value
        s = replace(s, simulator=sim)
    twice = sorted(set(from_set) & set(flags))
    if twice:
        raise CLIError(f"{twice[0]} is given twice, by --set and by its own flag: give it once")
    return s, source, {**from_set, **flags}


def _dotted(changes: dict, prefix: str = ""):
    """{"loop": {"gains": [120]}} as ("loop.gains", [120]) pairs."""
    for k, v in changes.items():
        if isinstance(v, dict) and v:
            yield from _dotted(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _run_station(args, model):
    from tensdrake.diagrams.experiments.run import run as run_station, write_results
    from tensdrake.diagrams.simulation import TimeStepError, check_station_time_step
    from tensdrake.diagrams.station import build_station
    scenario, source, flags = _scenario(args, model)
    dt = float(scenario.plant.time_step)
    _check_continuous_only(args, dt, f"{'--time-step' if args.time_step else 'the scenario plant.time_step'} {dt:g} s")
    where = "--log-period" if args.log_period is not None else "the scenario's log_period"
    _check_sampling(float(scenario.duration), float(scenario.log_period), dt, where)
    _check_log_size(float(scenario.duration), float(scenario.log_period), model, station=True)
    try:
        limit = check_station_time_step(scenario, model, force=args.force)
    except TimeStepError as e:     # say which setting gave the step: the flag or the scenario
        what = f"--time-step {e.time_step:g} s" if args.time_step else f"the {source}'s plant.time_step {e.time_step:g} s"
        raise CLIError(_step_message(e, model, what)) from None
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(port=None if args.meshcat else 0))
        if args.meshcat:
            print(f"tensdrake simulate: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    t0 = time.perf_counter()
    station = build_station(scenario, model=model, meshcat=meshcat)
    res = run_station(station, progress=not args.no_progress, meshcat=meshcat, record=bool(args.record or args.wait),
                      realtime_rate=1.0 if args.meshcat else 0.0, build_s=time.perf_counter() - t0)
    res.summary["command_line"] = _arguments(args)
    res.summary["scenario_source"] = source
    res.summary["set_by_flags"] = flags
    res.summary["step_limit_s"] = None if limit is None else limit.limit
    res.summary["forced"] = bool(limit is not None and dt > limit.limit)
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
    for w in summary["warnings"]:     # (a stopped run's one line above says more than these would)
        warn("simulate", w)
    if args.wait:
        _replay_until_interrupted(meshcat)


def _as_in_a_file(value) -> str:
    """A setting's value as a scenario file writes it (false, not False)."""
    return value if isinstance(value, str) else json.dumps(value)


def _station_text(d) -> str:
    """The summary in lines; a figure the run has not got (no reference without a CTC, no loop energy
    without a vibration loop) is left out, not printed as a dash."""
    step = f"plant step {d['time_step_s']:.3g} s" if d["time_step_s"] else "continuous plant"
    lines = [f"{d['structure']} ({d['controller']}, disturbance {d['disturbance']}): {d['sim_time_s']:.4g} s "
             f"simulated in {d['wall_s']:.3g} s wall (real-time factor {d['realtime_factor']:.3g}), {d['steps']} steps, "
             f"{step}, from the {d['scenario_source']}"
             + (f" with {', '.join(f'{k} = {_as_in_a_file(v)}' for k, v in d['set_by_flags'].items())} from the flags"
                if d["set_by_flags"] else "")]
    if d["max_tracking_error_m"] is not None:
        lines.append(f"  tracking error: {d['max_tracking_error_m'] * 1e3:.4g} mm, {d['max_tracking_error_deg']:.4g} deg "
                     f"(largest over the run)")
    lines.append(f"  tensions {d['min_tension_N']:.4g} .. {d['max_tension_N']:.4g} N; cables "
                 f"{'bilateral' if d['bilateral'] else 'tension-only'}")
    if d["iff_energy_J"] is not None:
        lines.append(f"  loop energy {d['iff_energy_J']:.4g} J (> 0: taken out of the structure); stroke saturations "
                     f"{d['stroke_saturations']} samples")
    lines.append(f"  files: {', '.join(d['files'].values())}")
    lines += [f"  note: {n}" for n in d["notes"]]
    return "\n".join(lines)
