"""The fault campaign: every single-cable snap and the six sensor/piezo faults, per preset.

One station run per case, through :func:`tensdrake.sweep.run_sweep` (a process pool or a dask
cluster): ``baseline`` (no fault), ``snap-<k>`` (cable k snaps, for every cable of the preset's
structure), and on one loop cable (7 by default) ``sensor-stuck``, ``sensor-zero``, ``sensor-noisy``
(``NOISE_RMS_N`` rms), ``piezo-dead``, ``piezo-upper``, ``piezo-lower`` (stuck at a stroke limit). Every
fault acts from ``fault_time`` on; the run goes on until ``duration`` (default: the preset's, the whole
motion) unless the equilibrium monitor stops it.

The campaign's monitor (:data:`CAMPAIGN_MONITOR`) defines the verdicts:

``kept_pose``     the run reached its end: the top platform stayed within ``POSE_M`` and ``POSE_DEG`` of
                  the reference and nothing else stopped it (slack is not a stop here: a snapped or
                  unloaded tension-only cable is a consequence, reported as ``min_tension_N``);
``iff_stable``    the monitor's verdict, not a linearisation: no energy growth beyond 10 x the
                  reference motion's peak kinetic energy (1 J floor) and no non-finite state. A run
                  that lost its pose without energy growth fell to another configuration: it is
                  ``kept_pose: false, iff_stable: true``.

Each record also has the tracking error (largest over the run, and rms after the fault, with its ratio
to the baseline's: the effect on tracking), ``iff_energy_J`` (energy the loops took out over the run,
and its ratio to the baseline's: the effect on attenuation), ``min_tension_N`` and where the run
stopped, and ``no_effect``: the fault's row of the table reads as the baseline's (the same verdicts and
largest tracking error to the digits shown; e.g. a device fault on a loop that had little to do before
runs that end as the motion starts), also said in ``warnings``. Records hold no timing, so the same
settings give bit-identical records (tests).
"""

import math
from dataclasses import replace

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from tensdrake import checks
from tensdrake.errors import ExperimentError

from tensdrake.systems.faults import CableSnap, Faults, PiezoFault, SensorFault

from .monitor import MonitorConfig

PRESETS = ("thesis", "physical")
DURATION, FAULT_TIME, LOOP_CABLE = None, 0.1, 7       # duration None: the preset's (the whole motion)
NOISE_RMS_N = 5.0           # the noisy sensor: 5 N rms (1 % of the ICP 208C02's 444.8 N range), 1 kHz
POSE_M, POSE_DEG = 0.02, 10.0
CAMPAIGN_MONITOR = MonitorConfig(max_pose_error_m=POSE_M, max_pose_error_deg=POSE_DEG, max_slack_m=0.0)
DEVICE_FAULTS = ("sensor-stuck", "sensor-zero", "sensor-noisy", "piezo-dead", "piezo-upper", "piezo-lower")


def _faults(case: str, cable: int, t: float) -> tuple[str, Faults]:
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


def case_ids(n_cables: int) -> list[str]:
    return ["baseline"] + [f"snap-{k}" for k in range(1, n_cables + 1)] + list(DEVICE_FAULTS)


def tasks(preset: str, duration: float | None = DURATION, fault_time: float = FAULT_TIME, cable: int = LOOP_CABLE,
          only: list[str] | None = None, gain: float | None = None) -> list[dict]:
    """One task per case (a dict of plain values: the scenario as typed YAML text, so it pickles);
    ``duration`` None: the preset's."""
    from tensdrake.diagrams.scenario import load_scenario
    from tensdrake import catalog
    base = load_scenario(preset)
    duration = checks.positive(base.duration if duration is None else duration, "duration (s)", ExperimentError)
    if not (math.isfinite(fault_time) and 0 <= fault_time < duration):
        raise ExperimentError(f"fault time {fault_time!r} s: must be in [0, duration = {duration:g} s)")
    if gain is not None:
        checks.positive(gain, "IFF gain (m/s)", ExperimentError, zero_ok=True)
    if cable not in base.loop.cables:
        raise ExperimentError(f"cable {cable}: the sensor/piezo faults need a loop cable of the {preset} preset "
                              f"({base.loop.cables})")
    base = replace(base, duration=float(duration), monitor=replace(CAMPAIGN_MONITOR))
    if gain is not None:
        base = replace(base, loop=replace(base.loop, gains=[float(gain)]))
    ids = case_ids(len(catalog.load(base.structure).cables))
    if only:
        bad = [c for c in only if c not in ids]
        if bad:
            raise ExperimentError(f"unknown case {bad[0]!r} for {preset}: the cases are baseline, snap-1 .. "
                                  f"snap-{len(ids) - 1 - len(DEVICE_FAULTS)}, {', '.join(DEVICE_FAULTS)}")
        ids = [c for c in ids if c in only]
    out = []
    for case in ids:
        label, faults = _faults(case, cable, float(fault_time))
        s = replace(base, faults=faults, note=f"fault campaign ({preset}): {label} at {fault_time:g} s")
        out.append({"preset": preset, "id": case, "fault": label, "fault_time_s": float(fault_time),
                    "duration_s": float(duration), "scenario": yaml_dump_typed(s)})
    return out


def run_case(task: dict) -> dict:
    """Run one case (module level: a spawned worker or a dask task calls it) and return its record."""
    from tensdrake.diagrams.scenario import Scenario
    from tensdrake.diagrams.station import build_station

    from .run import run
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
    return {"preset": task["preset"], "id": task["id"], "fault": task["fault"], "fault_time_s": task["fault_time_s"],
            "structure": sm["structure"], "bilateral": sm["bilateral"],
            "kept_pose": bool(sm["complete"]),
            "iff_stable": not (stop and stop["cause"] in ("energy", "non_finite")),
            "stopped": stop, "sim_time_s": sm["sim_time_s"],
            "max_tracking_error_m": sm["max_tracking_error_m"], "max_tracking_error_deg": sm["max_tracking_error_deg"],
            "rms_tracking_error_after_fault_m": rms, "iff_energy_J": sm["iff_energy_J"],
            "min_tension_N": sm["min_tension_N"], "stroke_saturations": sm["stroke_saturations"]}


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else float(a / b)


def _cells(r: dict) -> list[str]:
    """A record as the table prints it: kept pose, largest tracking error (mm, 3 digits), IFF stable, stop."""
    stop = r["stopped"]
    return ["yes" if r["kept_pose"] else "no", _fmt(r["max_tracking_error_m"], 1e3), "yes" if r["iff_stable"] else "no",
            "-" if not stop else f"{stop['cause']} at {stop['time_s']:.3g} s"]


def motion_start(preset: str) -> float:
    """When the reference motion of ``preset``'s structure starts (s): before it the loop has only the
    home's vibrations to act on."""
    from tensdrake import catalog
    from tensdrake.diagrams.scenario import load_scenario
    from tensdrake.diagrams.trajectory_loads import reference_motion
    return float(reference_motion(catalog.load(load_scenario(preset).structure)).trajectory.t0)


def experiment(presets=PRESETS, duration: float | None = DURATION, fault_time: float = FAULT_TIME, cable: int = LOOP_CABLE,
               only: list[str] | None = None, gain: float | None = None, executor=None, scheduler=None,
               max_workers=None, progress: bool = True) -> dict:
    """The campaign over ``presets``: ``{"settings": ..., "faults": [record, ...]}`` (records in case
    order, presets one after the other), each with its ratios to its preset's baseline when it ran and
    ``no_effect`` (None without a baseline). ``duration`` None: each preset's own."""
    from tensdrake.sweep import run_sweep
    all_tasks = [t for p in presets for t in tasks(p, duration, fault_time, cable, only, gain)]
    records = run_sweep(run_case, all_tasks, executor=executor, scheduler=scheduler, max_workers=max_workers,
                        progress=progress, desc="fault campaign")
    base = {r["preset"]: r for r in records if r["id"] == "baseline"}
    for r in records:
        b = base.get(r["preset"])
        r["rms_tracking_vs_baseline"] = _ratio(r["rms_tracking_error_after_fault_m"],
                                               b and b["rms_tracking_error_after_fault_m"])
        r["iff_energy_vs_baseline"] = _ratio(r["iff_energy_J"], b and b["iff_energy_J"])
        # a fault whose row reads as the baseline's: the same verdicts and largest error to the digits shown
        r["no_effect"] = None if b is None or r is b else _cells(r) == _cells(b)
    durations = {p: next(t["duration_s"] for t in all_tasks if t["preset"] == p) for p in presets}
    settings = {"presets": list(presets), "duration_s": durations, "fault_time_s": float(fault_time),
                "motion_start_s": {p: motion_start(p) for p in presets},
                "loop_cable": int(cable), "gain": gain, "only": list(only) if only else None,
                "noise_rms_N": NOISE_RMS_N, "pose_limit_m": POSE_M, "pose_limit_deg": POSE_DEG,
                "kept_pose": "the run reached its end: the monitor saw no pose loss, energy growth or non-finite state",
                "iff_stable": "the monitor's verdict: no energy growth (10 x the reference peak, 1 J floor), no "
                              "non-finite state (not a linearisation)"}
    warnings = []
    for p in presets:
        idle = [r["fault"] for r in records if r["preset"] == p and r["no_effect"]]
        if idle:
            end, start = durations[p], settings["motion_start_s"][p]
            why = (f": the runs end at {end:g} s, before the motion starts at {start:g} s, so the loop had little "
                   f"to act on; give a longer duration" if end <= start else
                   f": the run stayed as close to the reference as without the fault")
            warnings.append(f"{p}: {', '.join(idle)} had no effect on the verdicts or the largest tracking error "
                            f"(their rows read as the baseline's){why}")
    scenarios = {}
    for t in all_tasks:             # per preset, its first case's (the baseline's when it ran)
        scenarios.setdefault(t["preset"], t["scenario"])
    return {"settings": settings, "faults": records, "warnings": warnings, "scenarios": scenarios}


def _fmt(x, scale=1.0, spec=".3g"):
    return "-" if x is None else format(x * scale, spec)


def table(records: list[dict]) -> str:
    """Markdown: one row per fault, the presets side by side."""
    presets = list(dict.fromkeys(r["preset"] for r in records))
    by = {(r["preset"], r["id"]): r for r in records}
    ids = list(dict.fromkeys(r["id"] for r in records))
    head = "| fault | " + " | ".join(f"{p}: kept pose | {p}: max error (mm) | {p}: IFF stable | {p}: stopped"
                                       for p in presets) + " |"
    lines = [head, "|" + "---|" * (1 + 4 * len(presets))]
    for i in ids:
        row = [next(r["fault"] for r in records if r["id"] == i)]
        for p in presets:
            r = by.get((p, i))
            if r is None:
                row += ["-"] * 4
                continue
            cells = _cells(r)
            if r.get("no_effect"):
                cells[0] += " (no effect)"
            row += cells
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def write(result: dict, out_dir) -> dict:
    """faults.md (the table), one scenario file per preset (its first case's: the baseline, when it ran;
    each case adds its fault to it), then
    faults.json last, each atomically: a folder with faults.json is complete."""
    from pathlib import Path

    from tensdrake.io import atomic_write, write_json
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
