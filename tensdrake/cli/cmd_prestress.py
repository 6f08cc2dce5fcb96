"""tensdrake prestress STRUCTURE: the cables (and home pose) that keep every tension >= a minimum along
the chapter-8 motion, under gravity and the motion's own loads. The study is
``tensdrake.diagrams.prestress_study``; this command parses, runs it and prints."""

from __future__ import annotations

from .common import add_command, emit, load_structure

POSES = ("design", "home")   # tensdrake.diagrams.prestress_study.POSES, spelled here so that --help needs no Drake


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
                        "the design study of docs/guide/prestressed.md), 'home' = the structure's own")
    p.add_argument("--samples", type=int, default=21,
                   help="instants of the first half cycle the MILP holds (plus rest; default 21)")
    p.add_argument("--check-samples", type=int, default=100, dest="check_samples",
                   help="evenly spaced instants of the whole motion for the check by inverse dynamics (default 100)")
    p.add_argument("--amplitude", type=float, default=1.0,
                   help="size of the motion: x the thesis's cable-length excursions (default 1)")
    p.add_argument("--motion", default=None, choices=("joints", "lengths"),
                   help="the ch. 8 motion from the design's home: 'joints' = the thesis's joint excursions (the "
                        "default away from the thesis home), 'lengths' = the thesis's cable-length command "
                        "started from that home (another motion); see docs/guide/prestressed.md")
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="along this scenario's motion (its motion: section, a motion of the structure's own) "
                        "instead of the ch. 8 motion; --amplitude scales it")
    p.add_argument("--dense-samples", type=int, default=501, dest="dense_samples",
                   help="instants of the half cycle where the conditioning and the tension margin are checked "
                        "(default 501: 1 ms)")
    p.add_argument("--solver", default="highs", choices=("highs", "bnb"),
                   help="MILP solver: HiGHS (default) or Drake's MixedIntegerBranchAndBound (slow on the full problem)")


def run(args):
    from tensdrake.diagrams.prestress_study import prestress_study
    model = load_structure(args.structure)
    data = prestress_study(model, args.t_min, args.t_max, args.pose, args.samples, args.check_samples, args.amplitude,
                           args.motion, args.dense_samples, args.solver, scenario=args.scenario)
    emit(args, data, _text)
    return 0 if data["feasible"] else 1


def _text(d) -> str:
    along = f"the {d['motion']} motion of {d['scenario']}" if d.get("scenario") else "the ch. 8 motion"
    lines = [f"{d['structure']}: keep every tension in [{d['t_min_N']:g}, {d['t_max_N']:g}] N along {along} "
             f"({d['design_samples']} sampled instants in the MILP, solver {d['solver']})"]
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
