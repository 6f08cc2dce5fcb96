"""The prestress design study: the cables (and home pose) that keep every tension >= a minimum along the
chapter-8 motion, under gravity and the motion's own loads (``tensdrake.prestress``), checked by inverse
dynamics along the whole motion and densely along its half cycle.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tensdrake import checks, prestress as ps
from tensdrake.catalog import PRESTRESSED_POSE, THESIS_STRUCTURE
from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.trajectory import JointMotion, ReferenceMotion

from .trajectory_loads import check_times, design_times, motion_loads, reference_motion, scenario_motion

POSES = ("design", "home")


def prestress_study(model: Tensegrity, t_min: float = 10.0, t_max: float | None = None, pose: str = "design",
                    samples: int = 21, check_samples: int = 100, amplitude: float = 1.0, motion_kind: str | None = None,
                    dense_samples: int = 501, solver: str = "highs", scenario: str | None = None) -> dict:
    """The fewest added cables (and, with ``pose`` design, the stage pose of manipulator-prestressed) that
    keep every tension in [t_min, t_max] N along the ch. 8 motion (``amplitude`` x its size;
    ``motion_kind`` joints or lengths, default: the structure's own) or along the motion of the scenario
    file ``scenario`` (its ``motion``, ``amplitude`` x its size), by the MILP over ``samples``
    instants, checked by inverse dynamics at ``check_samples`` instants and at ``dense_samples`` of the half cycle.
    ``feasible`` False: no design exists (``message`` says why)."""
    t_min, t_max = ps.check_tension_bounds(t_min, ps.T_MAX if t_max is None else t_max)
    checks.positive(amplitude, "amplitude (x the thesis's motion)", ModelError)
    for name, n in (("samples", samples), ("check samples", check_samples), ("dense samples", dense_samples)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ModelError(f"{name} {n}: need an integer of at least 2")
    if pose not in POSES:
        raise ModelError(f"pose must be one of {', '.join(POSES)} (got {pose!r})")
    if any(c.group == ps.ADDED_GROUP for c in model.cables):
        raise ModelError(f"{model.name} already has cables added by this study; start from the structure "
                         f"without them (e.g. manipulator)")
    if scenario and motion_kind is not None:
        raise ModelError(f"motion {motion_kind!r} is a kind of the chapter-8 motion; a scenario brings its own "
                         f"motion: give one or the other")
    if pose == "design" and model.name != THESIS_STRUCTURE:
        raise ModelError(f"pose design is the stage pose found for the chapter-8 manipulator; for "
                         f"{model.name} use pose home")
    started = time.perf_counter()
    stage = ps.StagePose.from_vector(PRESTRESSED_POSE) if pose == "design" else None
    q = stage.q(model) if stage is not None else None
    moved = ps.model_at_pose(model, q) if q is not None else model
    # why the structure's own home needs more than cables: a motion that shortens every possible cable
    everything = ps.with_added_cables(model, ps.candidate_cables(model))
    collapse = ps.collapse_motion(everything, required=range(len(model.cables)))
    if scenario:
        motion = scenario_motion(moved, scenario, amplitude)
        kind = motion.label.removesuffix(" motion")
    else:
        motion = reference_motion(moved, amplitude, motion_kind)
        kind = "joints" if isinstance(motion, JointMotion) else "lengths"
    loads = motion_loads(moved, design_times(motion, samples), motion=motion)
    sel = ps.select_cables(moved, loads, t_min, t_max, solver=solver)
    data = {"structure": model.name, "t_min_N": t_min, "t_max_N": t_max, "pose": pose,
            "amplitude": amplitude, "motion": kind, "scenario": scenario or None,
            "home_pose": stage.as_dict() if stage is not None else None,
            "pose_displacement_m": ps.node_displacement(model, q) if q is not None else 0.0,
            "collapse_motion_at_original_home": collapse is not None,
            "candidates": len(sel.candidates), "design_samples": int(len(loads.times)),
            "solver": solver, "feasible": sel.feasible, "message": sel.message,
            "solve_s": sel.solve_s, "solve_cpu_s": sel.solve_cpu_s, "added_cables": [], "added_count": 0}
    if sel.feasible:
        design = ps.prestressed_model(moved, sel.added, t_min, name=f"{model.name}-prestressed")
        check = ps.check_along(design, motion_loads(design, check_times(motion, check_samples), motion=motion),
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
        data.update(_dense_check(design, motion, dense_samples, t_min, t_max))
        # the 100 instants and the dense ones: the design holds the whole motion only if both do
        data["holds_motion"] = bool(data["check_feasible"] and data["dense_feasible"])
    data["wall_s"] = time.perf_counter() - started
    return data


def _dense_check(design, motion, samples: int, t_min: float, t_max: float) -> dict:
    """Every (T/2)/samples s of the half cycle (the second half mirrors it): the conditioning that matters
    for this motion and the tension margin LP of the design's cables.

    A cable-length command asks for q_dot = J^-1 l_dot of its commanded cables: near a fold of that map it
    swings the structure between sparse check instants (tensdrake.prestress.length_map_conditioning). A
    joint-space motion does not go through that map; there the Jacobian of all the design's cables must
    stay well conditioned (no direction the cables barely see)."""
    tr = motion.trajectory
    times = np.linspace(tr.t0 + 1e-9, tr.t0 + tr.period / 2, samples)
    loads = motion_loads(design, times, motion=motion)
    if not isinstance(motion, ReferenceMotion):       # a joint-space motion (the thesis's carried over, or one's own)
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
