"""tensdrake simulate STRUCTURE --duration T [--time-step DT] [--meshcat [--wait]] [--record FILE.html] --out DIR."""

from __future__ import annotations

import math
import sys
import time

from .common import CLIError, add_command, add_output, emit, load_structure

_sleep = time.sleep   # the replay loop's wait (a test replaces it to press Ctrl-C)


def register(sub):
    p = add_command(sub, "simulate", "passive Drake simulation from the model's initial state; writes time "
                                     "series (npz) and summary.json", run)
    p.add_argument("--duration", type=float, required=True, help="simulated time, s (> 0)")
    p.add_argument("--time-step", default="auto",
                   help="discrete plant step in s; 0 = continuous plant with an error-controlled integrator; "
                        "'auto' (default) = a stable step from the modes (1 / omega_max). A step above the "
                        "explicit stability limit is refused unless --force")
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


def run(args):
    dt = _check_arguments(args)
    model = load_structure(args.structure)
    samples = args.duration / args.log_period + 1
    size = 8.0 * samples * (1 + 2 * model.dof + 2 * len(model.cables))   # t, q, v, tensions, lengths
    if size > MAX_LOG_BYTES:
        raise CLIError(f"--log-period {args.log_period:g} s over --duration {args.duration:g} s logs {samples:.3g} "
                       f"samples ({size / 1e9:.3g} GB of time series, more than {MAX_LOG_BYTES / 1e9:g} GB): take a "
                       f"longer --log-period")

    from diagrams.simulation import SimulationError, TimeStepError, simulate, write_outputs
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
