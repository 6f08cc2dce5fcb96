"""tensdrake simulate STRUCTURE --duration T [--time-step DT] [--meshcat] [--record FILE.html] --out DIR."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from .common import CLIError, add_command, emit, load_structure


def register(sub):
    p = add_command(sub, "simulate", "passive Drake simulation from the model's initial state; writes time "
                                     "series (npz) and summary.json", run)
    p.add_argument("--duration", type=float, required=True, help="simulated time, s (> 0)")
    p.add_argument("--time-step", default="auto",
                   help="discrete plant step in s; 0 = continuous plant with an error-controlled integrator; "
                        "'auto' (default) = a stable step from the modes (1 / omega_max)")
    p.add_argument("--bilateral", action="store_true", help="cables may push (the thesis's model)")
    p.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat (real-time pace)")
    p.add_argument("--record", metavar="FILE.html", help="write a self-contained HTML replay of the run")
    p.add_argument("--out", metavar="DIR", required=True, help="output directory")
    p.add_argument("--log-period", type=float, default=1e-3, help="sampling period of the time series, s")
    p.add_argument("--integrator", default="runge_kutta3", help="continuous plant only (Drake scheme name)")
    p.add_argument("--accuracy", type=float, default=1e-3, help="continuous plant only: integrator accuracy")
    p.add_argument("--max-step", type=float, default=1e-3,
                   help="continuous plant only: largest integrator step, s (the step of a fixed-step scheme "
                        "such as semi_explicit_euler)")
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
        raise CLIError(f"--time-step must be >= 0 s (0 = continuous), got {text}")
    return v


def run(args):
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise CLIError(f"--duration must be a positive number of seconds, got {args.duration}")
    if not (math.isfinite(args.log_period) and args.log_period > 0):
        raise CLIError(f"--log-period must be positive, got {args.log_period}")
    if not (math.isfinite(args.accuracy) and args.accuracy > 0):
        raise CLIError(f"--accuracy must be positive, got {args.accuracy}")
    if not (math.isfinite(args.max_step) and args.max_step > 0):
        raise CLIError(f"--max-step must be positive, got {args.max_step}")
    if args.record and not args.record.lower().endswith((".html", ".htm")):
        raise CLIError(f"--record: the replay is an HTML file (FILE.html), got {args.record!r}")
    _check_writable(args.out, "--out", directory=True)
    if args.record:
        _check_writable(args.record, "--record", directory=False)
    dt = _time_step(args.time_step)
    if not math.isfinite(args.perturb):
        raise CLIError(f"--perturb must be a finite offset, got {args.perturb}")
    model = load_structure(args.structure)
    initial_q = None
    if args.perturb:
        from ..kinematics import Kinematics
        initial_q = Kinematics(model).q0 + args.perturb

    from pydrake.systems.analysis import GetIntegrationSchemes
    if args.integrator not in GetIntegrationSchemes():
        raise CLIError(f"--integrator must be one of {', '.join(GetIntegrationSchemes())} (got {args.integrator!r})")

    from diagrams.simulation import SimulationError, simulate, write_outputs
    meshcat = None
    if args.meshcat or args.record:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(port=None if args.meshcat else 0))
        if args.meshcat:
            print(f"tensdrake simulate: Meshcat at {meshcat.web_url()}", file=sys.stderr)
    try:
        res = simulate(model, args.duration, time_step=dt, bilateral=args.bilateral, meshcat=meshcat,
                       record=bool(args.record), progress=not args.no_progress, log_period=args.log_period,
                       integrator=args.integrator, accuracy=args.accuracy, max_step=args.max_step,
                       realtime_rate=1.0 if args.meshcat else 0.0, initial_q=initial_q)
    except SimulationError as e:
        raise CLIError(str(e)) from None
    try:
        summary = write_outputs(res, args.out, args.record)
    except OSError as e:
        raise CLIError(f"cannot write the results: {e}") from None
    emit(args, summary, _text)


def _check_writable(path: str, flag: str, directory: bool) -> None:
    """Fail before a long run, not after it: no file where a directory must go, and the reverse."""
    p = Path(path)
    if directory and p.exists() and not p.is_dir():
        raise CLIError(f"{flag}: {path!r} exists and is not a directory")
    if not directory and p.is_dir():
        raise CLIError(f"{flag}: {path!r} is a directory, not a file")
    for parent in (p if directory else p.parent, *p.parents):
        if parent.exists():
            if not parent.is_dir():
                raise CLIError(f"{flag}: {str(parent)!r} is a file, so {path!r} cannot be made")
            break


def _text(d) -> str:
    s = d["settings"]
    step = "continuous (" + str(s["integrator"]) + ")" if s["time_step"] == 0 else f"discrete, dt {s['time_step']:.4g} s"
    lines = [f"{d['structure']}: {d['sim_time_s']:.4g} s simulated in {d['wall_s']:.3g} s wall "
             f"(real-time factor {d['realtime_factor']:.3g}), {d['steps']} steps, {step}",
             f"  cables {'bilateral' if s['bilateral'] else 'tension-only'}; rest lengths: {s['rest_lengths_source']}",
             f"  tensions {d['tension_range_N'][0]:.4g} .. {d['tension_range_N'][1]:.4g} N",
             f"  files: {', '.join(d['files'].values())}"]
    if s["note"]:
        lines.append(f"  note: {s['note']}")
    return "\n".join(lines)
