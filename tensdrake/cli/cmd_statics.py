"""tensdrake statics STRUCTURE: self-stress states, mechanisms and the tensions that hold the pose."""

from __future__ import annotations

import numpy as np

from .common import add_command, emit, load_structure

POSES = ("home", "settled")


def register(sub):
    p = add_command(sub, "statics", "self-stress states, mechanisms and the cable tensions that hold a pose "
                                    "against gravity (inverse statics)", run)
    p.add_argument("--pose", default="home", choices=POSES,
                   help="pose to analyse: 'home' = the model configuration as written (default); 'settled' = where "
                        "the structure comes to rest under gravity with its own rest lengths (`tensdrake settle`)")
    p.add_argument("--t-min", type=float, default=0.0, dest="t_min",
                   help="least tension (N) a tension-only cable must carry (default 0)")
    p.add_argument("--bilateral", action="store_true",
                   help="let cables push (the thesis's model): minimum-norm tensions of the equality only")


def run(args):
    from .. import statics
    from ..kinematics import Kinematics

    m = load_structure(args.structure)
    settled = None
    if args.pose == "settled":
        from tensdrake.diagrams.equilibrium import settle
        settled = settle(m, bilateral=args.bilateral)
        m = settled.model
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
        "load_norm": float(np.linalg.norm(r.load)), "no_load": not bool(np.any(r.load)),
        "ground_cables": {str(k): why for k, why in statics.ground_cables(m).items()},
        "settled_displacement_m": None if settled is None else settled.displacement,
        "settled_relative_residual": None if settled is None else settled.equilibrium.relative_residual,
        "unheld": None if r.held else statics.unheld_explanation(kin),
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


METHODS = {"least-squares": "the unique tensions (least-squares)",
           "min-norm": "the minimum-norm tensions of the equilibrium equation (min-norm)",
           "qp": "the least prestress with every tension >= t_min (qp)"}


def _text(d) -> str:
    ground = d["ground_cables"]
    own = [k for k, why in ground.items() if why]
    lines = [f"{d['structure']} at pose {d['pose']}: {d['dof']} coordinates ({d['trivial_directions']} trivial), "
             f"rank {d['rank']}, {d['self_stress_states']} self-stress state(s)"
             + (f" ({len(own)} of them the fixed cables' own)" if own else "") + f", {d['mechanisms']} mechanism(s)"]
    if d["settled_displacement_m"] is not None:
        lines.append(f"settled pose: {1e3 * d['settled_displacement_m']:.4g} mm from the positions written (largest "
                     f"node displacement), an equilibrium to {d['settled_relative_residual']:.2g} of the force scale")
    for why in dict.fromkeys(ground.values()):
        names = [d["cables"][int(k) - 1] for k, w in ground.items() if w == why]
        lines.append(f"cable{'s' if len(names) > 1 else ''} {', '.join(names)}: {why}: no motion changes "
                     f"{'their' if len(names) > 1 else 'its'} length, so {'they act' if len(names) > 1 else 'it acts'} "
                     f"on no body and carr{'y' if len(names) > 1 else 'ies'} a self-stress of "
                     f"{'their' if len(names) > 1 else 'its'} own (placement leaves {'them' if len(names) > 1 else 'it'} out)")
    if d["no_load"] and not d["t_min_N"]:   # zero tensions would hold it: show what really does
        lines += _prestress_table(d)
    else:
        lines += _tension_table(d)
    if d["self_stress_states"]:
        lines.append("prestress: " + ("a self-stress state tensions every cable" if d["prestressable"] else
                                      f"no self-stress state tensions every cable; the best leaves cables "
                                      f"{', '.join(map(str, d['prestress_limiting_cables']))} at {_rounded(d['best_prestress_min_ratio']):.3g} "
                                      f"x its largest tension"))
    if "rest_length_tensions_N" in d:
        t = d["rest_length_tensions_N"]
        lines.append(f"the model's rest lengths pull {min(t):.4g} .. {max(t):.4g} N here, leaving "
                     f"{d['rest_length_imbalance']:.3g} (generalised force, N or N m) unbalanced")
    return "\n".join(lines)


def _rounded(ratio: float) -> float:
    """A ratio at round-off level as the zero it is (-1e-12 x a tension reads as a defect)."""
    return ratio if abs(ratio) > 1e-9 else 0.0


def _tension_table(d) -> list[str]:
    what = METHODS.get(d["method"], d["method"])
    if d["bilateral"]:
        head = (f"inverse statics with bilateral cables (--bilateral: cables may push), {what}: residual "
                f"{d['residual']:.3g} (generalised force, N or N m); the pose is {'held' if d['held'] else 'NOT held'}")
    else:
        floor = f", every tension >= {d['t_min_N']:g} N" if d["t_min_N"] else ""
        head = (f"inverse statics with tension-only cables{floor}, {what}: residual "
                f"{d['residual']:.3g} (generalised force, N or N m), "
                f"{'feasible' if d['feasible'] else 'NOT feasible'}")
    lines = [head, f"  {'cable':8s} {'tension [N]':>14s}"]
    push = set(d["compressive_cables"])
    for i, (name, t) in enumerate(zip(d["cables"], d["tensions_N"]), start=1):
        lines.append(f"  {name:8s} {t:14.6g}" + ("   pushes" if i in push else ""))
    lines.append(f"min tension {d['min_tension_N']:.6g} N; "
                 f"{'pushing' if d['bilateral'] else 'compressive'} cables {d['compressive_cables'] or 'none'}")
    if d["message"]:
        lines.append(d["message"])
    if d["unheld"]:
        lines += _unheld(d["unheld"])
    return lines


def _unheld(u) -> list[str]:
    """What inverse statics solved, and why a structure it says is not held may still stand."""
    lines = [f"what was solved: the tensions that balance gravity at this exact pose, struts rigid and the geometry "
             f"fixed (A t = Q to first order); gravity does work on {u['mechanisms']} infinitesimal mechanism(s) "
             f"here ({u['gravity_work']:.3g}, generalised force), which no cable tension can balance at this pose"]
    if u["prestress_stable"]:
        lines.append(f"why `modes` and `simulate` show it standing: the prestress ({u['prestress_source']}) stiffens "
                     f"the mechanism (geometric stiffness {min(u['prestress_stiffness_eigenvalues']):.4g} > 0), so the "
                     f"structure settles a little away from this pose (about {1e3 * u['sag_estimate_m']:.3g} mm, a "
                     f"first-order estimate) where its geometry balances gravity: `tensdrake settle STRUCTURE --out "
                     f"FILE.yaml` finds that pose, `tensdrake statics STRUCTURE --pose settled` analyses it")
    else:
        lines.append(f"the prestress ({u['prestress_source']}) does not stiffen the mechanism (geometric stiffness "
                     f"{min(u['prestress_stiffness_eigenvalues'], default=0.0):.4g}): the structure falls away from "
                     f"this pose")
    return lines


def _prestress_table(d) -> list[str]:
    """No gravity and no load: inverse statics asks for nothing (zero tensions); what a person wants to
    see is the prestress: the model's rest lengths' tensions and the best self-stress state."""
    rl = d.get("rest_length_tensions_N")
    state = [0.0 if abs(v) < 1e-9 else v for v in d["best_prestress_state"]] if d["self_stress_states"] else None
    lines = ["no load at this pose (gravity off): inverse statics needs no tension; the structure is held by "
             "its prestress" + (" (the model's rest lengths)" if rl is not None else "")]
    cols = [("prestress tension [N]", rl, "14.6g"), ("best self-stress state", state, "8.4f")]
    cols = [c for c in cols if c[1] is not None]
    lines.append(f"  {'cable':8s} " + "  ".join(f"{h:>22s}" for h, _, _ in cols))
    for i, name in enumerate(d["cables"]):
        lines.append(f"  {name:8s} " + "  ".join(f"{format(v[i], fmt):>22s}" for _, v, fmt in cols))
    if state is not None:
        lines.append("  (the self-stress state is scaled to its largest tension 1; any positive multiple balances too)")
    return lines
