"""The tension-only CTC on manipulator-prestressed: the variants behind README "A prestressable
manipulator" (what tracks, what goes slack). One process, so the reference tables are built once per
amplitude; each variant prints one JSON line.

    .venv/bin/python benchmarks/prestress_tracking.py [--duration 1.5] [--amplitude 1] [--time-step 5e-5] NAME:SETTINGS ...

SETTINGS: comma-separated ctc fields (t_min=5, kp=0, sample_period=0, hold=value, drive_loop_cables=1,
cables=1+2+3 or cables= for all) and controller=ctc+iff, bilateral=1, settled=1 (sensor start). The
scenario is the `physical` preset with controller ctc, the amplitude given (not the preset's) and the
plant step given (default the preset's 5e-5 s). Examples (README figures, today's design):

    prestress_tracking.py --amplitude 1 ctc:cables= iff:controller=ctc+iff,cables=,settled=1
    prestress_tracking.py --amplitude 1 --time-step 1e-4 iff:controller=ctc+iff,cables=,settled=1   # diverges at home
    prestress_tracking.py --amplitude 1 cont:cables=,sample_period=0 floor10:cables=,t_min=10
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from dataclasses import replace

import numpy as np

from tensdrake.diagrams.experiments.run import run
from tensdrake.diagrams.scenario import load_scenario
from tensdrake.diagrams.station import build_station

CTC_TEXT = ("hold", "invert_at")
CTC_BOOL = ("replay", "drive_loop_cables")


def scenario(base, settings: str):
    s, ctc = base, base.ctc
    for item in filter(None, settings.split(",")):
        k, v = item.split("=", 1)
        if k == "controller":
            s = replace(s, controller=v)
        elif k == "bilateral":
            s = replace(s, bilateral=v == "1")
        elif k == "settled":
            s = replace(s, sensor=replace(s.sensor, start="settled" if v == "1" else "zero"))
        elif k == "cables":
            ctc = replace(ctc, cables=[int(x) for x in v.split("+")] if v else [],
                          drive_loop_cables=not v)
        else:
            ctc = replace(ctc, **{k: v if k in CTC_TEXT else (v == "1") if k in CTC_BOOL else float(v)})
    return replace(s, ctc=ctc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.5)
    ap.add_argument("--amplitude", type=float, default=1.0)
    ap.add_argument("--time-step", type=float, default=None, dest="time_step", help="plant step, s (default the preset's)")
    ap.add_argument("variants", nargs="+")
    args = ap.parse_args(argv)
    base = load_scenario("physical")
    base = replace(base, controller="ctc", duration=args.duration, sensor=replace(base.sensor, start="zero"),
                   ctc=replace(base.ctc, amplitude=args.amplitude))
    if args.time_step is not None:
        plant = copy.copy(base.plant)         # a Drake config (not a dataclass)
        plant.time_step = args.time_step
        base = replace(base, plant=plant)
    for spec in args.variants:
        name, settings = spec.split(":", 1) if ":" in spec else (spec, "")
        t0 = time.perf_counter()
        r = run(build_station(scenario(base, settings)), progress=False)
        T, sm = r.series["tensions"], r.summary
        slack = (T <= 1e-9).any(axis=1)
        print(json.dumps({
            "name": name, "settings": settings, "amplitude": args.amplitude,
            "time_step_s": float(base.plant.time_step),
            "max_tracking_error_mm": sm["max_tracking_error_m"] * 1e3, "max_tracking_error_deg": sm["max_tracking_error_deg"],
            "min_tension_N": sm["min_tension_N"], "max_tension_N": sm["max_tension_N"],
            "allocation_misses": sm.get("ctc", {}).get("allocation_misses"), "slack_samples": int(slack.sum()),
            "first_slack_s": float(r.t[np.argmax(slack)]) if slack.any() else None,
            "stroke_saturations": sm.get("stroke_saturations"), "iff_energy_J": sm.get("iff_energy_J"),
            "wall_s": time.perf_counter() - t0}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
