"""tensdrake against its MuJoCo peer, in one invocation: wall time per simulated second and the ratio.

    .venv/bin/python benchmarks/bench_peer.py [--repeat 3] [--duration 1.5] [--peer-dir DIR] [--json FILE]

The peer (the same chapter-8 manipulator in MuJoCo: ``shared/peers/mujoco`` beside the repository, or
``--peer-dir``, or $TENSDRAKE_MUJOCO_PEER; needs ``pip install -e .[bench]``) runs Euler at dt = 1e-4 s,
undisturbed (mj_step loop in C) and with the ch. 8.3 white-noise wrench (Python loop). Its runs and
tensdrake's alternate, ``--repeat`` times each, and every figure is the fastest run, so the ratios
come from the same minutes of a shared machine. CPU time per simulated second is printed too: on a
loaded machine it moves less than wall time.

Rows (1.5 s from home unless said):

* passive manipulator, discrete plant at its stable step (the default of ``tensdrake simulate``) and
  the continuous plant with fixed-step semi-explicit Euler at the same step;
* the CTC-in-feedback scenario (preset ``thesis-ctc``, ``thesis`` before it had that name: CTC in
  feedback on 12 cables at 1 kHz + IFF + 5 Hz force high-pass, with the piezo stroke saturation and the
  thesis's noise on top and base);
* the author's replay scenario (preset ``thesis`` where it replays: the CTC's rest-length history
  applied open loop on all 18 cables, IFF on cables 7-12, no stroke limit, the same noise);
* the generated tower-6 (96 cables), passive, discrete at its stable step;
* per-block cost per step: the passive manipulator (plant, Drake's sampled output ports, cables,
  loggers) and the CTC-in-feedback scenario (passive station, CTC, IFF loop, disturbances), with the
  Python callbacks Drake makes per plant step (counted by a profiler hook in an untimed run);
* peak memory (max RSS) of 10 s runs with the 1 ms logs, passive and CTC-in-feedback, each in a subprocess;
* accuracy: the top platform's pose error against a 1e-5 s discrete reference, for the default step and
  for the error-controlled integrator at the thesis's settings (RK3, relative tolerance 1e-3, max step
  1 ms): the passive run 1 mrad off home, and the CTC-in-feedback scenario without noise (CTC + IFF
  along the trajectory; the station plays disturbances on a discrete plant's step grid only).

The four targets are printed last, judged on CPU ratios to the peer's passive run of the same invocation:
CTC-in-feedback <= 10x, the replay <= 7x, passive <= 4.5x, the 10 s CTC-in-feedback run's peak memory
<= 250 MB.

Output ports: Drake's discrete plant samples every output port at every step by default (an unrestricted
update); the station's plant has live output ports (``use_sampled_output_ports: false``, a discrete
update in the same phase as the station's sampled filters), so the cable system is evaluated once per
step instead of twice (the filters read the tensions at the step's start, as the plant's forces: one
step more delay in the loop).
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import json
import os
import resource
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from pydrake.systems.analysis import Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, SystemBase
from pydrake.systems.primitives import LogVectorOutput

from tensdrake import catalog
from tensdrake.diagrams import scenario as scenario_module, station
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.experiments import run as runner
from tensdrake.diagrams.plant import add_cables, build_plant
from tensdrake.diagrams.scenario import preset_names
from tensdrake.diagrams.simulation import simulate, stable_time_step
from tensdrake.kinematics import Kinematics

REPO = Path(__file__).resolve().parents[1]
PEER_DT = 1e-4


# --------------------------------------------------------------------------------------------------
# The peer
# --------------------------------------------------------------------------------------------------

def find_peer(explicit: str | None) -> Path | None:
    """The peer's folder: --peer-dir, $TENSDRAKE_MUJOCO_PEER, or shared/peers/mujoco beside the repository
    (or beside one of its parents: a worktree sits deeper)."""
    for candidate in (explicit, os.environ.get("TENSDRAKE_MUJOCO_PEER")):
        if candidate:
            return Path(candidate)
    for parent in REPO.parents:
        p = parent / "shared" / "peers" / "mujoco"
        if (p / "peer.py").exists():
            return p
    return None


def load_peer(folder: Path | None):
    """(module, None) or (None, why not)."""
    if folder is None:
        return None, "peer folder not found (give --peer-dir)"
    if not (folder / "peer.py").exists():
        return None, f"no peer.py in {folder}"
    try:
        import mujoco  # noqa: F401, PLC0415 - optional (the bench extra): only to run the peer
    except ImportError:
        return None, "mujoco is not installed (pip install -e .[bench])"
    spec = importlib.util.spec_from_file_location("mujoco_peer", folder / "peer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module, None


def peer_run(peer, disturbed: bool, duration: float) -> tuple[float, float]:
    """(wall s, cpu s) of one peer run from home."""
    cpu0 = time.process_time()
    out = peer.simulate("euler", PEER_DT, duration, disturbed, "python" if disturbed else "nstep", record=False)
    return out["wall_s"], time.process_time() - cpu0


# --------------------------------------------------------------------------------------------------
# tensdrake runs
# --------------------------------------------------------------------------------------------------

class Passive:
    """The passive manipulator (or any catalog structure) from home, 1 mrad off, with simulate()'s logs."""

    def __init__(self, name: str, continuous: bool = False):
        self.model = catalog.load(name)
        self.op = home_rest_lengths(self.model)
        self.dt = stable_time_step(self.model, self.op.rest_lengths, self.op.bilateral)
        self.q0 = Kinematics(self.model).q0 + 1e-3 * np.random.default_rng(0).standard_normal(self.model.dof)
        self.kw = (dict(time_step=0.0, integrator="semi_explicit_euler", max_step=self.dt) if continuous
                   else dict(time_step=self.dt))

    def __call__(self, duration: float, **override):
        kw = {**self.kw, **override}
        return simulate(self.model, duration, rest_lengths=self.op.rest_lengths, bilateral=self.op.bilateral,
                        initial_q=self.q0, progress=False, **kw)

    def timed(self, duration: float) -> tuple[float, float]:
        res = self(duration)
        return res.wall_s, res.cpu_s


class CallbackCounter:
    """Counts the Python methods of Drake systems that Drake calls back during ``Simulator.AdvanceTo``
    (by file:function): a call whose caller is a frame that calls AdvanceTo, made on a System. Slows
    Python down: count in a run that is not timed."""

    def __init__(self):
        self.counts, self._system = {}, SystemBase

    def _profile(self, frame, event, arg):
        if event != "call" or frame.f_back is None or "AdvanceTo" not in frame.f_back.f_code.co_names:
            return
        if isinstance(frame.f_locals.get("self"), self._system):
            key = f"{Path(frame.f_code.co_filename).name}:{frame.f_code.co_qualname.replace('.<locals>', '')}"
            self.counts[key] = self.counts.get(key, 0) + 1

    def __enter__(self):
        sys.setprofile(self._profile)
        return self

    def __exit__(self, *exc):
        sys.setprofile(None)


def _station():
    """(the station's functions, the runner module)."""
    api = SimpleNamespace(build_station=station.build_station, load_scenario=scenario_module.load_scenario,
                          with_disturbance=scenario_module.with_disturbance)
    return api, runner


SCENARIO_ROW = "CTC-in-feedback scenario (CTC + IFF + filters + saturation + noise)"
REPLAY_ROW = "author's replay scenario (replayed rest lengths + IFF + noise)"
IFF_GAIN: float | None = None  # --gain: the IFF gain of the scenarios (None: the preset's)
MEMORY_TARGET_MB = 250.0
STOPPED: dict = {}  # (scenario, plant settings) of a run the monitor stopped -> simulated seconds run


def _preset(name: str):
    station, _ = _station()
    return station.load_scenario(name) if name in preset_names() else None


def _with_plant(s, plant: dict):
    if IFF_GAIN is not None:
        s = replace(s, loop=replace(s.loop, gains=[IFF_GAIN]))
    if plant:
        config = copy.copy(s.plant)  # Drake's MultibodyPlantConfig
        for key, value in plant.items():
            setattr(config, key, value)
        s = replace(s, plant=config)
    return s


def feedback_scenario(duration: float, disturbance: str = "noise", **plant):
    """The CTC-in-feedback scenario: preset ``thesis-ctc`` (``thesis`` while that preset had the feedback
    set-up: CTC on 12 cables at 1 kHz, IFF on cables 7-12 behind the 5 Hz force high-pass, the piezo
    stroke saturation at +-60 um) with the thesis's noise (Table 19) on the top wrench and the base; IFF
    gain ``IFF_GAIN`` or the preset's. ``plant``: MultibodyPlantConfig fields to change (time_step)."""
    station, _ = _station()
    s = _preset("thesis-ctc") or station.load_scenario("thesis")
    s = replace(s, duration=duration, piezo=replace(s.piezo, half_range=60e-6))
    return station.with_disturbance(_with_plant(s, plant), disturbance)


def replay_scenario(duration: float, disturbance: str = "noise", **plant):
    """The author's replay scenario: preset ``thesis`` when it replays (the CTC's rest-length history
    along the reference applied open loop on all 18 cables, IFF on cables 7-12, no stroke limit), else the
    same built from the feedback preset; with the thesis's noise."""
    station, _ = _station()
    s = station.load_scenario("thesis")
    if not s.ctc.replay:
        n = 18
        s = replace(s, ctc=replace(s.ctc, replay=True, cables=list(range(1, n + 1)), drive_loop_cables=True),
                    piezo=replace(s.piezo, half_range=0.0))
    s = replace(s, duration=duration)
    return station.with_disturbance(_with_plant(s, plant), disturbance)


def station_runner(make=None, **plant):
    """A scenario's timed run (wall s, cpu s) (``make``: feedback_scenario or replay_scenario), or None
    without tensdrake.diagrams.station."""
    if _station() is None:
        return None
    station, runner = _station()
    make = make or feedback_scenario

    def timed(duration: float) -> tuple[float, float]:
        """(wall, cpu) scaled to ``duration`` simulated seconds: the loss-of-equilibrium monitor stops a
        run that leaves the trajectory (the time then is per simulated second of what ran)."""
        summary = runner.run(station.build_station(make(duration, **plant)), progress=False).summary
        scale = duration / summary["sim_time_s"]
        if not summary.get("complete", True):
            STOPPED[(make.__name__, *sorted(plant.items()))] = summary["sim_time_s"]
        return summary["wall_s"] * scale, summary["cpu_s"] * scale
    return timed


def scenario_blocks(duration: float, repeat: int, **plant) -> dict:
    """us per step of the thesis scenario block by block (each increment the difference of two station
    variants run in turn, the fastest of ``repeat``), and the Python callbacks per step of each.
    ``plant``: MultibodyPlantConfig fields to change."""
    station, runner = _station()
    full = feedback_scenario(duration, **plant)
    quiet = station.with_disturbance(full, "none")
    variants = {"passive (plant + cables, through the station)": replace(quiet, controller="none"),
                "CTC (12 cables, 1 kHz)": replace(quiet, controller="ctc"),
                "IFF loop (sensor + high-pass, law, piezo saturation)": quiet,
                "noise on top and base (driven base)": full}
    best, callbacks = {}, {}
    for rep in range(repeat + 1):  # the first round warms up
        for label, scenario in variants.items():
            s = runner.run(station.build_station(scenario), progress=False).summary
            steps = round(s["sim_time_s"] / scenario.plant.time_step)  # plant steps
            per = (s["wall_s"] / steps * 1e6, s["cpu_s"] / steps * 1e6)
            old = best.get(label, (np.inf, np.inf))
            best[label] = (min(old[0], per[0]), min(old[1], per[1]))
    for label, scenario in variants.items():
        short = replace(scenario, duration=min(duration, 0.05))
        with CallbackCounter() as counter:
            res = runner.run(station.build_station(short), progress=False)
        steps = round(res.summary["sim_time_s"] / short.plant.time_step)
        callbacks[label] = {k: v / steps for k, v in counter.counts.items()}
    labels, out = list(variants), {}
    for k, label in enumerate(labels):
        prev = best[labels[k - 1]] if k else (0.0, 0.0)
        out[label] = {"wall_us": best[label][0] - prev[0], "cpu_us": best[label][1] - prev[1],
                      "python_callbacks_per_step": callbacks[label]}
    out["total"] = {"wall_us": best[labels[-1]][0], "cpu_us": best[labels[-1]][1]}
    return out


def scenario_accuracy(duration: float) -> dict:
    """The top platform's pose error over the thesis scenario against a 1e-5 s discrete reference: the
    default step (1e-4 s) and the error-controlled RK3 of a continuous plant (rtol 1e-3, max step 1 ms).
    Without the noise (the station plays disturbances on a discrete plant's step grid): the platform
    follows the thesis trajectory under CTC + IFF."""
    station, runner = _station()

    def pose(scenario):
        res = runner.run(station.build_station(scenario), progress=False)
        return res.t, res.series["platform_pose"], res.summary

    t_ref, ref, _ = pose(feedback_scenario(duration, "none", time_step=1e-5))
    cases = {"discrete, default step 1e-4 s": feedback_scenario(duration, "none"),
             "continuous RK3, rtol 1e-3, max step 1 ms": replace(
                 feedback_scenario(duration, "none", time_step=0.0),
                 simulator=SimulatorConfig(integration_scheme="runge_kutta3", accuracy=1e-3, max_step_size=1e-3,
                                           use_error_control=True))}
    out = {}
    for label, scenario in cases.items():
        t, x, summary = pose(scenario)
        n = min(len(t), len(t_ref))
        err = x[:n] - ref[:n]  # [roll pitch yaw x y z]
        out[label] = {"position_error_max_m": float(np.max(np.linalg.norm(err[:, 3:], axis=1))),
                      "angle_error_max_rad": float(np.max(np.linalg.norm(err[:, :3], axis=1))),
                      "motion_max_m": float(np.max(np.linalg.norm(ref[:n, 3:] - ref[0, 3:], axis=1))),
                      "angle_motion_max_rad": float(np.max(np.linalg.norm(ref[:n, :3] - ref[0, :3], axis=1))),
                      "wall_s": summary["wall_s"], "steps": summary["steps"]}
    return out


def block_costs(duration: float, repeat: int) -> dict:
    """us per step (wall, cpu) of the passive manipulator's discrete plant, block by block: the plant with
    live output ports (what simulate builds), what Drake's default sampled ports would add, the cable
    system, and simulate()'s three loggers at 1 ms. Each increment is the difference of two variants run
    in turn, the fastest of ``repeat`` kept."""
    p = Passive("manipulator")
    variants = {"sampled": (True, False, False), "plant": (False, False, False), "cables": (False, True, False),
                "loggers": (False, True, True)}
    best = {}
    for _ in range(repeat + 1):  # the first round warms up
        for label, (sampled, cables, logs) in variants.items():
            b = DiagramBuilder()
            mp = build_plant(b, p.model, p.dt, visuals=False, sampled_output_ports=sampled)
            if cables:
                c = add_cables(b, mp, bilateral=p.op.bilateral, rest_lengths=p.op.rest_lengths)
            if logs:
                LogVectorOutput(mp.plant.get_state_output_port(), b, 1e-3)
                for port in ("tensions", "lengths"):
                    LogVectorOutput(c.GetOutputPort(port), b, 1e-3)
            sim = Simulator(b.Build())
            mp.set_positions(mp.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), p.q0)
            sim.Initialize()
            w0, c0 = time.perf_counter(), time.process_time()
            sim.AdvanceTo(duration)
            steps = sim.get_num_discrete_updates() + sim.get_num_unrestricted_updates()
            wall, cpu = (time.perf_counter() - w0) / steps * 1e6, (time.process_time() - c0) / steps * 1e6
            old = best.get(label, (np.inf, np.inf))
            best[label] = (min(old[0], wall), min(old[1], cpu))
    diff = lambda a, b: {"wall_us": best[a][0] - (best[b][0] if b else 0.0),  # noqa: E731
                         "cpu_us": best[a][1] - (best[b][1] if b else 0.0)}
    return {"MultibodyPlant step (SAP, no contact, live output ports)": diff("plant", None),
            "(Drake's default sampled output ports would add)": diff("sampled", "plant"),
            "cable system (18 cables)": diff("cables", "plant"),
            "three loggers at 1 ms": diff("loggers", "cables"),
            "total": diff("loggers", None)}


_MEMORY_RUNS = {
    "passive": "from bench_peer import Passive; Passive('manipulator')({duration!r})",
    "scenario": ("import bench_peer; bench_peer.IFF_GAIN = {gain!r}; from bench_peer import feedback_scenario; "
                 "from tensdrake.diagrams.station import build_station; "
                 "from tensdrake.diagrams.experiments.run import run; "
                 "run(build_station(feedback_scenario({duration!r})), progress=False)"),
}


def _peak_rss_kb() -> int:
    """This process's peak resident set (kB): VmHWM of /proc/self/status where there is one (Linux's
    ru_maxrss of a child also counts its parent's pages from before the exec, ~1 GB here), else ru_maxrss."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def peak_memory_mb(what: str, duration: float) -> float:
    """Peak RSS (MB) of a fresh process running ``what`` (passive manipulator or thesis scenario, 1 ms logs)."""
    code = ("import sys; sys.path.insert(0, %r); " % str(Path(__file__).parent)
            + _MEMORY_RUNS[what].format(duration=duration, gain=IFF_GAIN)
            + "; from bench_peer import _peak_rss_kb; print(_peak_rss_kb())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    return int(out.stdout.strip().splitlines()[-1]) / 1024.0


def peak_memory(what: str, duration: float) -> dict:
    """Max RSS of a ``duration`` s run and of a 0.01 s one (imports, numba, the diagram): the run's own
    memory is the difference."""
    run, base = peak_memory_mb(what, duration), peak_memory_mb(what, 0.01)
    return {"max_rss_MB": run, "max_rss_0.01s_run_MB": base, "run_MB": run - base}


def pose_errors(duration: float) -> dict:
    """Upper platform pose error (max over the 1 ms log) against a 1e-5 s discrete reference."""
    p = Passive("manipulator")
    names = Kinematics(p.model).q_names
    idx = [names.index(f"top.{c}") for c in ("x", "y", "z", "roll", "pitch", "yaw")]

    def pose(res):
        return res.t, res.q[:, idx]

    t_ref, ref = pose(p(duration, time_step=1e-5))
    cases = {f"discrete, default step {p.dt:.3g} s": dict(time_step=p.dt),
             "continuous RK3, rtol 1e-3, max step 1 ms": dict(time_step=0.0, integrator="runge_kutta3",
                                                            accuracy=1e-3, max_step=1e-3)}
    out = {}
    for label, kw in cases.items():
        res = p(duration, **kw)
        t, x = pose(res)
        n = min(len(t), len(t_ref))
        assert np.allclose(t[:n], t_ref[:n]), "logs at different times"
        err = x[:n] - ref[:n]
        out[label] = {"position_error_max_m": float(np.max(np.linalg.norm(err[:, :3], axis=1))),
                      "angle_error_max_rad": float(np.max(np.linalg.norm(err[:, 3:], axis=1))),
                      "motion_max_m": float(np.max(np.linalg.norm(ref[:n, :3] - ref[0, :3], axis=1))),
                      "angle_motion_max_rad": float(np.max(np.linalg.norm(ref[:n, 3:] - ref[0, 3:], axis=1))),
                      "wall_s": res.wall_s, "steps": res.steps}
    return out


# --------------------------------------------------------------------------------------------------

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per row (fastest kept)")
    ap.add_argument("--duration", type=float, default=1.5, help="simulated seconds per timed run")
    ap.add_argument("--peer-dir", help="folder of the MuJoCo peer (peer.py, manipulator.xml)")
    ap.add_argument("--skip", nargs="*", default=[], choices=["timing", "tower", "memory", "accuracy", "blocks", "scenario"],
                    help="leave these parts out")
    ap.add_argument("--accuracy-only", action="store_true",
                    help="only the accuracy table (passive and thesis scenario against a 1e-5 s reference)")
    ap.add_argument("--gain", type=float, help="IFF gain (m/s) of the thesis scenario (default: the preset's)")
    ap.add_argument("--json", help="also write every figure to this JSON file")
    args = ap.parse_args(argv)
    global IFF_GAIN
    IFF_GAIN = args.gain
    if args.accuracy_only:
        args.skip = sorted({*args.skip, "timing", "tower", "memory", "blocks"})
    say = lambda *a: print(*a, file=sys.stderr, flush=True)  # noqa: E731  progress
    load0 = os.getloadavg()

    peer, why = load_peer(find_peer(args.peer_dir))
    if "timing" in args.skip:
        peer, why = None, "timed rows skipped"
    rows = {}
    if peer is not None:
        rows["peer: passive (MuJoCo Euler 1e-4 s)"] = lambda: peer_run(peer, False, args.duration)
        rows["peer: white-noise wrench"] = lambda: peer_run(peer, True, args.duration)
    rows["passive manipulator, discrete (default)"] = Passive("manipulator").timed
    rows["passive manipulator, continuous semi-explicit Euler"] = Passive("manipulator", continuous=True).timed
    scenario = station_runner() if "scenario" not in args.skip else None
    if scenario is not None:
        rows[SCENARIO_ROW] = scenario
        rows[REPLAY_ROW] = station_runner(replay_scenario)
    if "tower" not in args.skip:
        rows["tower-6 (96 cables), passive, discrete"] = Passive("tower-6").timed
    if "timing" in args.skip:
        rows = {}
    best = {k: (np.inf, np.inf) for k in rows}
    for rep in range(args.repeat + 1):  # round 0 warms up (numba load, first calls)
        for label, fn in rows.items():
            say(f"[round {rep}/{args.repeat}] {label}")
            r = fn(args.duration) if not label.startswith("peer") else fn()
            if rep:
                best[label] = (min(best[label][0], r[0]), min(best[label][1], r[1]))
    results = {"duration_s": args.duration, "peer": None if peer is None else str(peer.__file__), "peer_note": why,
               "rows": {k: {"wall_per_sim_s": w / args.duration, "cpu_per_sim_s": c / args.duration}
                        for k, (w, c) in best.items()}}
    ref = results["rows"].get("peer: passive (MuJoCo Euler 1e-4 s)")
    for k, r in results["rows"].items():
        r["ratio_to_peer_wall"] = r["wall_per_sim_s"] / ref["wall_per_sim_s"] if ref else None
        r["ratio_to_peer_cpu"] = r["cpu_per_sim_s"] / ref["cpu_per_sim_s"] if ref else None
    if "blocks" not in args.skip:
        say("per-block costs ...")
        results["block_us_per_step"] = block_costs(min(args.duration, 0.3), args.repeat)
        passive = Passive("manipulator")
        with CallbackCounter() as counter:
            res = passive(0.05)
        steps = round(res.sim_time_s / passive.dt)
        results["passive_python_callbacks_per_step"] = {k: v / steps for k, v in counter.counts.items()}
    if scenario is not None and "blocks" not in args.skip:
        say("CTC-in-feedback scenario, per-block costs and Python callbacks ...")
        results["scenario_block_us_per_step"] = scenario_blocks(min(args.duration, 0.5), args.repeat)
    if "memory" not in args.skip:
        say("peak memory of a 10 s run ...")
        results["peak_memory_10s"] = {"passive manipulator": peak_memory("passive", 10.0)}
        if scenario is not None:
            results["peak_memory_10s"]["CTC-in-feedback scenario"] = peak_memory("scenario", 10.0)
    if "accuracy" not in args.skip:
        say("accuracy against a 1e-5 s reference ...")
        results["accuracy"] = pose_errors(args.duration)
        if scenario is not None:
            say("CTC-in-feedback scenario accuracy against a 1e-5 s reference ...")
            results["scenario_accuracy"] = scenario_accuracy(args.duration)
    results["loadavg"] = {"start": load0, "end": os.getloadavg(), "cores": os.cpu_count()}

    if results["rows"]:
        print(f"{'run':58s} {'wall/sim s':>10s} {'x peer':>7s} {'cpu/sim s':>10s} {'x peer':>7s}")
    for k, r in results["rows"].items():
        ratio = lambda x: f"{x:7.2f}" if x is not None else f"{'-':>7s}"  # noqa: E731
        print(f"{k:58s} {r['wall_per_sim_s']:10.4f} {ratio(r['ratio_to_peer_wall'])} {r['cpu_per_sim_s']:10.4f} "
              f"{ratio(r['ratio_to_peer_cpu'])}")
    if peer is None:
        print(f"(peer not run: {why})")
    if scenario is None and "scenario" not in args.skip:
        print("(scenarios not run: tensdrake.diagrams.station does not exist yet)")
    for (make, *plant), t in STOPPED.items():
        print(f"({make}{' ' + str(dict(plant)) if plant else ''}: the monitor stopped the run at {t:.3f} s "
              "(it left the trajectory); its row is per simulated second of what ran)")
    results["scenario_stopped_at_s"] = {str(k): v for k, v in STOPPED.items()}
    if "block_us_per_step" in results:
        print("passive manipulator, cost per discrete step (us, wall / cpu):")
        for k, v in results["block_us_per_step"].items():
            print(f"  {k:58s} {v['wall_us']:7.1f} {v['cpu_us']:7.1f}")
    if "passive_python_callbacks_per_step" in results:
        cb = results["passive_python_callbacks_per_step"]
        print(f"passive manipulator (simulate, 1 ms logs): {sum(cb.values()):.2f} Python callbacks per step "
              f"({', '.join(f'{n} {c:.2f}' for n, c in cb.items())})")
    for key, title in (("scenario_block_us_per_step", "the station's plant (live output ports)"),):
        if key not in results:
            continue
        print(f"CTC-in-feedback scenario, {title}: cost per step (us, wall / cpu) and Python callbacks per step:")
        for k, v in results[key].items():
            cb = v.get("python_callbacks_per_step")
            cbs = "" if cb is None else f"  {sum(cb.values()):.2f} ({', '.join(f'{n} {c:.2f}' for n, c in cb.items())})"
            print(f"  {k:58s} {v['wall_us']:7.1f} {v['cpu_us']:7.1f}{cbs}")
    for k, pm in results.get("peak_memory_10s", {}).items():
        print(f"peak memory of a 10 s run, {k} (1 ms logs): {pm['max_rss_MB']:.0f} MB max RSS; a 0.01 s run "
              f"(imports, numba, the diagram): {pm['max_rss_0.01s_run_MB']:.0f} MB")
    accuracy = [*(("passive, 1 mrad off", k, v) for k, v in results.get("accuracy", {}).items()),
                *(("CTC-in-feedback, no noise", k, v) for k, v in results.get("scenario_accuracy", {}).items())]
    if accuracy:
        print("accuracy: top platform pose error against a 1e-5 s discrete reference (max over the 1 ms log)")
        print(f"  {'run':26s} {'integrator':42s} {'pos err m':>9s} {'motion m':>9s} {'ang err rad':>11s} "
              f"{'motion rad':>10s} {'steps':>6s} {'wall s':>7s}")
        for run_, k, v in accuracy:
            print(f"  {run_:26s} {k:42s} {v['position_error_max_m']:9.2e} {v['motion_max_m']:9.2e} "
                  f"{v['angle_error_max_rad']:11.2e} {v['angle_motion_max_rad']:10.2e} {v['steps']:6d} "
                  f"{v['wall_s']:7.2f}")
    rows_ = results["rows"]
    if ref or "peak_memory_10s" in results:
        print("targets, judged on CPU ratios to the peer's passive run of this invocation (wall / cpu):")
    if ref:
        for label, key, target in (("CTC-in-feedback scenario", SCENARIO_ROW, 10.0),
                                   ("author's replay scenario", REPLAY_ROW, 7.0),
                                   ("passive manipulator", "passive manipulator, discrete (default)", 4.5)):
            if key in rows_:
                r = rows_[key]
                # judged on CPU: the wall time of a short C loop (the peer) moves most with the load
                met = "met" if r["ratio_to_peer_cpu"] <= target else "missed"
                print(f"  {label:26s} {r['ratio_to_peer_wall']:6.2f} / {r['ratio_to_peer_cpu']:6.2f}  "
                      f"(target <= {target:g}x: {met})")
    pm = results.get("peak_memory_10s", {}).get("CTC-in-feedback scenario")
    if pm is not None:
        print(f"  {'10 s CTC-in-feedback run':26s} {pm['max_rss_MB']:6.0f} MB peak  (target <= {MEMORY_TARGET_MB:g} MB: "
              f"{'met' if pm['max_rss_MB'] <= MEMORY_TARGET_MB else 'missed'})")
    la = results["loadavg"]
    print(f"1-min load average {la['start'][0]:.1f} -> {la['end'][0]:.1f} on {la['cores']} cores")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
