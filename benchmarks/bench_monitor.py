"""The cost of the loss-of-equilibrium monitor: the same passive run with the monitor on and off.

The passive thesis manipulator (no controller, bilateral cables, the preset's 1e-4 s step) is run
``--repeats`` times each way, alternating, in one invocation so that the ratio is measured under the
same machine load; the figures are the best wall and CPU time of each (the advance only, not the build). The monitor checks at the log
period (1 ms, every 10th step) by default; ``--check-period`` changes it.

    .venv/bin/python benchmarks/bench_monitor.py [--duration 1.0] [--repeats 3] [--controller ctc+iff] [--json]

``--controller ctc+iff`` (the thesis loop, 0.5 s: it stays on the trajectory) adds the checks that need
a reference: the top platform's distance and angle from it.
"""

import argparse
import json
from dataclasses import replace

from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.diagrams.station import build_station
from tensdrake.systems.monitor import MonitorConfig


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=1.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--check-period", type=float, default=0.0, help="s; 0 = the log period")
    p.add_argument("--controller", default="none", help="the station's controller (ctc+iff: the pose checks too)")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    base = replace(load_scenario("thesis-ctc"), controller=a.controller, duration=a.duration)
    scenarios = {on: replace(base, monitor=MonitorConfig(enabled=on, check_period=a.check_period))
                 for on in (False, True)}
    best = {on: {"wall_s": float("inf"), "cpu_s": float("inf")} for on in scenarios}
    for _ in range(a.repeats):
        for on, sc in scenarios.items():
            s = run(build_station(sc), progress=False).summary      # a station diagram runs once
            assert s["complete"], s["stopped"]
            b = best[on]
            # plant steps (the summary's "steps" counts every discrete and unrestricted update: with sampled
            # filters next to the sampled plant, two per plant step)
            b.update(wall_s=min(b["wall_s"], s["wall_s"]), cpu_s=min(b["cpu_s"], s["cpu_s"]),
                     steps=round(s["sim_time_s"] / sc.plant.time_step),
                     checks=s["monitor_checks"])
    off, on = best[False], best[True]
    out = {"duration_s": a.duration, "steps": off["steps"], "checks": on["checks"],
           "wall_off_s": off["wall_s"], "wall_on_s": on["wall_s"], "cpu_off_s": off["cpu_s"], "cpu_on_s": on["cpu_s"],
           "cpu_per_step_off_us": 1e6 * off["cpu_s"] / off["steps"],
           "monitor_cpu_per_step_us": 1e6 * (on["cpu_s"] - off["cpu_s"]) / on["steps"],
           "monitor_cpu_per_check_us": 1e6 * (on["cpu_s"] - off["cpu_s"]) / max(on["checks"], 1),
           "cpu_ratio_on_off": on["cpu_s"] / off["cpu_s"]}
    if a.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"thesis manipulator, controller {a.controller}, {a.duration:g} s, {out['steps']} plant steps, {out['checks']} checks "
              f"(best of {a.repeats}; the machine is shared, the ratio is the figure to trust)")
        print(f"  monitor off: {off['cpu_s']:.3f} s cpu ({out['cpu_per_step_off_us']:.1f} us/step)")
        print(f"  monitor on:  {on['cpu_s']:.3f} s cpu: +{out['monitor_cpu_per_step_us']:.2f} us/step, "
              f"{out['monitor_cpu_per_check_us']:.1f} us/check, ratio {out['cpu_ratio_on_off']:.3f}")


if __name__ == "__main__":
    main()
