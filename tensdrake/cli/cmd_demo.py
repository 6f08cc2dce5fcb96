"""tensdrake demo [--out DIR] [--quick]: the chapter-8 story end to end, as a report folder."""

from __future__ import annotations

from .common import add_command, add_output, emit

DEFAULT_OUT = "out/demo"


def register(sub):
    p = add_command(sub, "demo", "the main job: the chapter-8 manipulator end to end (model, plants along the "
                                 "trajectory, CTC tracking with its Meshcat replay, IFF tuning, open vs closed "
                                 "loop under noise and the pulse), written as a report folder with index.html", run,
                    structure=False)
    add_output(p, "--out", True, f"report folder (default {DEFAULT_OUT}); replaced whole when the new one is "
                                 f"complete")
    p.add_argument("--quick", action="store_true", help="a short version (under a minute; the tests use it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="the report of this scenario instead (any structure): the sections that apply to it "
                        "(structure and statics, modes, tracking of its motion, the tuned loop, open vs closed loop "
                        "under its disturbance)")


def run(args):
    from tensdrake.diagrams.demo import run_demo

    if args.scenario:
        from tensdrake.diagrams.scenario_demo import run_scenario_demo
        res = run_scenario_demo(args.scenario, args.out or DEFAULT_OUT, quick=args.quick, progress=not args.no_progress)
    else:
        res = run_demo(args.out or DEFAULT_OUT, quick=args.quick, progress=not args.no_progress)
    emit(args, {"report": str(res.index), "wall_s": res.wall_s, "figures": res.figures},
         lambda d: f"report written: {d['report']}  ({d['wall_s']:.0f} s)")
