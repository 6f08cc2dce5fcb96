"""tensdrake plant STRUCTURE --plant pa1|pa2 [--times ...] --out FILE: the multi-OP vibration plant.

The study and its file are ``tensdrake.diagrams.plant_study``; this command parses, runs it and prints."""

from __future__ import annotations

from .common import CLIError, add_command, add_output, emit, load_structure, parse_floats, scenario_structure, warn

THESIS_TIMES = "0.5,0.75,1.0,1.25,1.5"   # Table 16: 0, T/4, T/2, 3T/4, T of the ch. 8 trajectory


def register(sub):
    p = add_command(sub, "plant", "the ch. 8 plant P_a1 (w1, w2, u -> z, y) or P_a2 (w1, u -> z, y) assembled over "
                                  "operating points of the reference trajectory; prints the open-loop H-inf norm "
                                  "of w -> z", run)
    p.add_argument("--plant", choices=["pa1", "pa2"], default="pa1", help="pa1: with base excitation w2; pa2: without")
    p.add_argument("--times", default=THESIS_TIMES,
                   help=f"operating times along the trajectory, s (default: Table 16, {THESIS_TIMES})")
    p.add_argument("--hold", choices=["dynamics", "statics"], default="dynamics",
                   help="operating points moving with the trajectory, driven by inverse-dynamics rest lengths "
                        "(default, as the thesis linearised during the motion), or at rest held by inverse statics")
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="the operating points lie on this scenario's motion (default: the chapter-8 motion)")
    p.add_argument("--body", default="",
                   help="the body the disturbance acts on and whose velocity is the performance output (default: the "
                        "platform on a free joint)")
    p.add_argument("--filtered-rates", action="store_true",
                   help="every cable's length rate through c s / (s + c), c = 1e4 rad/s, as in the author's "
                        "linearisation models (his simulation, and by default this one, use the exact rate)")
    add_output(p, "--out", directory=False, suffixes=(".npz",),
               help="write the plant to this .npz (A, B, C, D per operating point, signal names)")


def run(args):
    from tensdrake.diagrams.plant_study import plant_study, write_plants
    model = load_structure(args.structure)
    scenario_structure(args)
    from tensdrake.diagrams.linearization import STROKE_RATE_FILTER_C
    study = plant_study(model, args.plant, parse_floats(args.times, "--times"), args.hold, args.body, args.scenario,
                        STROKE_RATE_FILTER_C if args.filtered_rates else None)
    data = study.data
    if args.out:
        try:
            write_plants(args.out, study)
        except OSError as e:
            raise CLIError(f"--out: cannot write {args.out!r} ({e.strerror or e})") from None
        data["out"] = args.out
    emit(args, data, _text)
    for w in data["warnings"]:
        warn("plant", w)


def _text(d):
    lines = [f"{d['structure']}: plant {d['plant']} over t = {', '.join(f'{t:g}' for t in d['operating_times_s'])} s",
             f"  operating points: {d['operating_point']}",
             f"  H-inf (w -> z, open loop): {d['hinf_dB']:.2f} dB at {d['peak_Hz']:.1f} Hz"
             + (f"   (thesis: {d['thesis_hinf_dB']} dB)" if d["thesis_hinf_dB"] is not None else "")]
    for t, db, f, n, f1, x in zip(d["operating_times_s"], d["hinf_dB_per_op"], d["peak_Hz_per_op"],
                                  d["states_per_op"], d["first_mode_Hz_per_op"], d["excluded_modes_per_op"]):
        lines.append(f"    t = {t:5.3f} s: {db:7.2f} dB at {f:7.1f} Hz ({n} states, first mode {f1:.2f} Hz"
                     + (f", {x} rigid/artefact modes" if x else "") + ")")
    if d.get("out"):
        lines.append(f"  written to {d['out']}")
    return "\n".join(lines)
