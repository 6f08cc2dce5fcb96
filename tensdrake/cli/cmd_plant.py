"""tensdrake plant STRUCTURE --plant pa1|pa2 [--times ...] --out FILE: the multi-OP vibration plant."""

from __future__ import annotations

import math
import time

import numpy as np

from ..io import atomic_write
from .common import THESIS_STRUCTURE, CLIError, add_command, add_output, emit, load_structure, parse_floats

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
    add_output(p, "--out", directory=False, suffixes=(".npz",),
               help="write the plant to this .npz (A, B, C, D per operating point, signal names)")


def run(args):
    from tensdrake.diagrams.vibration_plants import assemble, disturbance_channels, hinf, operating_point, vibration_plant
    from tensdrake.diagrams.trajectory_loads import reference_motion

    times = parse_floats(args.times, "--times")
    if not times or any(not math.isfinite(t) or t < 0 for t in times):
        raise CLIError(f"--times: need finite times >= 0 s, got {args.times!r}")
    model = load_structure(args.structure)
    if not {"lower", "upper"} <= set(model.bodies):
        raise CLIError(f"{model.name}: the vibration plant needs a welded 'lower' base and a free 'upper' platform "
                       f"(the ch. 8 manipulator)")
    start = time.perf_counter()
    motion = reference_motion(model)   # the ch. 8 motion from this structure's home
    ops = [operating_point(model, t, motion, args.hold) for t in times]
    plants = [vibration_plant(model, op, args.plant) for op in ops]
    per_op = [hinf(disturbance_channels(p)) for p in plants]
    modes = [_structural_modes(p) for p in plants]
    total_db, peak_hz = hinf(disturbance_channels(assemble(plants)))
    data = {
        "structure": model.name, "plant": args.plant, "operating_times_s": times,
        "hinf_dB": total_db, "peak_Hz": peak_hz,
        "hinf_dB_per_op": [d for d, _ in per_op], "peak_Hz_per_op": [f for _, f in per_op],
        "states_per_op": [p.nstates for p in plants],
        "first_mode_Hz_per_op": [float(m.frequencies_Hz[0]) for m in modes],
        "excluded_modes_per_op": [int(m.excluded_modes) for m in modes],
        "inputs": list(plants[0].input_labels), "outputs": list(plants[0].output_labels),
        "hold": args.hold, "operating_point": ops[0].description,
        # the thesis's figure is of its structure over Table 16's points, moving with the motion
        "thesis_hinf_dB": {"pa1": 91.0, "pa2": 14.6}[args.plant] if (
            model.name == THESIS_STRUCTURE and args.hold == "dynamics" and times == parse_floats(THESIS_TIMES, "")) else None,
        "wall_s": time.perf_counter() - start,
    }
    if args.out:
        import json
        from importlib.metadata import version
        from tensdrake.diagrams.linearization import BASE_FILTER_TAU, STROKE_RATE_FILTER_C
        settings = {"structure": model.name, "plant": args.plant, "hold": args.hold, "times_s": times,
                    "base_filter_tau_s": BASE_FILTER_TAU, "stroke_rate_filter_c_rad_s": STROKE_RATE_FILTER_C,
                    "cables": "bilateral", "operating_point": ops[0].description,
                    "versions": {p: version(p) for p in ("drake", "numpy", "control", "tensdrake")}}
        arrays = {"times_s": np.array(times), "input_names": np.array(data["inputs"]),
                  "output_names": np.array(data["outputs"]), "settings_json": np.array(json.dumps(settings))}
        for k, p in enumerate(plants):
            arrays.update({f"A_{k}": p.A, f"B_{k}": p.B, f"C_{k}": p.C, f"D_{k}": p.D,
                           f"state_names_{k}": np.array(p.state_labels), f"rest_lengths_{k}": ops[k].rest_lengths,
                           f"q_{k}": ops[k].q, f"tensions_{k}": ops[k].tensions})
        try:
            with atomic_write(args.out, "wb") as f:
                np.savez(f, **arrays)
        except OSError as e:
            raise CLIError(f"--out: cannot write {args.out!r} ({e.strerror or e})") from None
        data["out"] = args.out
    emit(args, data, _text)


def _structural_modes(p):
    """Modes of the structure's own states (q_*, v_*), without the input filters: rigid or artefact modes
    (|lambda| ~ 0) are counted, never kept silently."""
    from ..modal import modal_analysis
    idx = [i for i, n in enumerate(p.state_labels) if n.startswith(("q_", "v_"))]
    return modal_analysis(np.asarray(p.A)[np.ix_(idx, idx)], len(idx) // 2)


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
