"""The IFF's energy when the piezo saturates: plain IFF against the stroke-limited IFF (``ctc+siff``:
back-calculation from the clipped stroke, optionally a leaky integrator) on the `physical` preset, under
the 148 N pulse, on the mid cables 7-12 and on the DEGC placement. One JSON line per case: the IFF's
energy in the pulse run and in the undisturbed run (eq. 8.6, > 0 taken out), the saturated samples, the
smallest tension and the pulse's Table 20 (mean and smallest entry).

    .venv/bin/python benchmarks/saturation_energy.py [--workers 2] [--cases NAME ...]

Cases NAME = cables:law[:leak_hz] with cables 'mid' (7-12) or 'degc' (3,4,6,9,16,18), law 'iff' or 'siff'.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from tensdrake.control.registry import SiffLoop
from tensdrake.diagrams.experiments import attenuation
from tensdrake.diagrams.scenario import load_scenario, save_scenario

CABLES = {"mid": [7, 8, 9, 10, 11, 12], "degc": [3, 4, 6, 9, 16, 18]}
DEFAULT = ["mid:iff", "mid:siff", "mid:siff:10", "degc:iff", "degc:siff", "degc:siff:10"]
TRACKING_HZ = 200.0


def scenario(name: str):
    parts = name.split(":")
    cables, law = CABLES[parts[0]], parts[1]
    leak = float(parts[2]) if len(parts) > 2 else 0.0
    s = load_scenario("physical")
    gains = list(s.loop.gains)
    loop = (SiffLoop(gains=gains, cables=cables, leak_hz=leak, tracking_hz=TRACKING_HZ) if law == "siff"
            else replace(s.loop, cables=cables))
    return replace(s, controller=f"ctc+{law}", piezo_cables=cables, loop=loop)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cases", nargs="*", default=DEFAULT)
    args = ap.parse_args()
    for name in args.cases:
        t0, c0 = time.time(), time.process_time()
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{name.replace(':', '_')}.yaml"
            save_scenario(scenario(name), path)
            r = attenuation.experiment("pulse", str(path), None, 1, max_workers=args.workers, progress=False)
        runs = r["runs"]
        t20 = [r["attenuation_percent"][a][w] for a in attenuation.AXES for w in attenuation.SIGNALS]
        print(json.dumps({"case": name, "pulse_energy_J": r["iff_energy_J"][0],
                          "undisturbed_energy_J": runs[1]["summary"]["iff_energy_J"],
                          "saturated_samples": {"undisturbed": runs[1]["summary"]["stroke_saturations"],
                                                "pulse": runs[3]["summary"]["stroke_saturations"]},
                          "min_tension_N": {"ctc": runs[2]["summary"]["min_tension_N"],
                                            "closed": runs[3]["summary"]["min_tension_N"]},
                          "table20_pulse_mean_percent": float(np.mean(t20)), "table20_pulse_min_percent": float(min(t20)),
                          "cpu_s_runs": float(sum(x["summary"]["cpu_s"] for x in runs)),
                          "wall_s": time.time() - t0, "cpu_s_here": time.process_time() - c0}), flush=True)


if __name__ == "__main__":
    main()
