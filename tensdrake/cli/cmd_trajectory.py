"""tensdrake trajectory STRUCTURE --time T: the chapter-8 reference motion at one time."""

from __future__ import annotations

import math

from ..trajectory import held_pose_note
from .common import CLIError, add_command, emit, load_structure, scenario_structure


def register(sub):
    p = add_command(sub, "trajectory", "the chapter-8 reference trajectory at one time: top-platform pose and "
                    "velocity, cable lengths, coordinates (forward kinematics from the commanded lengths)",
                    run_trajectory)
    p.add_argument("--time", type=float, required=True, metavar="T", help="time in s (finite, >= 0)")
    p.add_argument("--scenario", metavar="FILE.yaml", default=None,
                   help="this scenario's motion (default: the chapter-8 motion from the structure's home)")


def run_trajectory(args):
    from tensdrake.diagrams.trajectory_loads import scenario_motion

    t = args.time
    if not (math.isfinite(t) and t >= 0):
        raise CLIError(f"--time {t}: must be a finite number of seconds >= 0")
    model = load_structure(args.structure)
    scenario_structure(args)
    motion = scenario_motion(model, args.scenario)   # a TrajectoryError is a ModelError: one line, exit 2
    s = motion.state(t)
    tr = motion.trajectory
    data = {"structure": model.name, "time_s": t, "t0_s": tr.t0, "t_end_s": tr.t_end,
            "period_s": tr.period if tr.uniform else None, "platform": motion.platform,
            "position_m": _finite(s.position), "euler_zyx_deg": _finite(s.euler_zyx_deg),
            "velocity_m_s": _finite(s.velocity), "angular_velocity_rad_s": _finite(s.angular_velocity),
            "cable_lengths_m": s.lengths.tolist(), "cable_length_rates_m_s": s.length_rates.tolist(),
            "q_names": motion.q_names, "q": s.q.tolist(), "q_dot": s.v.tolist(), "q_ddot": s.a.tolist(),
            "newton_iterations": int(s.newton_iterations), "pose_held": held_pose_note(tr, t)}
    emit(args, data, _text)


def _finite(x):
    """A list, or None where the motion has no platform to report (NaN)."""
    import numpy as np
    return None if not np.all(np.isfinite(x)) else np.asarray(x).tolist()


def _text(d) -> str:
    f3 = lambda xs, k=4: "[" + ", ".join(f"{x:.{k}f}" for x in xs) + "]"
    end = "periodic" if d["t_end_s"] is None else f"to {d['t_end_s']:g} s"
    lines = [f"{d['structure']} at t = {d['time_s']:g} s (motion from {d['t0_s']:g} s, {end})"]
    if d["platform"] is not None:
        lines += [f"  {d['platform']} platform position [x, y, z]   {f3(d['position_m'])} m",
                  f"  euler ZYX [yaw, pitch, roll]        {f3(d['euler_zyx_deg'], 3)} deg",
                  f"  velocity                            {f3(d['velocity_m_s'])} m/s",
                  f"  angular velocity (world)            {f3(d['angular_velocity_rad_s'])} rad/s"]
    lines.append("  cable   length m   rate m/s")
    lines += [f"  {i + 1:5d}   {l:.6f}   {r:+.5f}"
              for i, (l, r) in enumerate(zip(d["cable_lengths_m"], d["cable_length_rates_m_s"]))]
    lines.append("  coordinate   q (rad or m)  q_dot (per s)")
    lines += [f"  {n:12s} {q:+13.6f}  {v:+13.5f}" for n, q, v in zip(d["q_names"], d["q"], d["q_dot"])]
    if d["pose_held"]:
        lines.insert(1, f"  note: {d['pose_held']}")
    return "\n".join(lines)
