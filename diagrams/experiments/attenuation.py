"""Table 20 (thesis ch. 8.3): open loop against closed loop along the chapter-8 motion, under white noise on
the top platform and the base or under the force pulse on the top platform.

For a disturbance d and a loop (``ctc``: the motion control alone, the thesis's "open loop"; ``ctc+iff``:
with the vibration loop), the deviation of the top platform from a run without the disturbance is

    Delta w_i = w_i - w_i0                                                       (8.4)

for w in {u (position, m), u_dot (velocity, m/s), phi (roll-pitch-yaw angles, rad), phi_dot (angular
velocity, rad/s)} and i in {x, y, z} (world axes). The relative average power attenuation is

    Delta S_ii = (S_ii,open - S_ii,closed) / S_ii,open                           (8.5)

with S the mean of Delta w_i^2 over the evaluation window.

The undisturbed run w_i0 (``reference``): the author's post-processing (``signal_postproc.m``) subtracts
one undisturbed run, "No vibration", from both loops' disturbed runs (``shared``: here the open loop's
undisturbed run; ``shared-closed``: the closed loop's); which loop that run had is not in his files.
``per-loop`` subtracts each loop's own undisturbed run, so that a deviation is the disturbance's alone.
Every result holds all three (``by_reference``); ``reference`` names the one of ``attenuation_percent``.

The window (``window``): ``thesis`` is the author's: his logs keep t > 0.5 s (the motion; the noise has
acted since 0.1 s), the pulse's from t > 0.5 + 35/148 s (its falling edge, 0.7365 s); ``onset`` starts
the noise's window at its onset (0.1 s), the pulse's at the same falling edge. A noise realisation is
one seed (the top and the base streams both follow it); every entry of the table is given as the mean
and the spread (sample standard deviation) over the seeds, the pulse being deterministic. The pulse's
direction is not in the thesis: the author fed one scalar into the six-channel wrench, which Simulink's
scalar expansion puts on all six channels at once (``all-six``: 148 N on Fx, Fy, Fz and 148 N m on Tx,
Ty, Tz; the default with the ``thesis`` preset); the other presets push along +x (``PULSE_DIRECTIONS``).

Each run is a task of ``tensdrake.sweep.run_sweep`` (a local process pool, or a dask.distributed
cluster); the undisturbed runs do not depend on the seed and run once. A run that leaves the reference
(farther than ``COLLAPSE_M``; or stopped by the runner's loss-of-equilibrium monitor) makes the result
``valid: false`` with the time each such run left it (``collapsed_runs``): its deviations measure a
structure fallen to another configuration, not a disturbance. A stopped run is shorter: each seed is then
measured over the samples its four runs share (``window_to_s``). Besides Table 20 the experiment
reports the IFF power flow F_i d(delta_i)/dt (eq. 8.6, Fig. 66) and the mid-cable force fluctuations
(Fig. 65), plots Figs. 63-66, and writes the scenario file of every run.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from tensdrake import checks
from tensdrake.catalog import THESIS_STRUCTURE
from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import ScenarioError, load_scenario, loop_law_name, preset_names, scenario_model, uses_ctc, with_disturbance
from tensdrake.diagrams.station import build_station
from tensdrake.errors import ExperimentError
from tensdrake.io import write_json
from tensdrake.sweep import run_sweep
from tensdrake.systems import disturbances as dist
from tensdrake.systems.controllers.computed_torque import ControllerSettingError
from tensdrake.systems.controllers.iff import piezo_cables

from .run import injection_cause

AXES = ("x", "y", "z")
SIGNALS = ("u", "u_dot", "phi", "phi_dot")
SIGNAL_UNITS = {"u": "m", "u_dot": "m/s", "phi": "rad", "phi_dot": "rad/s"}   # world axes x, y, z
DISTURBANCES = ("noise", "pulse", "scenario")   # scenario: the scenario file's own top wrench (sized for it)
# An axis whose open-loop deviation power is below this fraction of the largest axis's (the same signal;
# 1 % of its rms) was not excited by the disturbance (a pulse along x on the y axis): its attenuation,
# a ratio of two near-zero powers, is no number (it read -2.75e8 % before this floor).
NOT_EXCITED_RTOL = 1e-4

# Table 20 as printed (%): white noise on the top platform and the base; the force pulse after its edge.
THESIS_TABLE20 = {
    "noise": {"x": {"u": 88.6, "u_dot": 86.7, "phi": 48.3, "phi_dot": 9.8},
              "y": {"u": 83.4, "u_dot": 82.6, "phi": 73.4, "phi_dot": 11.3},
              "z": {"u": 87.1, "u_dot": 64.8, "phi": 47.0, "phi_dot": 27.4}},
    "pulse": {"x": {"u": 68.5, "u_dot": 73.2, "phi": 94.8, "phi_dot": 66.4},
              "y": {"u": 91.3, "u_dot": 87.8, "phi": 65.3, "phi_dot": 46.3},
              "z": {"u": 94.7, "u_dot": 91.0, "phi": 77.3, "phi_dot": 59.7}},
}


# A run has left the reference (the structure fell to another configuration) when its top platform is
# farther than this from the reference: the CTC alone tracks to ~3 mm on the thesis-ctc preset (the station's
# guide page, docs/guide/station.md), a collapse is tens of mm. Deviations of a collapsed run measure nothing; Table 20 says so.
COLLAPSE_M = 0.02

REFERENCES = ("shared", "shared-closed", "per-loop")    # the undisturbed run(s) of eq. 8.4 (module text)
WINDOWS = ("thesis", "onset")
MOTION_START_S = 0.5          # the ch. 8 cycle starts at 0.5 s (Fig. 52); the author's logs keep t > 0.5 s
# The pulse's force along a unit direction, or (``all-six``) Simulink's scalar expansion of the author's
# one-channel pulse onto the six-channel wrench: 148 N on Fx, Fy, Fz and 148 N m on Tx, Ty, Tz.
PULSE_DIRECTIONS = ("x", "y", "z", "xyz", "all-six")


def default_pulse_direction(preset: str) -> str:
    """The author's set-up (preset ``thesis``) feeds his one pulse signal to all six wrench channels; the
    other presets push along +x.

    Args:
        preset: a preset name or a scenario file.

    Returns:
        ``all-six`` or ``x``.
    """
    return "all-six" if preset == "thesis" else "x"


# --------------------------------------------------------------------------------------------------
# The metric (pure arithmetic: tests feed it signals of known power)
# --------------------------------------------------------------------------------------------------

def average_power(x, t, t_from: float | None = None) -> np.ndarray:
    """Mean square of each column of x over [t_from, t_end] (trapezoid rule over time / duration).

    Args:
        x: the signal, (samples,) or (samples, columns).
        t: the times, s.
        t_from: the window's start, s, or None (all samples).

    Returns:
        The mean square per column.

    Raises:
        ExperimentError: fewer than two samples in the window.
    """
    x, t = np.asarray(x, float), np.asarray(t, float)
    if x.ndim == 1:
        x = x[:, None]
    keep = np.ones(len(t), bool) if t_from is None else t >= t_from
    if keep.sum() < 2:
        raise ExperimentError(f"average power: fewer than two samples after t = {t_from} s")
    tt, xx = t[keep], x[keep]
    return np.trapezoid(xx ** 2, tt, axis=0) / (tt[-1] - tt[0])


def relative_power_attenuation(open_dev, closed_dev, t, t_from: float | None = None) -> np.ndarray:
    """Eq. 8.5 per column, in percent: 100 (S_open - S_closed) / S_open; NaN for a column the disturbance
    did not excite (S_open below NOT_EXCITED_RTOL x the largest column's, or 0).

    Args:
        open_dev: the open loop's deviation (8.4), (samples, columns).
        closed_dev: the closed loop's.
        t: the times, s.
        t_from: the window's start, s, or None.

    Returns:
        Delta S per column, %.
    """
    s_open = average_power(open_dev, t, t_from)
    s_closed = average_power(closed_dev, t, t_from)
    quiet = s_open <= NOT_EXCITED_RTOL * float(np.max(s_open, initial=0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(quiet, np.nan, 100.0 * (s_open - s_closed) / s_open)


def task_signals(series: dict) -> dict:
    """u, u_dot, phi, phi_dot (samples x 3) of the performance body from a station run's logged series:
    the disturbed body's when the scenario names one (``body.pose`` = [roll pitch yaw x y z],
    ``body.velocity`` = [v (3), w (3)]), else the top platform's (``platform.pose``, ``platform.velocity``
    = [w (3), v (3)]); world frame.

    Args:
        series: a run's logged series.

    Returns:
        ``u`` (m), ``u_dot`` (m/s), ``phi`` (rad), ``phi_dot`` (rad/s), each (samples, 3).
    """
    if "body_pose" in series:
        pose, vel = np.asarray(series["body_pose"]), np.asarray(series["body_velocity"])
        return {"u": pose[:, 3:6], "u_dot": vel[:, 0:3], "phi": pose[:, 0:3], "phi_dot": vel[:, 3:6]}
    pose, vel = np.asarray(series["platform_pose"]), np.asarray(series["platform_velocity"])
    return {"u": pose[:, 3:6], "u_dot": vel[:, 3:6], "phi": pose[:, 0:3], "phi_dot": vel[:, 0:3]}


def table20(open_run: dict, closed_run: dict, open_ref: dict, closed_ref: dict, t, t_from) -> dict:
    """{axis: {signal: %}} from four runs' task signals: deviations (8.4) of the disturbed runs from the
    undisturbed ones given for each loop (the same run twice: one shared reference), then eq. 8.5.

    Args:
        open_run: the disturbed open loop's task signals.
        closed_run: the disturbed closed loop's.
        open_ref: the undisturbed run subtracted from the open loop's.
        closed_ref: the undisturbed run subtracted from the closed loop's.
        t: the times, s.
        t_from: the window's start, s.

    Returns:
        ``{axis: {signal: %}}``.
    """
    out = {a: {} for a in AXES}
    for w in SIGNALS:
        att = relative_power_attenuation(open_run[w] - open_ref[w], closed_run[w] - closed_ref[w], t, t_from)
        for i, a in enumerate(AXES):
            out[a][w] = None if np.isnan(att[i]) else float(att[i])     # None: not excited
    return out


def reference_runs(convention: str, open_ref, closed_ref) -> tuple:
    """(undisturbed run for the open loop, for the closed loop) under a reference convention.

    Args:
        convention: ``shared``, ``shared-closed`` or ``per-loop``.
        open_ref: the open loop's undisturbed run.
        closed_ref: the closed loop's.

    Returns:
        ``(for the open loop, for the closed loop)``.

    Raises:
        ExperimentError: an unknown convention.
    """
    if convention not in REFERENCES:
        raise ExperimentError(f"reference must be one of {', '.join(REFERENCES)} (got {convention!r})")
    return {"shared": (open_ref, open_ref), "shared-closed": (closed_ref, closed_ref),
            "per-loop": (open_ref, closed_ref)}[convention]


def phi_as_yaw_pitch_roll(table: dict) -> dict:
    """The phi column with its rows reversed: the author's angles came from quat2eul(q, 'ZYX'), whose
    columns are [yaw, pitch, roll]; if Table 20 lists them as x, y, z, its "x" is the rotation about z.

    Args:
        table: ``{axis: {signal: %}}``.

    Returns:
        ``{axis: %}`` of phi, rows reversed.
    """
    return {a: table[b]["phi"] for a, b in zip(AXES, reversed(AXES))}


# --------------------------------------------------------------------------------------------------
# The runs
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One run: a preset, the loop (``ctc`` or ``ctc+iff``), a disturbance (``none``, ``noise``,
    ``pulse``), the seed of the noise, the IFF gain (None: the preset's), the duration (None: the
    preset's) and the loop cables (None: the preset's; else the piezo stacks are moved there).

    Args:
        preset: a preset name or a scenario file.
        controller: the run's controller: the open loop (``ctc``; ``none`` for a loop at rest) or the closed
            loop (the scenario's, e.g. ``ctc+iff``).
        disturbance: ``none``, ``noise``, ``pulse`` or ``scenario``.
        seed: the noise's seed offset.
        gain: m/s, or None.
        duration: s, or None.
        log_period: s, or None (the preset's).
        loop_cables: 1-based, or None.
        pulse_direction: one of ``PULSE_DIRECTIONS``.
        top_filter_tau: s, the top wrench through 1 / (tau s + 1)^2 (0: unfiltered).
    """
    preset: str
    controller: str
    disturbance: str
    seed: int = 0
    gain: float | None = None
    duration: float | None = None
    log_period: float | None = None
    loop_cables: tuple[int, ...] | None = None
    pulse_direction: str = "x"       # PULSE_DIRECTIONS
    top_filter_tau: float = 0.0      # s: the top wrench through 1 / (tau s + 1)^2 (0: unfiltered)


def pulse_of(direction: str):
    """The ch. 8.3 pulse (148 N, 0.5 to 0.7365 s) in one of ``PULSE_DIRECTIONS``.

    Args:
        direction: ``x``, ``y``, ``z``, ``xyz`` or ``all-six``.

    Returns:
        The :class:`tensdrake.systems.disturbances.ForcePulse`.

    Raises:
        ExperimentError: an unknown direction.
    """
    if direction not in PULSE_DIRECTIONS:
        raise ExperimentError(f"pulse direction must be one of {', '.join(PULSE_DIRECTIONS)} (got {direction!r})")
    if direction == "all-six":
        p = dist.thesis_pulse((1.0, 1.0, 1.0))
        return replace(p, amplitude=p.amplitude * np.sqrt(3.0), torque=[p.amplitude] * 3)
    return dist.thesis_pulse({"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "xyz": (1, 1, 1)}[direction])


def scenario_of(case: Case):
    """The station scenario of a case: the preset, its loop and disturbance, the noise seeded by ``seed``
    (top stream Simulink's 23341 + seed, base 23342 + seed: PCG64 streams 0 and 1, independent). The
    scenario's own seed (the sensor noise of the physical preset) stays the preset's in every run, so the
    deviation from the undisturbed run (8.4) is the disturbance's alone.

    Args:
        case: the case.

    Returns:
        The scenario.
    """
    s = load_scenario(case.preset)
    own = s.top_wrench if case.disturbance == "scenario" else None
    s = replace(s, controller=case.controller)
    if case.duration is not None:
        s = replace(s, duration=float(case.duration))
    if case.log_period is not None:
        s = replace(s, log_period=float(case.log_period))
    if case.gain is not None:
        s = replace(s, loop=replace(s.loop, gains=[float(case.gain)]))
    if case.loop_cables is not None:
        cables = [int(k) for k in case.loop_cables]
        s = replace(s, piezo_cables=cables, loop=replace(s.loop, cables=cables))
    if case.disturbance in ("none", "scenario"):
        s = with_disturbance(s, "none")                    # the undisturbed reference (8.4)
    if case.disturbance == "scenario":
        s = replace(s, top_wrench=own, disturbance="custom")
    if case.disturbance != "none":
        if case.disturbance != "scenario":
            s = with_disturbance(s, case.disturbance)
            if case.disturbance == "pulse":
                s = replace(s, top_wrench=replace(s.top_wrench, pulse=pulse_of(case.pulse_direction)))
        top, base = s.top_wrench, s.base_motion
        if case.top_filter_tau > 0:
            top = replace(top, filter_tau=float(case.top_filter_tau))
        if top.noise is not None:
            top = replace(top, noise=replace(top.noise, seed=top.noise.seed + int(case.seed)))
        if base is not None and base.noise is not None:
            base = replace(base, noise=replace(base.noise, seed=base.noise.seed + int(case.seed)))
        s = replace(s, top_wrench=top, base_motion=base)
    return s


def left_reference_at(t, q, q_ref, start: int, limit: float = COLLAPSE_M) -> float | None:
    """The first time (s) the top platform's position (model coordinates ``start + 3 .. start + 6`` of its
    free joint) is farther than ``limit`` (m) from the reference, None if never.

    Args:
        t: the times, s.
        q: the coordinates, (samples, nq).
        q_ref: the reference coordinates, same shape.
        start: the index of the free joint's first coordinate.
        limit: m.

    Returns:
        The time, s, or None.
    """
    far = np.linalg.norm(q[:, start + 3:start + 6] - q_ref[:, start + 3:start + 6], axis=1) > limit
    return float(t[np.argmax(far)]) if far.any() else None


def run_case(case: Case) -> dict:
    """Build and run one case (a sweep task: module level, plain values in and out). Returns the logged
    time, the task signals, the loop cables' tensions and power, the summary (with the time the run left
    the reference, if it did) and the scenario as YAML.

    Args:
        case: the case.

    Returns:
        The run's record.
    """
    s = scenario_of(case)
    station = build_station(s)
    r = run(station, progress=False)
    loop = [c - 1 for c in s.loop.cables]        # the IFF cables, also in the open loop (held there)
    summary = dict(r.summary)
    summary["left_reference_at_s"] = None
    if "q_reference" in r.series and station.top_platform is not None:
        joint = station.model.joint_of(station.top_platform).name
        summary["left_reference_at_s"] = left_reference_at(r.t, r.series["q"], r.series["q_reference"],
                                                           r.q_names.index(f"{joint}.roll"))
    return {"case": case, "t": r.t, "signals": task_signals(r.series),
            "loop_tensions": np.asarray(r.series["tensions"])[:, loop], "loop_cables": [i + 1 for i in loop],
            "power": np.asarray(r.series["power"]) if "power" in r.series else None,
            "summary": summary, "scenario_yaml": yaml_dump_typed(s),
            "gains": [float(g) for g in s.loop.gains]}


def window_start(case: Case, window: str = "thesis") -> float:
    """Where the metric's window opens: the pulse's falling edge; the noise's onset (``onset``) or, later
    of it and the motion's start (``thesis``: the author kept t > 0.5 s).

    Args:
        case: a disturbed case.
        window: ``thesis`` or ``onset``.

    Returns:
        The start, s.

    Raises:
        ExperimentError: an unknown window, or a scenario with neither a pulse nor a noise.
    """
    if window not in WINDOWS:
        raise ExperimentError(f"window must be one of {', '.join(WINDOWS)} (got {window!r})")
    s = scenario_of(case)
    if s.top_wrench.pulse is not None:
        p = s.top_wrench.pulse
        return float(p.start + p.duration)
    if s.top_wrench.noise is not None:
        onset = float(s.top_wrench.noise.start)
        return max(onset, MOTION_START_S) if window == "thesis" else onset
    raise ExperimentError(f"{case.preset}: the scenario has neither a pulse nor a noise on its top wrench to "
                          f"measure the attenuation of (top_wrench.pulse / top_wrench.noise)")


def cases(disturbance: str, preset: str, gain: float | None, seeds: int, duration: float | None = None,
          log_period: float | None = None, loop_cables=None, window: str = "thesis",
          pulse_direction: str | None = None, top_filter_tau: float = 0.0) -> list[Case]:
    """The runs of one experiment: the two undisturbed references, then per seed the open and the closed
    loop (one seed for the deterministic pulse).

    Args:
        disturbance: ``noise``, ``pulse`` or ``scenario`` (a scenario file's own top wrench).
        preset: a preset name or a scenario file.
        gain: m/s, one IFF gain for every loop, or None (the preset's).
        seeds: noise realisations (>= 1; one for the pulse).
        duration: s of every run, or None (the preset's).
        log_period: s, or None.
        loop_cables: 1-based, or None (the preset's).
        window: ``thesis`` or ``onset``.
        pulse_direction: one of ``PULSE_DIRECTIONS``, or None (:func:`default_pulse_direction`).
        top_filter_tau: s (>= 0).

    Returns:
        The cases.

    Raises:
        ExperimentError: a setting out of range, or a duration that leaves no window.
    """
    if disturbance not in DISTURBANCES:
        raise ExperimentError(f"disturbance must be one of {DISTURBANCES} (got {disturbance!r})")
    is_file = str(preset).lower().endswith((".yaml", ".yml"))
    if preset not in preset_names() and not is_file:
        raise ExperimentError(f"preset must be one of {', '.join(preset_names())} or a scenario file (got {preset!r})")
    if disturbance == "scenario" and not is_file:
        raise ExperimentError("disturbance scenario: the disturbance of a scenario file (--scenario FILE)")
    # the closed loop is the scenario's (the presets': CTC + IFF), the open loop the same without its loop
    controller = load_scenario(preset).controller
    closed = controller if loop_law_name(controller) else ("ctc+iff" if uses_ctc(controller) else "iff")
    opened = "ctc" if uses_ctc(closed) else "none"
    if isinstance(seeds, bool) or not (isinstance(seeds, (int, np.integer)) and seeds >= 1):
        raise ExperimentError(f"seeds must be a positive integer (got {seeds!r})")
    if gain is not None:
        checks.positive(gain, "IFF gain (m/s)", ExperimentError, zero_ok=True)
    if duration is not None:
        checks.positive(duration, "duration (s)", ExperimentError)
    n = 1 if disturbance == "pulse" or (disturbance == "scenario" and load_scenario(preset).top_wrench.noise is None) \
        else int(seeds)
    pulse_direction = default_pulse_direction(preset) if pulse_direction is None else pulse_direction
    if disturbance == "pulse":
        pulse_of(pulse_direction)              # a bad direction is one message here
    kw = dict(gain=gain, duration=duration, log_period=log_period,
              loop_cables=None if loop_cables is None else tuple(int(k) for k in loop_cables))
    out = [Case(preset, opened, "none", 0, **kw), Case(preset, closed, "none", 0, **kw)]
    kw["pulse_direction"] = pulse_direction if disturbance == "pulse" else "x"
    if not (np.isfinite(top_filter_tau) and top_filter_tau >= 0):
        raise ExperimentError(f"top filter tau must be a time >= 0 s (got {top_filter_tau!r})")
    kw["top_filter_tau"] = float(top_filter_tau)
    if loop_cables is not None:     # a bad cable list is one message here, not a failed run in a worker
        s = scenario_of(out[1])
        try:
            piezo_cables(scenario_model(s), s.loop.cables)
        except (ScenarioError, ControllerSettingError) as e:
            raise ExperimentError(f"loop cables {list(loop_cables)}: {e}") from None
    for k in range(n):
        out += [Case(preset, opened, disturbance, k, **kw), Case(preset, closed, disturbance, k, **kw)]
    t_from, length = window_start(out[2], window), scenario_of(out[2]).duration
    if length <= t_from + 0.01:
        start = ("the falling edge" if disturbance == "pulse" else "the onset" if window == "onset" else
                 "the motion, as the author kept it; window onset: from the noise onset")
        raise ExperimentError(f"duration {length:g} s leaves no window: the {disturbance} metric starts at "
                              f"{t_from:g} s ({start}); "
                              f"give more than {t_from + 0.01:g} s")
    return out


def _name(case: Case) -> str:
    return f"{case.controller} {case.disturbance} seed {case.seed}"


def _common_samples(times) -> int:
    """How many leading samples these logs share (the same times): the shortest, less a last sample the
    runner added off the grid when the monitor stopped a run."""
    n = min(len(t) for t in times)
    for k in (n, n - 1):
        if k >= 0 and all(np.allclose(t[:k], times[0][:k], rtol=0, atol=1e-9) for t in times):
            return k
    raise ExperimentError("the runs were logged at different times; they cannot be subtracted")


def _spread(values) -> float:
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def experiment(disturbance: str, preset: str = "thesis", gain: float | None = None, seeds: int = 3,
               duration: float | None = None, log_period: float | None = None, scheduler: str | None = None,
               executor=None, max_workers: int | None = None, progress: bool = True, loop_cables=None,
               reference: str = "shared", window: str = "thesis", pulse_direction: str | None = None,
               top_filter_tau: float = 0.0) -> dict:
    """Run every case through ``tensdrake.sweep.run_sweep`` and assemble Table 20 (mean and spread over the
    seeds) under the ``reference`` convention and ``window`` (module text; the other conventions under
    ``by_reference``), the IFF power flow and the mid-cable force fluctuations. Returns a dict with the
    runs kept under ``"runs"`` (arrays) for plotting and writing.

    Args:
        disturbance: ``noise``, ``pulse`` or ``scenario`` (a scenario file's own top wrench).
        preset: a preset name or a scenario file.
        gain: m/s, one IFF gain for every loop, or None (the preset's).
        seeds: noise realisations (>= 1; one for the pulse).
        duration: s of every run, or None (the preset's).
        log_period: s, or None.
        scheduler: a dask scheduler address, or None.
        executor: an executor or a dask Client, or None (see :func:`tensdrake.sweep.run_sweep`).
        max_workers: the processes of a spawned pool, or None.
        progress: a progress bar on stderr.
        loop_cables: 1-based, or None.
        reference: ``shared``, ``shared-closed`` or ``per-loop``.
        window: ``thesis`` or ``onset``.
        pulse_direction: one of ``PULSE_DIRECTIONS``, or None.
        top_filter_tau: s.

    Returns:
        The result (``valid``, ``attenuation_percent``, ``by_reference``, ``warnings``, ...).

    Raises:
        ExperimentError: a bad setting, or runs stopped before the window.
    """
    reference_runs(reference, None, None)        # a bad convention is one message before any run
    todo = cases(disturbance, preset, gain, seeds, duration, log_period, loop_cables, window, pulse_direction,
                 top_filter_tau)
    runs = run_sweep(run_case, todo, scheduler=scheduler, executor=executor, max_workers=max_workers,
                     progress=progress, desc=f"attenuation {disturbance} {preset}")
    ref_open, ref_closed = runs[0], runs[1]
    t_from = window_start(todo[2], window)
    pairs = [(runs[k], runs[k + 1]) for k in range(2, len(runs), 2)]
    per_seed, fluct, energy, inward, window_to = {r: [] for r in REFERENCES}, [], [], [], []
    for o, c in pairs:
        # a run the monitor stopped (loss of equilibrium) is shorter: each seed is measured over the
        # samples all four of its runs share
        four = (ref_open, ref_closed, o, c)
        n = _common_samples([r["t"] for r in four])
        t = o["t"][:n]
        cut = [{w: v[:n] for w, v in r["signals"].items()} for r in four]
        if n < 2 or t[-1] <= t_from:
            why = "; ".join(f"{_name(r['case'])} at {r['summary']['stopped']['time_s']:.3g} s "
                            f"({r['summary']['stopped']['cause']})" for r in four if r["summary"].get("stopped"))
            raise ExperimentError(f"the loss-of-equilibrium monitor stopped runs before the {disturbance} window "
                                  f"opens at {t_from:g} s: {why}; nothing to measure")
        window_to.append(float(t[-1]))
        for r in REFERENCES:
            per_seed[r].append(table20(cut[2], cut[3], *reference_runs(r, cut[0], cut[1]), t, t_from))
        # the mid cables' force fluctuations (Fig. 65): RMS of disturbed minus undisturbed tension
        fluct.append({"open_rms_N": np.sqrt(average_power(o["loop_tensions"][:n] - ref_open["loop_tensions"][:n],
                                                          t, t_from)).tolist(),
                      "closed_rms_N": np.sqrt(average_power(c["loop_tensions"][:n] - ref_closed["loop_tensions"][:n],
                                                            t, t_from)).tolist()})
        # the IFF power (eq. 8.6, Fig. 66; the station's iff.power, > 0 taken out of the structure)
        if c["power"] is not None:
            p = c["power"][:n].sum(axis=1)
            energy.append(float(np.trapezoid(p, t)))
            inward.append(float(np.mean(p[t >= t_from] < 0)))
    # per reference convention: an entry no seed excited is None ("not excited"), else over the seeds that
    # excited it
    by_reference = {}
    for r, tables in per_seed.items():
        excited = lambda a, w: [p[a][w] for p in tables if p[a][w] is not None]     # noqa: E731
        mean = {a: {w: float(np.mean(excited(a, w))) if excited(a, w) else None for w in SIGNALS} for a in AXES}
        spread = {a: {w: _spread(excited(a, w)) if excited(a, w) else None for w in SIGNALS} for a in AXES}
        by_reference[r] = {a: {**mean[a], "spread": spread[a]} for a in AXES}
    collapsed = {}
    for r in runs:
        stop = (r["summary"].get("stopped") or {}).get("time_s")
        left = r["summary"]["left_reference_at_s"]
        if stop is not None or left is not None:
            collapsed[_name(r["case"])] = min(x for x in (stop, left) if x is not None)
    t = ref_open["t"]
    thesis = THESIS_TABLE20[disturbance] if disturbance in THESIS_TABLE20 and _is_thesis_setup(preset, loop_cables) \
        else None
    warnings = result_warnings(by_reference[reference], energy, [c for _, c in pairs], preset,
                               None if thesis is not None else no_thesis_column(preset, loop_cables, disturbance))
    return {
        "valid": not collapsed, "warnings": warnings, "collapsed_runs": collapsed, "collapse_threshold_m": COLLAPSE_M,
        "disturbance": disturbance, "preset": preset, "seeds": len(per_seed[reference]),
        "gain_m_per_s": gain, "gains_m_per_s": ref_closed["gains"], "reference": reference, "window": window,
        "window_from_s": t_from, "pulse_direction": todo[2].pulse_direction if disturbance == "pulse" else None,
        "top_filter_tau_s": todo[2].top_filter_tau,
        "loop_cables": ref_closed["loop_cables"], "piezo_cables_moved": loop_cables is not None,
        "window_to_s": window_to, "duration_s": float(t[-1]),
        "attenuation_percent": by_reference[reference],
        "by_reference": by_reference,
        "phi_as_yaw_pitch_roll": {r: phi_as_yaw_pitch_roll(v) for r, v in by_reference.items()},
        "per_seed_percent": per_seed[reference],
        "thesis_percent": thesis,
        "mid_cable_force_fluctuation": {"cables": ref_open["loop_cables"], "per_seed": fluct},
        "iff_energy_J": energy, "iff_inward_power_fraction": inward,
        "max_tracking_error_m": {_name(r["case"]): r["summary"].get("max_tracking_error_m") for r in runs},
        "stopped": {_name(r["case"]): r["summary"].get("stopped") for r in runs if r["summary"].get("stopped")},
        "closed_loop": {"stroke_saturations": [c["summary"].get("stroke_saturations") for _, c in pairs],
                        "min_tension_N": [c["summary"].get("min_tension_N") for _, c in pairs]},
        "runs": runs,
    }


# --------------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------------

def _is_thesis_setup(preset: str, loop_cables) -> bool:
    """Table 20's numbers are of the thesis's structure with IFF on its own cables: a preset of another
    structure (physical: manipulator-prestressed) or a moved loop has no thesis column."""
    return load_scenario(preset).structure == THESIS_STRUCTURE and loop_cables is None


def no_thesis_column(preset: str, loop_cables, disturbance: str) -> str:
    """Why a result has no thesis column beside it, in words: another disturbance, another structure or a
    moved loop than Table 20's.

    Args:
        preset: a preset name or a scenario file.
        loop_cables: the moved loop cables, or None.
        disturbance: the disturbance.

    Returns:
        The reason, one clause (called for a set-up that is not Table 20's).
    """
    if disturbance not in THESIS_TABLE20:
        what = "the scenario's own disturbance" if disturbance == "scenario" else f"the disturbance '{disturbance}'"
        return f"{what} is none of Table 20's ({', '.join(THESIS_TABLE20)})"
    structure = load_scenario(preset).structure
    if structure != THESIS_STRUCTURE:
        return f"{preset} runs {structure}, and Table 20 is of {THESIS_STRUCTURE}"
    return (f"the loop is on cables {', '.join(map(str, loop_cables))}, and Table 20's is on "
            f"{', '.join(map(str, load_scenario(preset).loop.cables))}")


def result_warnings(table: dict, energy: list[float], closed: list[dict], preset: str,
                    no_thesis: str | None = None) -> list[str]:
    """What in a result contradicts what the experiment is for, one line each: a negative attenuation (the
    loop made the deviation worse), a loop that put energy in, closed-loop runs whose tension-only cables
    went slack or whose strokes saturated, and no thesis column for a set-up that is not the thesis's
    (``no_thesis``: why, :func:`no_thesis_column`).

    Args:
        table: ``{axis: {signal: %}}``.
        energy: the IFF energy per seed, J.
        closed: the closed-loop runs.
        preset: the preset.
        no_thesis: why the result has no thesis column, or None (it has one).

    Returns:
        The warnings.
    """
    out = []
    worse = [f"{a} {w} ({table[a][w]:.1f} %)" for a in AXES for w in SIGNALS
             if table[a][w] is not None and table[a][w] < 0]
    if worse:
        out.append(f"negative attenuation: the closed loop deviates more than the open loop in {', '.join(worse)}")
    injected = [f"seed {k}: {-e:.3g} J" for k, e in enumerate(energy) if e < 0]
    if injected:

        out.append(f"the IFF loops put energy into the structure ({', '.join(injected)}): not a damper in these runs "
                   f"({injection_cause(load_scenario(preset))})")
    slack = sorted({k for c in closed for k in c["summary"].get("slack_cables") or []})
    if slack:
        out.append(f"tension-only cables {', '.join(map(str, slack))} went slack in the closed-loop runs")
    saturated = [c["summary"].get("stroke_saturations") or 0 for c in closed]
    if any(saturated):
        out.append(f"the piezo strokes saturated in the closed-loop runs ({', '.join(map(str, saturated))} logged "
                   f"samples per seed)")
    quiet = [f"{a} {w}" for a in AXES for w in SIGNALS if table[a][w] is None]
    if quiet:
        out.append(f"not excited (open-loop deviation power below {NOT_EXCITED_RTOL:g} of its largest axis's, 1 % of "
                   f"its rms): "
                   f"{', '.join(quiet)}: no attenuation to report there")
    if no_thesis:
        out.append(f"no thesis column to compare with: {no_thesis}")
    return out


def plots(result: dict, out_dir) -> list[str]:
    """Figs. 63/64 (task-space deviations, open vs closed loop, first seed), Fig. 65 (mid-cable force
    deviations) and Fig. 66 (IFF power), as PNG.

    Args:
        result: :func:`experiment`'s result.
        out_dir: the folder.

    Returns:
        The files written.
    """
    import matplotlib  # noqa: PLC0415 - matplotlib is heavy: loaded when the figures are drawn
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - after the backend is chosen
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = result["runs"]
    n = _common_samples([r["t"] for r in runs[:4]])       # a stopped run is shorter: plot what all four share
    ref_o, ref_c, o, c = ({**r, "signals": {w: v[:n] for w, v in r["signals"].items()},
                           "loop_tensions": r["loop_tensions"][:n],
                           "power": None if r["power"] is None else r["power"][:n]} for r in runs[:4])
    t = ref_o["t"][:n]
    dev_o, dev_c = reference_runs(result.get("reference", "per-loop"), ref_o, ref_c)   # eq. 8.4 as in the table
    tag = f"{result['disturbance']}_{Path(str(result['preset'])).stem}"
    written = []

    def save(fig, name):
        path = out / name
        fig.savefig(path, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(str(path))

    units = {"u": ("\u0394u", "mm", 1e3), "u_dot": ("\u0394u'", "mm/s", 1e3),
             "phi": ("\u0394\u03c6", "mrad", 1e3), "phi_dot": ("\u0394\u03c6'", "mrad/s", 1e3)}
    fig, axes = plt.subplots(4, 3, figsize=(13, 11), sharex=True, layout="constrained")
    for r, w in enumerate(SIGNALS):
        name, unit, scale = units[w]
        for i, a in enumerate(AXES):
            ax = axes[r, i]
            ax.plot(t, scale * (o["signals"][w][:, i] - dev_o["signals"][w][:, i]), lw=0.7, label="open loop (CTC)")
            ax.plot(t, scale * (c["signals"][w][:, i] - dev_c["signals"][w][:, i]), lw=0.7, label="closed loop (CTC + IFF)")
            ax.axvline(result["window_from_s"], color="k", ls=":", lw=0.8)
            ax.set_ylabel(f"{name}_{a} ({unit})")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=9)   # over no curve
    fig.suptitle(f"Disturbance rejection error of the top platform (eq. 8.4; u position, \u03c6 roll-pitch-yaw, ' = "
                 f"rate), {result['disturbance']}, preset {result['preset']}, reference {result.get('reference', 'per-loop')}; dotted: "
                 f"the metric's window opens", fontsize=10)
    save(fig, f"deviation_{tag}.png")
    nl = len(ref_o["loop_cables"])
    cols = min(3, max(nl, 1))
    rows = max(1, -(-nl // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(13, 2.75 * rows), sharex=True, sharey=True, layout="constrained",
                             squeeze=False)
    for ax in axes.ravel()[nl:]:
        ax.set_visible(False)
    for k, ax in enumerate(axes.ravel()[:nl]):
        ax.plot(t, o["loop_tensions"][:, k] - ref_o["loop_tensions"][:, k], lw=0.6, label="open loop")
        ax.plot(t, c["loop_tensions"][:, k] - ref_c["loop_tensions"][:, k], lw=0.6, label="closed loop")
        ax.set_title(f"cable {ref_o['loop_cables'][k]}")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("tension deviation (N)")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=2, fontsize=9)
    fig.suptitle("Mid-cable force fluctuations: disturbed minus undisturbed tension (Fig. 65)")
    save(fig, f"cable_forces_{tag}.png")
    if c["power"] is not None:
        fig, ax = plt.subplots(figsize=(9, 3.8))
        ax.plot(t, c["power"].sum(axis=1), lw=0.6, label="sum over the IFF cables")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("F d(delta)/dt (W), > 0 dissipates")
        ax.set_title(f"IFF power flow (eq. 8.6, Fig. 66), {result['disturbance']}, preset {result['preset']}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))     # beside the axes
        save(fig, f"iff_power_{tag}.png")
    return written


def _write_into(result: dict, folder: Path, plots_too: bool) -> dict:
    """The scenario file of every run, the time series, the plots and ``attenuation.json`` into ``folder``."""
    (folder / "scenarios").mkdir(parents=True, exist_ok=True)
    names, arrays = [], {}
    for k, r in enumerate(result["runs"]):
        case = r["case"]
        name = f"{k:02d}_{case.controller.replace('+', '_')}_{case.disturbance}_seed{case.seed}"
        (folder / "scenarios" / f"{name}.yaml").write_text(r["scenario_yaml"])
        names.append(name)
        arrays[f"{name}.t"], arrays[f"{name}.t.unit"] = r["t"], np.array("s")
        for w, v in r["signals"].items():
            arrays[f"{name}.{w}"] = v
            arrays[f"{name}.{w}.names"], arrays[f"{name}.{w}.unit"] = np.array(AXES), np.array(SIGNAL_UNITS[w])
        cables = np.array([f"C{k}" for k in r["loop_cables"]])
        arrays[f"{name}.loop_tensions"] = r["loop_tensions"]
        arrays[f"{name}.loop_tensions.names"], arrays[f"{name}.loop_tensions.unit"] = cables, np.array("N")
        if r["power"] is not None:
            arrays[f"{name}.power"] = r["power"]
            arrays[f"{name}.power.names"], arrays[f"{name}.power.unit"] = cables, np.array("W")
    with open(folder / "timeseries.npz", "wb") as f:
        np.savez_compressed(f, **arrays)
    summary = {k: v for k, v in result.items() if k != "runs"}
    summary["runs"] = names
    summary["scenarios"] = [f"scenarios/{n}.yaml" for n in names]
    summary["run_summaries"] = [_jsonable(r["summary"]) for r in result["runs"]]
    summary["plots"] = [Path(p).name for p in plots(result, folder)] if plots_too else []
    write_json(folder / "attenuation.json", summary)
    return summary


def write(result: dict, out_dir, plots_too: bool = True) -> dict:
    """Write an experiment's results to ``out_dir``, complete or not at all: everything goes to a staging
    folder beside it first and is moved in only when all of it is written (``attenuation.json`` last, so a
    folder holding it is complete).

    Args:
        result: :func:`experiment`'s result.
        out_dir: the folder.
        plots_too: write the figures.

    Returns:
        The JSON-able summary (file names relative to ``out_dir``).
    """
    return write_many({Path(out_dir): result}, plots_too)[Path(out_dir)]


def write_many(results: dict, plots_too: bool = True) -> dict:
    """``{out_dir: result}`` written as by :func:`write`, all staged before any is moved into place (the
    CLI's ``--preset both``: both presets' folders or neither).

    Args:
        results: folder -> result.
        plots_too: write the figures.

    Returns:
        Folder -> summary.
    """
    staged, summaries = [], {}
    try:
        for out, result in results.items():
            out = Path(out)
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
            staged.append((tmp, out))
            summaries[out] = _write_into(result, tmp, plots_too)
        for tmp, out in staged:
            _move_in(tmp, out)
    finally:
        for tmp, _ in staged:
            shutil.rmtree(tmp, ignore_errors=True)
    return summaries


def _move_in(tmp: Path, out: Path) -> None:
    """Move a staged folder's content into ``out`` (made if missing; other files there are kept, this
    experiment's ``scenarios/`` replaced whole), ``attenuation.json`` last."""
    out.mkdir(parents=True, exist_ok=True)
    if (out / "scenarios").exists():
        shutil.rmtree(out / "scenarios")
    os.replace(tmp / "scenarios", out / "scenarios")
    for f in sorted(tmp.iterdir(), key=lambda f: f.name == "attenuation.json"):
        os.replace(f, out / f.name)


def run_attenuation(preset: str = "thesis", disturbance: str = "noise", gain: float | None = None, seeds: int = 3,
                    duration: float | None = None, out_dir=None, executor=None, scheduler: str | None = None,
                    max_workers: int | None = None, progress: bool = True, plots_too: bool = True,
                    reference: str = "shared", window: str = "thesis", pulse_direction: str | None = None) -> dict:
    """Table 20 for one preset and disturbance, as a JSON-able dict (the CLI's ``attenuation.json``);
    written to ``out_dir`` (complete or not at all) if given. ``duration`` (s) shortens every run (a quick
    look: 0.3 s of noise runs in ~20 s on two cores; the pulse needs more than its falling edge, 0.74 s);
    ``executor``/``scheduler``/``max_workers`` as in ``tensdrake.sweep.run_sweep``; ``progress``: a tqdm
    bar over the runs.

    Args:
        preset: a preset name or a scenario file.
        disturbance: ``noise``, ``pulse`` or ``scenario``.
        gain: m/s, or None (the preset's).
        seeds: noise realisations.
        duration: s, or None.
        out_dir: the folder, or None (nothing written).
        executor: an executor or a dask Client, or None.
        scheduler: a dask scheduler address, or None.
        max_workers: the processes of a spawned pool, or None.
        progress: a progress bar on stderr.
        plots_too: write the figures.
        reference: ``shared``, ``shared-closed`` or ``per-loop``.
        window: ``thesis`` or ``onset``.
        pulse_direction: one of ``PULSE_DIRECTIONS``, or None.

    Returns:
        The JSON-able result.
    """
    result = experiment(disturbance, preset, gain, seeds, duration, scheduler=scheduler, executor=executor,
                        max_workers=max_workers, progress=progress, reference=reference, window=window,
                        pulse_direction=pulse_direction)
    if out_dir is not None:
        return write(result, out_dir, plots_too)
    return _jsonable({k: v for k, v in result.items() if k != "runs"})


def _jsonable(d):
    return json.loads(json.dumps(d, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))
