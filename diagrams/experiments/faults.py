"""The fault campaign: every single-cable snap and six sensor/piezo faults, on any structure's scenario.

One station run per case, through :func:`tensdrake.sweep.run_sweep` (a process pool or a dask
cluster): ``baseline`` (no fault: the undisturbed run every verdict is judged against, always run),
``snap-<k>`` (cable k snaps, for every cable of the structure), and, when the scenario has a vibration
loop, on one loop cable (its first by default) ``sensor-stuck``, ``sensor-zero``, ``sensor-noisy``
(``NOISE_RMS_N`` rms), ``piezo-dead``, ``piezo-upper``, ``piezo-lower`` (stuck at a stroke limit). Every
fault acts from ``fault_time`` on; the run goes on until ``duration`` (default: the scenario's; the
presets': the whole motion) unless the equilibrium monitor stops it (a non-finite state, energy growth,
or, with a reference motion, the top platform far from it).

The verdicts compare each run with the undisturbed run of the same scenario, sample by sample after
the fault (:func:`judge`):

``kept_pose``     the run reached its end, and no node moved farther than ``pose_limit_m`` from where it
                  is in the undisturbed run, nor a free body turned more than ``pose_limit_deg``;
``slack_cables``  tension-only cables (the snapped one aside) that are taut in the undisturbed run and
                  slack at a sample of the final ``END_WINDOW`` of the time after the fault (``slackened_cables``: slack at any
                  sample after the fault);
``calm``          the kinetic energy over the final window is at most ``ENERGY_GROWTH`` x the larger of
                  the undisturbed run's there and ``ENERGY_FLOOR`` x the elastic energy the cables store
                  at the start (not so: a structure left swinging or vibrating, or a loop feeding energy in);
``iff_stable``    the monitor's verdict: it did not stop the run for energy growth or a non-finite state;
``kept``          all of them: the structure kept its pose, its prestress and its calm.

Each record also has the tracking error against a reference motion (largest over the run, and rms
after the fault, with its ratio to the baseline's: the effect on tracking), ``iff_energy_J`` (energy
the loops took out over the run, and its ratio to the baseline's: the effect on attenuation),
``min_tension_N``, where the run stopped, and ``no_effect``: the fault's row of the table reads as the
baseline's (the same verdicts, nodes within a thousandth of the pose limit of the undisturbed run, the
same largest tracking error to the digits shown; e.g.
a device fault on a loop that had little to do before runs that end as the motion starts), also said in
``warnings``. Records hold no timing, so the same settings give bit-identical records (tests).
"""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from tensdrake import cable_law, checks
from tensdrake.diagrams.scenario import Scenario, load_scenario, loop_law_name, scenario_model, uses_ctc
from tensdrake.diagrams.station import build_station
from tensdrake.diagrams.trajectory_loads import motion_from_config
from tensdrake.errors import ExperimentError
from tensdrake.io import atomic_write, write_json
from tensdrake.sweep import run_sweep
from tensdrake.systems.faults import CableSnap, Faults, PiezoFault, SensorFault
from tensdrake.systems.monitor import MonitorConfig

from .run import injection_cause, run

PRESETS = ("thesis-ctc", "physical")
DURATION, FAULT_TIME = None, 0.1      # duration None: the scenario's (the presets': the whole motion)
NOISE_RMS_N = 5.0           # the noisy sensor: 5 N rms (1 % of the ICP 208C02's 444.8 N range), 1 kHz
POSE_M, POSE_DEG = 0.02, 10.0
END_WINDOW = 0.2            # the final fifth of the time after the fault: where "slack" and "calm" are judged
ENERGY_GROWTH = 10.0        # x the undisturbed run's kinetic energy over the final window
MOVED_RESOLUTION = 1e-3     # x the pose limit: a smaller node displacement is shown as none (20 um by default)
ENERGY_FLOOR = 0.01         # x the cables' elastic energy at the start: vibration below it counts as calm
# the monitor stops runs that leave the reference motion or blow up; slack is judged afterwards, against
# the undisturbed run (a snapped cable is slack by design)
CAMPAIGN_MONITOR = MonitorConfig(max_pose_error_m=POSE_M, max_pose_error_deg=POSE_DEG, max_slack_m=0.0)
DEVICE_FAULTS = ("sensor-stuck", "sensor-zero", "sensor-noisy", "piezo-dead", "piezo-upper", "piezo-lower")


def _faults(case: str, cable: int | None, t: float) -> tuple[str, Faults]:
    """(label, Faults) of a case id."""
    if case == "baseline":
        return "none", Faults()
    if case.startswith("snap-"):
        k = int(case[5:])
        return f"cable {k} snaps", Faults(cable_snaps=[CableSnap(k, t)])
    device, mode = case.split("-")
    if device == "sensor":
        f = SensorFault(cable, t, mode, noise_rms_N=NOISE_RMS_N, noise_period=1e-3)
        return f"sensor {cable} {mode}", Faults(sensors=[f])
    if mode == "dead":
        return f"piezo {cable} dead", Faults(piezos=[PiezoFault(cable, t, "dead")])
    return f"piezo {cable} saturated ({mode})", Faults(piezos=[PiezoFault(cable, t, "saturated", mode)])


def case_ids(n_cables: int, loop: bool = True) -> list[str]:
    """The campaign's cases: ``baseline``, ``snap-<k>`` for every cable, then the device faults.

    Args:
        n_cables: the structure's cable count.
        loop: the scenario has a vibration loop (its sensors and piezos can fail).

    Returns:
        The case ids, in campaign order.
    """
    return ["baseline"] + [f"snap-{k}" for k in range(1, n_cables + 1)] + (list(DEVICE_FAULTS) if loop else [])


def scenario_label(preset_or_file: str) -> str:
    """How a campaign names its scenario: the preset's name, or the file's stem.

    Args:
        preset_or_file: a preset name or a scenario file.

    Returns:
        The label.
    """
    p = Path(str(preset_or_file))
    return p.stem if p.suffix.lower() in (".yaml", ".yml") else str(preset_or_file)


def tasks(preset: str, duration: float | None = DURATION, fault_time: float = FAULT_TIME, cable: int | None = None,
          only: list[str] | None = None, gain: float | None = None, pose_limit_m: float = POSE_M,
          pose_limit_deg: float = POSE_DEG) -> list[dict]:
    """One task per case (a dict of plain values: the scenario as typed YAML text, so it pickles).
    ``preset``: a preset name or a scenario file; ``cable``: the loop cable whose sensor/piezo fails
    (default: the scenario's first loop cable); ``duration`` None: the scenario's. The baseline is always
    among them (every verdict is judged against it).

    Args:
        preset: a preset name or a scenario file.
        duration: s of each run (None: the scenario's).
        fault_time: s, when every fault starts, in [0, duration).
        cable: the loop cable whose sensor/piezo fails (None: the scenario's first loop cable).
        only: case ids to run (the baseline always runs), or None for all.
        gain: m/s, one IFF gain for every loop instead of the scenario's, or None.
        pose_limit_m: m, the largest node displacement from the undisturbed run that keeps the pose.
        pose_limit_deg: deg, the largest rotation of a free body from the undisturbed run.

    Returns:
        One task per case: ``preset``, ``id``, ``fault``, ``fault_time_s``, ``loop_cable``, the limits,
        ``duration_s`` and ``scenario`` (typed YAML text).

    Raises:
        ExperimentError: a setting out of range, a cable that is no loop cable, device faults without a
            loop, or an unknown case id.
    """
    label = scenario_label(preset)
    base = load_scenario(preset)
    n_cables = len(scenario_model(base).cables)
    duration = checks.positive(base.duration if duration is None else duration, "duration (s)", ExperimentError)
    if not (math.isfinite(fault_time) and 0 <= fault_time < duration):
        raise ExperimentError(f"fault time {fault_time!r} s: must be in [0, duration = {duration:g} s)")
    if gain is not None:
        checks.positive(gain, "IFF gain (m/s)", ExperimentError, zero_ok=True)
    checks.positive(pose_limit_m, "pose limit (m)", ExperimentError)
    checks.positive(pose_limit_deg, "pose limit (deg)", ExperimentError)
    loop = loop_law_name(base.controller) is not None
    if cable is None:
        cable = int(base.loop.cables[0]) if loop and base.loop.cables else None
    elif not loop:
        raise ExperimentError(f"cable {cable}: the sensor/piezo faults need a vibration loop, and {label} runs "
                              f"controller {base.controller!r}")
    elif cable not in base.loop.cables:
        raise ExperimentError(f"cable {cable}: the sensor/piezo faults need a loop cable of {label} "
                              f"({list(base.loop.cables)})")
    monitor = replace(CAMPAIGN_MONITOR, max_pose_error_m=pose_limit_m, max_pose_error_deg=pose_limit_deg)
    base = replace(base, duration=float(duration), monitor=monitor)
    if gain is not None:
        base = replace(base, loop=replace(base.loop, gains=[float(gain)]))
    ids = case_ids(n_cables, loop)
    if only:
        bad = [c for c in only if c not in ids]
        if bad:
            devices = f", {', '.join(DEVICE_FAULTS)}" if loop else " (no vibration loop: no device faults)"
            raise ExperimentError(f"unknown case {bad[0]!r} for {label}: the cases are baseline, snap-1 .. "
                                  f"snap-{n_cables}{devices}")
        ids = [c for c in ids if c in only or c == "baseline"]
    out = []
    for case in ids:
        label_f, faults = _faults(case, cable, float(fault_time))
        s = replace(base, faults=faults, note=f"fault campaign ({label}): {label_f} at {fault_time:g} s")
        out.append({"preset": label, "id": case, "fault": label_f, "fault_time_s": float(fault_time),
                    "loop_cable": cable, "pose_limit_m": float(pose_limit_m),
                    "pose_limit_deg": float(pose_limit_deg), "duration_s": float(duration),
                    "scenario": yaml_dump_typed(s)})
    return out


def _kinetic_energy(station, q_plant_order: np.ndarray) -> np.ndarray:
    """Kinetic energy (J) of each logged plant state."""
    plant = station.plant
    ctx = plant.CreateDefaultContext()
    out = np.empty(len(q_plant_order))
    for i, x in enumerate(q_plant_order):
        plant.SetPositionsAndVelocities(ctx, x)
        out[i] = plant.EvalKineticEnergy(ctx)
    return out


def _stored_energy(station) -> float:
    """Elastic energy (J) the cables store at their tensions at the start: sum T^2 / (2 k), k the series
    stiffness of the cable (and its piezo stack)."""
    model = station.model
    k_s, _, l_a00, c_a = cable_law.cable_parameters(model)
    ctx = station.diagram.CreateDefaultContext()
    t0 = np.asarray(station.diagram.GetOutputPort("cable.tensions").Eval(ctx), float)
    k = cable_law.series_stiffness(np.asarray(station.rest_lengths, float), k_s, l_a00, c_a)
    return float(np.sum(np.maximum(t0, 0.0) ** 2 / (2.0 * k)))


def run_case(task: dict) -> dict:
    """Run one case (module level: a spawned worker or a dask task calls it) and return its record, with
    the series :func:`judge` compares under ``"_series"`` (taken off before the records are written).

    Args:
        task: one of :func:`tasks`'s.

    Returns:
        The case's record (module docstring), with ``_series``.
    """
    s = yaml_load_typed(schema=Scenario, data=task["scenario"], defaults=Scenario())
    st = build_station(s)
    r = run(st, progress=False)
    sm = r.summary
    stop = sm["stopped"]
    rms = None
    if "q_reference" in r.series and st.top_platform is not None and len(r.t):
        start = r.q_names.index(f"{st.model.joint_of(st.top_platform).name}.roll")
        dp = r.series["platform_pose"][:, 3:] - r.series["q_reference"][:, start + 3:start + 6]
        after = r.t >= task["fault_time_s"] - 1e-12
        if after.any():
            rms = float(np.sqrt(np.mean(np.sum(dp[after] ** 2, axis=1))))
    mp = st.model_plant
    kin = mp.kinematics          # a driven base's model when the base moves: its nodes move in both runs
    plant_x = [np.concatenate([mp.q_to_plant(q), mp.v_to_plant(v)]) for q, v in zip(r.series["q"], r.series["v"])]
    free = [i for i, b in enumerate(kin.body_names) if b in {p.name for p in kin.model.platforms}
            and kin.model.joint_of(b).kind != "weld"]
    rotations = np.array([kin.body_poses(q)[0][free] for q in r.series["q"]]) if free else np.zeros((len(r.t), 0, 3, 3))
    series = {"t": r.t, "nodes": np.array([kin.node_positions(q) for q in r.series["q"]]),
              "rotations": rotations, "tensions": r.series["tensions"],
              "kinetic_energy": _kinetic_energy(st, plant_x)}
    return {"preset": task["preset"], "id": task["id"], "fault": task["fault"], "fault_time_s": task["fault_time_s"],
            "structure": sm["structure"], "bilateral": sm["bilateral"], "complete": bool(sm["complete"]),
            "iff_stable": not (stop and stop["cause"] in ("energy", "non_finite")),
            "stopped": stop, "sim_time_s": sm["sim_time_s"],
            "max_tracking_error_m": sm["max_tracking_error_m"], "max_tracking_error_deg": sm["max_tracking_error_deg"],
            "rms_tracking_error_after_fault_m": rms, "iff_energy_J": sm["iff_energy_J"],
            "min_tension_N": sm["min_tension_N"], "stroke_saturations": sm["stroke_saturations"],
            "loop": bool(st.loop_cables), "stored_energy_J": _stored_energy(st), "snapped": [f.cable for f in s.faults.cable_snaps],
            "pose_limit_m": task["pose_limit_m"], "pose_limit_deg": task["pose_limit_deg"], "_series": series}


def _rotation_deg(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angles (deg) of Ra^T Rb for stacks of rotation matrices (..., 3, 3)."""
    c = (np.einsum("...ji,...ji->...", Ra, Rb) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def judge(case: dict, baseline: dict) -> dict:
    """The verdicts of ``case`` against the undisturbed run ``baseline`` (both records of :func:`run_case`,
    with their series), sample by sample after the fault; see the module docstring.

    Args:
        case: the faulty run's record.
        baseline: the undisturbed run's record.

    Returns:
        ``kept_pose``, ``calm``, ``kept``, ``slack_cables``, ``slackened_cables``, ``pose_deviation_m``,
        ``rotation_deviation_deg``, ``kinetic_energy_end_J`` and its ratio to the baseline's.
    """
    a, b = case["_series"], baseline["_series"]
    t0 = case["fault_time_s"]
    n = min(len(a["t"]), len(b["t"]))
    after = np.flatnonzero(a["t"][:n] >= t0 - 1e-12)
    out = {"pose_deviation_m": None, "rotation_deviation_deg": None, "slack_cables": [], "slackened_cables": [],
           "kinetic_energy_end_J": None, "kinetic_energy_end_vs_baseline": None}
    if not after.size:
        return out | {"kept_pose": False, "kept": False}
    d = np.linalg.norm(a["nodes"][after] - b["nodes"][after], axis=2)
    out["pose_deviation_m"] = float(d.max())
    rot = _rotation_deg(a["rotations"][after], b["rotations"][after])
    out["rotation_deviation_deg"] = float(rot.max()) if rot.size else None
    kept_pose = (case["complete"] and out["pose_deviation_m"] <= case["pose_limit_m"]
                 and (not rot.size or out["rotation_deviation_deg"] <= case["pose_limit_deg"]))
    end = after[after >= after[0] + int((1.0 - END_WINDOW) * after.size)]
    if not case["bilateral"]:
        taut_b = b["tensions"][after] > 0.0
        slack_a = a["tensions"][after] <= 0.0
        snapped = set(case["snapped"])
        new = slack_a & taut_b
        k_end = np.isin(after, end)
        out["slackened_cables"] = [k + 1 for k in range(new.shape[1]) if new[:, k].any() and k + 1 not in snapped]
        out["slack_cables"] = [k + 1 for k in range(new.shape[1]) if new[k_end, k].any() and k + 1 not in snapped]
    e_case = float(np.mean(a["kinetic_energy"][end]))
    e_base = float(np.mean(b["kinetic_energy"][end]))
    out["kinetic_energy_end_J"] = e_case
    out["kinetic_energy_end_vs_baseline"] = None if e_base == 0 else e_case / e_base
    calm = e_case <= ENERGY_GROWTH * max(e_base, ENERGY_FLOOR * baseline["stored_energy_J"])
    out.update(kept_pose=bool(kept_pose), calm=bool(calm),
               kept=bool(kept_pose and not out["slack_cables"] and calm and case["iff_stable"]))
    return out


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else float(a / b)


def _moved(r: dict) -> str:
    """The largest node displacement from the undisturbed run, mm; below a thousandth of the pose limit it
    is no displacement that matters, and shown as such."""
    x, res = r["pose_deviation_m"], MOVED_RESOLUTION * r["pose_limit_m"]
    return "-" if x is None else (f"< {res * 1e3:.3g}" if x < res else format(x * 1e3, ".3g"))


def _cells(r: dict) -> list[str]:
    """A record as the table prints it: kept, nodes moved (mm), largest tracking error (mm), loop stable, stop."""
    stop = r["stopped"]
    return [_verdict(r), _moved(r), _fmt(r["max_tracking_error_m"], 1e3),
            ("yes" if r["iff_stable"] else "no") if r["loop"] else "-",
            "-" if not stop else f"{stop['cause']} at {stop['time_s']:.3g} s"]


def motion_start(preset: str) -> float | None:
    """When the reference motion of ``preset`` starts (s; None: it has none): before it the loop has only
    the home's vibrations to act on.

    Args:
        preset: a preset name or a scenario file.

    Returns:
        The start, s, or None.
    """
    s = load_scenario(preset)
    if not uses_ctc(s.controller):
        return None
    return float(motion_from_config(scenario_model(s), s.motion, s.ctc.amplitude).trajectory.t0)


def experiment(presets=PRESETS, duration: float | None = DURATION, fault_time: float = FAULT_TIME, cable: int | None = None,
               only: list[str] | None = None, gain: float | None = None, executor=None, scheduler=None,
               max_workers=None, progress: bool = True, pose_limit_m: float = POSE_M,
               pose_limit_deg: float = POSE_DEG) -> dict:
    """The campaign over ``presets`` (preset names or scenario files): ``{"settings": ..., "faults":
    [record, ...]}`` (records in case order, scenarios one after the other), each judged against its
    scenario's undisturbed run, with its ratios to that run and ``no_effect``. ``duration`` None: each
    scenario's own.

    Args:
        presets: preset names or scenario files.
        duration: s of each run (None: each scenario's).
        fault_time: s, when every fault starts.
        cable: the loop cable whose sensor/piezo fails (None: each scenario's first).
        only: case ids to run, or None for all.
        gain: m/s, one IFF gain for every loop, or None (the scenarios').
        executor: a ``concurrent.futures.Executor`` or dask ``Client`` (see :func:`tensdrake.sweep.run_sweep`).
        scheduler: a dask scheduler address, or None.
        max_workers: the processes of a spawned pool (None: the CPU count).
        progress: show a progress bar on stderr.
        pose_limit_m: m, the pose limit (see :func:`tasks`).
        pose_limit_deg: deg, the rotation limit.

    Returns:
        ``settings``, ``faults`` (the records), ``warnings`` and ``scenarios`` (each baseline's typed YAML).

    Raises:
        ExperimentError: a bad setting, or two scenarios with the same name.
    """
    all_tasks = [t for p in presets for t in tasks(p, duration, fault_time, cable, only, gain, pose_limit_m,
                                                   pose_limit_deg)]
    labels = list(dict.fromkeys(t["preset"] for t in all_tasks))
    if len(labels) < len(presets):
        raise ExperimentError(f"two scenarios share the name {labels!r}: rename a file")
    records = run_sweep(run_case, all_tasks, executor=executor, scheduler=scheduler, max_workers=max_workers,
                        progress=progress, desc="fault campaign")
    base = {r["preset"]: r for r in records if r["id"] == "baseline"}
    for r in records:
        b = base[r["preset"]]
        r.update(judge(r, b))
        r["rms_tracking_vs_baseline"] = _ratio(r["rms_tracking_error_after_fault_m"],
                                               b["rms_tracking_error_after_fault_m"])
        r["iff_energy_vs_baseline"] = _ratio(r["iff_energy_J"], b["iff_energy_J"])
    for r in records:
        del r["_series"]
        # a fault whose row reads as the baseline's: the same verdicts and figures to the digits shown
        r["no_effect"] = None if r["id"] == "baseline" else _cells(r) == _cells(base[r["preset"]])
    durations = {p: next(t["duration_s"] for t in all_tasks if t["preset"] == p) for p in labels}
    starts = {label: motion_start(p) for label, p in zip(labels, presets)}
    settings = {"presets": labels, "duration_s": durations, "fault_time_s": float(fault_time),
                "motion_start_s": starts,
                "loop_cable": {t["preset"]: t["loop_cable"] for t in all_tasks}, "gain": gain,
                "only": list(only) if only else None, "noise_rms_N": NOISE_RMS_N, "pose_limit_m": pose_limit_m,
                "pose_limit_deg": pose_limit_deg, "end_window": END_WINDOW, "energy_growth": ENERGY_GROWTH,
                "energy_floor": ENERGY_FLOOR,
                "judged_against": "the undisturbed run of the same scenario (case baseline), sample by sample after "
                                  "the fault",
                "kept_pose": f"the run reached its end, no node farther than {pose_limit_m:g} m from the undisturbed "
                             f"run's and no free body turned more than {pose_limit_deg:g} deg from it",
                "slack_cables": f"tension-only cables (the snapped one aside) taut in the undisturbed run and slack in "
                                f"the final {END_WINDOW:.0%} of the time after the fault",
                "calm": f"the kinetic energy over the final window is at most {ENERGY_GROWTH:g} x the undisturbed "
                        f"run's there or {ENERGY_FLOOR:g} x the cables' elastic energy at the start",
                "iff_stable": "the monitor's verdict: no energy growth (10 x the reference peak, 1 J floor), no "
                              "non-finite state (not a linearisation)",
                "kept": "kept pose, no cable left slack, calm, and stable"}

    files = dict(zip(labels, presets))
    warnings = []
    for p in labels:
        b = base.get(p)
        if b is not None and b.get("iff_energy_J") is not None and b["iff_energy_J"] < 0:
            against = ("an unstable loop (the monitor stopped it)" if not b.get("iff_stable", True) else
                       f"a loop that is no damper in this run ({injection_cause(load_scenario(files[p]))})")
            warnings.append(f"{p}: the baseline's vibration loop put {-b['iff_energy_J']:.3g} J into the structure: "
                            f"every fault is judged against {against}")
        idle = [r["fault"] for r in records if r["preset"] == p and r["no_effect"]]
        if idle:
            end, start = durations[p], starts[p]
            why = (f": the runs end at {end:g} s, before the motion starts at {start:g} s, so the loop had little "
                   f"to act on; give a longer duration" if start is not None and end <= start else
                   ": the structure stayed as close to its undisturbed run as without the fault")
            warnings.append(f"{p}: {', '.join(idle)} had no effect on the verdicts, the nodes' displacement or the "
                            f"largest tracking error (their rows read as the baseline's){why}")
    scenarios = {}
    for t in all_tasks:             # per scenario, its baseline's
        scenarios.setdefault(t["preset"], t["scenario"])
    return {"settings": settings, "faults": records, "warnings": warnings, "scenarios": scenarios}


def _fmt(x, scale=1.0, spec=".3g"):
    return "-" if x is None else format(x * scale, spec)


def _verdict(r: dict) -> str:
    if r["kept"]:
        return "yes"
    why = []
    if not r["kept_pose"]:
        why.append("pose" if r["complete"] else "stopped")
    if r["slack_cables"]:
        why.append(f"{len(r['slack_cables'])} slack")
    if not r["calm"]:
        why.append("moving" if r["iff_stable"] else "energy")
    return "no (" + ", ".join(why) + ")"


def table(records: list[dict]) -> str:
    """Markdown: one row per fault, the scenarios side by side.

    Args:
        records: the campaign's records (judged).

    Returns:
        The table's Markdown text.
    """
    presets = list(dict.fromkeys(r["preset"] for r in records))
    by = {(r["preset"], r["id"]): r for r in records}
    ids = list(dict.fromkeys(r["id"] for r in records))
    head = "| fault | " + " | ".join(f"{p}: kept | {p}: moved (mm) | {p}: max error (mm) | {p}: loop stable | "
                                       f"{p}: stopped" for p in presets) + " |"
    lines = [head, "|" + "---|" * (1 + 5 * len(presets))]
    for i in ids:
        row = [next(r["fault"] for r in records if r["id"] == i)]
        for p in presets:
            r = by.get((p, i))
            if r is None:
                row += ["-"] * 5
                continue
            cells = _cells(r)
            if r.get("no_effect"):
                cells[0] += " (no effect)"
            row += cells
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def write(result: dict, out_dir) -> dict:
    """faults.md (the table), one scenario file per scenario (its baseline's; each case adds its fault to
    it), then faults.json last, each atomically: a folder with faults.json is complete.

    Args:
        result: :func:`experiment`'s result.
        out_dir: the folder (created if missing).

    Returns:
        The data written to faults.json, with ``files``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"table": str(out / "faults.md")}
    with atomic_write(out / "faults.md") as f:
        f.write(table(result["faults"]))
    for preset, text in result["scenarios"].items():
        path = out / f"scenario_{preset}.yaml"
        with atomic_write(path) as f:
            f.write(text)
        files[f"scenario_{preset}"] = str(path)
    data = {k: v for k, v in result.items() if k != "scenarios"}
    data["files"] = files
    write_json(out / "faults.json", data)
    files["summary"] = str(out / "faults.json")
    return data
