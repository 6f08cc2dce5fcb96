"""tensdrake statics STRUCTURE: self-stress states, mechanisms and the tensions that hold the pose."""

from __future__ import annotations

import math

from .common import CLIError, add_command, emit, load_structure

POSES = ("home",)


def register(sub):
    p = add_command(sub, "statics", "self-stress states, mechanisms and the cable tensions that hold a pose "
                                    "against gravity (inverse statics)", run)
    p.add_argument("--pose", default="home",
                   help="pose to analyse; 'home' = the model configuration (the only one for now)")
    p.add_argument("--t-min", type=float, default=0.0, dest="t_min",
                   help="least tension (N) a tension-only cable must carry (default 0)")
    p.add_argument("--bilateral", action="store_true",
                   help="let cables push (the thesis's model): minimum-norm tensions of the equality only")


def run(args):
    from .. import statics
    from ..kinematics import Kinematics

    if not (math.isfinite(args.t_min) and args.t_min >= 0):
        raise CLIError(f"--t-min {args.t_min:g} N: must be finite and >= 0 (a tension-only cable never pushes; "
                       f"--bilateral lets cables push)")
    if args.pose not in POSES:
        raise CLIError(f"--pose {args.pose!r}: only {', '.join(POSES)} (the model configuration) is supported")
    m = load_structure(args.structure)
    kin = Kinematics(m)  # built once, shared by every figure below
    a = statics.analyse(kin)
    r = statics.inverse_statics(kin, t_min=args.t_min, bilateral=args.bilateral)
    data = {
        "structure": m.name, "pose": args.pose,
        "dof": a.nq, "trivial_directions": a.n_trivial, "rank": a.rank,
        "self_stress_states": a.self_stress_states, "mechanisms": a.mechanism_count,
        "cables": [c.name for c in m.cables],
        "tensions_N": [float(t) for t in r.tensions],
        "min_tension_N": r.min_tension, "compressive_cables": r.compressive_cables,
        "method": r.method, "feasible": r.feasible, "held": r.held, "residual": r.residual,
        "t_min_N": args.t_min, "bilateral": args.bilateral, "message": r.message,
    }
    # can every cable carry prestress? (the self-stress state with the largest smallest tension)
    state, smallest, limiting = statics.best_prestress(kin)
    data.update({"prestressable": bool(smallest > 1e-9), "best_prestress_state": state.tolist(),
                 "best_prestress_min_ratio": smallest, "prestress_limiting_cables": limiting})
    # what the model's own rest lengths pull at this pose, and how far from equilibrium that is
    if all(c.rest_length is not None for c in m.cables):
        t_rl, imbalance = statics.rest_length_tensions(kin)
        data.update({"rest_length_tensions_N": t_rl.tolist(), "rest_length_imbalance": imbalance})
    emit(args, data, _text)


def _text(d) -> str:
    lines = [f"{d['structure']} at pose {d['pose']}: {d['dof']} coordinates ({d['trivial_directions']} trivial), "
             f"rank {d['rank']}, {d['self_stress_states']} self-stress state(s), {d['mechanisms']} mechanism(s)",
             f"inverse statics ({d['method']}): residual {d['residual']:.3g} (generalised force, N or N m), "
             f"{'feasible' if d['feasible'] else 'NOT feasible'} with tension-only cables"
             + (" (bilateral)" if d["bilateral"] else ""),
             f"  {'cable':8s} {'tension [N]':>14s}"]
    push = set(d["compressive_cables"])
    for i, (name, t) in enumerate(zip(d["cables"], d["tensions_N"]), start=1):
        lines.append(f"  {name:8s} {t:14.6g}" + ("   pushes" if i in push else ""))
    lines.append(f"min tension {d['min_tension_N']:.6g} N; compressive cables {d['compressive_cables'] or 'none'}")
    if d["message"]:
        lines.append(d["message"])
    if d["self_stress_states"]:
        lines.append("prestress: " + ("a self-stress state tensions every cable" if d["prestressable"] else
                                      f"no self-stress state tensions every cable; the best leaves cables "
                                      f"{d['prestress_limiting_cables']} at {d['best_prestress_min_ratio']:.3g} "
                                      f"x its largest tension"))
    if "rest_length_tensions_N" in d:
        t = d["rest_length_tensions_N"]
        lines.append(f"the model's rest lengths pull {min(t):.4g} .. {max(t):.4g} N here, leaving "
                     f"{d['rest_length_imbalance']:.3g} (generalised force, N or N m) unbalanced")
    return "\n".join(lines)
