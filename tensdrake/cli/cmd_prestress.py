"""tensdrake prestress STRUCTURE: the cables (and home pose) that keep every tension >= a minimum along
the chapter-8 motion, under gravity and the motion's own loads (see tensdrake.prestress)."""

from __future__ import annotations

import math
import time

import numpy as np

from .common import CLIError, add_command, emit, load_structure

POSES = ("design", "home")


def register(sub):
    p = add_command(sub, "prestress", "design study: the fewest added cables (and the home pose) with which "
                                      "every cable stays in tension along the ch. 8 motion (MILP), checked "
                                      "by inverse dynamics; exit code 1 when no design exists", run)
    p.add_argument("--min-tension", type=float, default=10.0, dest="t_min",
                   help="least tension every cable must keep, N (default 10)")
    p.add_argument("--max-tension", type=float, default=None, dest="t_max",
                   help="working load of a cable, N: the big-M of the MILP (default 1000)")
    p.add_argument("--pose", default="design", choices=POSES,
                   help="home pose: 'design' = the stage pose of manipulator-prestressed (found by "
                        "benchmarks/prestress_design.py), 'home' = the structure's own")
    p.add_argument("--samples", type=int, default=21,
                   help="instants of the first half cycle the MILP holds (plus rest; default 21)")
    p.add_argument("--check-samples", type=int, default=100, dest="check_samples",
                   help="evenly spaced instants of the whole motion for the check by inverse dynamics (default 100)")
    p.add_argument("--amplitude", type=float, default=1.0,
                   help="size of the motion: x the thesis's cable-length excursions (default 1)")
    p.add_argument("--motion", default=None, choices=("joints", "lengths"),
                   help="the ch. 8 motion from the design's home: 'joints' = the thesis's joint excursions (the "
                        "default away from the thesis home), 'lengths' = the thesis's cable-length command "
                        "started from that home (another motion); see diagrams/trajectory_loads.py")
    p.add_argument("--dense-samples", type=int, default=501, dest="dense_samples",
                   help="instants of the half cycle where the conditioning and the tension margin are checked "
                        "(default 501: 1 ms)")
    p.add_argument("--solver", default="highs", choices=("highs", "bnb"),
                   help="MILP solver: HiGHS (default) or Drake's MixedIntegerBranchAndBound (slow on the full problem)")


def run(args):
    from .. import prestress as ps
    from ..catalog import PRESTRESSED_POSE

    t_min, t_max = ps.check_tension_bounds(args.t_min, ps.T_MAX if args.t_max is None else args.t_max)
    if not (math.isfinite(args.amplitude) and args.amplitude > 0):
        raise CLIError(f"--amplitude {args.amplitude}: must be finite and > 0")
    for name, n, lo in (("--samples", args.samples, 2), ("--check-samples", args.check_samples, 2),
                        ("--dense-samples", args.dense_samples, 2)):
        if n < lo:
            raise CLIError(f"{name} {n}: need at least {lo}")
    model = load_structure(args.structure)
    if any(c.group == ps.ADDED_GROUP for c in model.cables):
        raise CLIError(f"{model.name} already has cables added by this study; start from the structure "
                       f"without them (e.g. manipulator)")
    if args.pose == "design" and model.name != "manipulator":
        raise CLIError(f"--pose design is the stage pose found for the chapter-8 manipulator; for "
                       f"{model.name} use --pose home")
    from tensdrake.diagrams.trajectory_loads import check_times, design_times, motion_loads, reference_motion
    from ..trajectory import JointMotion

    started = time.perf_counter()
    pose = ps.StagePose.from_vector(PRESTRESSED_POSE) if args.pose == "design" else None
    q = pose.q(model) if pose is not None else None
    moved = ps.model_at_pose(model, q) if q is not None else model
    # why the structure's own home needs more than cables: a motion that shortens every possible cable
    everything = ps.with_added_cables(model, ps.candidate_cables(model))
    collapse = ps.collapse_motion(everything, required=range(len(model.cables)))
    motion = reference_motion(moved, args.amplitude, args.motion)
    kind = "joints" if isinstance(motion, JointMotion) else "lengths"
    loads = motion_loads(moved, design_times(motion, args.samples), motion=motion)
    sel = ps.select_cables(moved, loads, t_min, t_max, solver=args.solver)
    data = {"structure": model.name, "t_min_N": t_min, "t_max_N": t_max, "pose": args.pose,
            "amplitude": args.amplitude, "motion": kind,
            "home_pose": pose.as_dict() if pose is not None else None,
            "pose_displacement_m": ps.node_displacement(model, q) if q is not None else 0.0,
            "collapse_motion_at_original_home": collapse is not None,
            "candidates": len(sel.candidates), "design_samples": int(len(loads.times)),
            "solver": args.solver, "feasible": sel.feasible, "message": sel.message,
            "solve_s": sel.solve_s, "solve_cpu_s": sel.solve_cpu_s, "added_cables": [], "added_count": 0}
    if sel.feasible:
        design = ps.prestressed_model(moved, sel.added, t_min, name=f"{model.name}-prestressed")
        check = ps.check_along(design, motion_loads(design, check_times(motion, args.check_samples), motion=motion),
                               t_min, t_max)
        data.update({
            "added_cables": [{"name": f"A{i + 1}", "nodes": list(pair), "length_m": float(L)}
                             for i, (pair, L) in enumerate(zip(sel.added, design.cable_lengths()[len(model.cables):]))],
            "added_count": len(sel.added), "added_length_m": sel.added_length, "added_mass_kg": sel.added_mass,
            "cable_specific_mass_kg_per_m": ps.CABLE_SPECIFIC_MASS,
            "self_stress_states": check.self_stress_states,
            "check_samples": int(len(check.times)), "check_feasible": check.all_feasible,
            # the design's margin: at the worst instant, the highest floor any tension distribution reaches
            "min_tension_N": check.best_floor_min, "min_tension_time_s": check.best_floor_time,
            # the tensions a tension-bounded controller commands (least norm, >= t_min: t_min where it binds)
            "allocated_min_tension_N": check.min_tension, "allocated_max_tension_N": check.max_tension,
            "allocated_min_tension_time_s": check.min_tension_time,
            "allocated_min_tension_cable": check.min_tension_cable,
            "home_tensions_N": [float(c.prestress) if c.prestress is not None else None for c in design.cables],
        })
        data.update(_dense_check(design, motion, args.dense_samples, t_min, t_max))
        # the 100 instants and the dense ones: the design holds the whole motion only if both do
        data["holds_motion"] = bool(data["check_feasible"] and data["dense_feasible"])
    data["wall_s"] = time.perf_counter() - started
    emit(args, data, _text)
    return 0 if sel.feasible else 1


def _dense_check(design, motion, samples: int, t_min: float, t_max: float) -> dict:
    """Every (T/2)/samples s of the half cycle (the second half mirrors it): the conditioning that matters
    for this motion and the tension margin LP of the design's cables.

    A cable-length command asks for q_dot = J^-1 l_dot of its commanded cables: near a fold of that map it
    swings the structure between sparse check instants (tensdrake.prestress.length_map_conditioning). A
    joint-space motion does not go through that map; there the Jacobian of all the design's cables must
    stay well conditioned (no direction the cables barely see)."""
    from tensdrake import prestress as ps
    from tensdrake.kinematics import Kinematics
    from tensdrake.trajectory import JointMotion
    from tensdrake.diagrams.trajectory_loads import motion_loads

    tr = motion.trajectory
    times = np.linspace(tr.t0 + 1e-9, tr.t0 + tr.period / 2, samples)
    loads = motion_loads(design, times, motion=motion)
    if isinstance(motion, JointMotion):
        cond, at = ps.jacobian_conditioning(Kinematics(design), loads.q, times)
        of = f"all {len(design.cables)} cables' Jacobian"
    else:
        cond, at = ps.length_map_conditioning(motion, times)
        of = f"the {motion.fk.n_cables} commanded cables' length map"
    margin = ps.tension_margin(design, loads, t_max)
    worst, when = margin.worst
    return {"conditioning": cond, "conditioning_of": of, "conditioning_time_s": at, "dense_samples": int(samples),
            "dense_margin_N": worst if math.isfinite(worst) else None, "dense_margin_time_s": when,
            "dense_infeasible_instants": int(np.sum(~np.isfinite(margin.best_min_tension))),
            "dense_feasible": bool(math.isfinite(worst) and worst >= t_min)}


def _text(d) -> str:
    lines = [f"{d['structure']}: keep every tension in [{d['t_min_N']:g}, {d['t_max_N']:g}] N along the ch. 8 "
             f"motion ({d['design_samples']} sampled instants in the MILP, solver {d['solver']})"]
    if d["collapse_motion_at_original_home"]:
        lines.append("  at its own home a motion shortens every possible cable (the structure collapses into "
                     "itself): added cables alone cannot prestress it")
    if d["home_pose"] is not None:
        hp = d["home_pose"]
        lines.append(f"  home pose: struts on the base at ({hp['lower_deg'][0]:.2f}, {hp['lower_deg'][1]:.2f}) deg, "
                     f"on the top at ({hp['upper_deg'][0]:.2f}, {hp['upper_deg'][1]:.2f}) deg, top turned "
                     f"{hp['yaw_deg']:.2f} deg at z = {hp['height_m']:.4f} m (nodes move "
                     f"{d['pose_displacement_m'] * 1e3:.1f} mm RMS)")
    if not d["feasible"]:
        lines.append(f"  infeasible: {d['message']}")
        return "\n".join(lines)
    lines.append(f"  {d['added_count']} added spool cable(s), {d['added_length_m']:.3f} m, "
                 f"{d['added_mass_kg'] * 1e3:.2f} g (at {d['cable_specific_mass_kg_per_m'] * 1e3:g} g/m, assumed); "
                 f"MILP {d['solve_s']:.2f} s ({d['solve_cpu_s']:.2f} s CPU)")
    lines += [f"    {c['name']:4s} {c['nodes'][0]}-{c['nodes'][1]}  {c['length_m']:.4f} m" for c in d["added_cables"]]
    lines.append(f"  check by inverse dynamics at {d['check_samples']} instants (tension-bounded allocation): "
                 + ("every tension >= the minimum" if d["check_feasible"] else "SOME INSTANT FAILS"))
    lines.append(f"    allocated tensions {d['allocated_min_tension_N']:.4g} .. {d['allocated_max_tension_N']:.4g} N "
                 f"(least-norm with every cable >= the minimum)")
    lines.append(f"    margin: every cable can be kept >= {d['min_tension_N']:.4g} N at every instant (the worst "
                 f"instant t = {d['min_tension_time_s']:.4f} s)")
    fm = d["dense_margin_N"]
    lines.append(f"  {d['motion']} motion, at {d['dense_samples']} instants of the half cycle: {d['conditioning_of']} "
                 f"sigma_min/sigma_max >= {d['conditioning']:.3g} (worst at t = {d['conditioning_time_s']:.4f} s); "
                 + (f"every cable can be kept >= {fm:.4g} N (worst t = {d['dense_margin_time_s']:.4f} s)" if fm is not None else
                    f"at {d['dense_infeasible_instants']} instants NO tension-only distribution balances the loads "
                    f"(first worst t = {d['dense_margin_time_s']:.4f} s)"))
    lines.append("  holds the motion: " + ("yes" if d["holds_motion"] else "NO"))
    return "\n".join(lines)
