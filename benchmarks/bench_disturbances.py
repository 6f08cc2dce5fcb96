"""Disturbances on the chapter-8 manipulator: cost per step, base tracking, noise statistics.

    .venv/bin/python benchmarks/bench_disturbances.py [--duration 0.3] [--repeat 3] [--json FILE]

* cost: microseconds per discrete step (h = 1e-4 s, bilateral cables at home) of the plant alone, the
  plant + cables (welded base: today's passive run), + the thesis's top noise (TrajectorySource +
  BodyWrench + spatial-force multiplexer), + the driven base at rest, + its noise command; the
  variants are run in turn ``--repeat`` times and the median is kept, so the ratios come from one
  invocation (absolute times depend on the machine's load). The alternative the driven base replaced,
  SAP's implicit PD actuators on the same joints, is measured by this file at commit e1805bc.
* tracking: RMS error of the driven base against its filtered command (thesis base noise), relative
  to the RMS command, per drive frequency.
* noise: the step-averaged top noise's variance against its exact expectation and its Welch PSD
  against the alias sum, as the largest relative band error.
Prints a table and writes all figures as JSON (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput
from scipy.signal import welch

from tensdrake import catalog
from tensdrake.diagrams.disturbances import apply_top_wrench, driven_base_plant
from tensdrake.diagrams.equilibrium import home_rest_lengths
from tensdrake.diagrams.plant import add_cables, build_plant
from tensdrake.systems.disturbances import (
    BASE_COMMAND_PORT,
    TOP_WRENCH_PORT,
    BaseMotion,
    TopWrench,
    add_base_motion,
    add_top_wrench,
    base_motion_samples,
    thesis_base_noise,
    thesis_top_noise,
    top_wrench_samples,
)

H = 1e-4


def _build(m, op, kind: str, duration: float, base: BaseMotion | None = None):
    b = DiagramBuilder()
    driven = None
    if kind.startswith("driven"):
        base = base or BaseMotion(noise=thesis_base_noise() if kind == "driven+noise" else None)
        driven = driven_base_plant(b, m, H, base, visuals=False)
        mp = driven.model_plant
        b.Connect(add_base_motion(b, base, duration, H)[BASE_COMMAND_PORT], driven.command)
    else:
        mp = build_plant(b, m, H, visuals=False)
    if kind != "plant":
        cables = add_cables(b, mp, bilateral=op.bilateral, rest_lengths=op.rest_lengths,
                            forces_to_plant=kind != "welded+top noise")
        if kind == "welded+top noise":
            w = add_top_wrench(b, TopWrench(noise=thesis_top_noise()), duration, H)[TOP_WRENCH_PORT]
            apply_top_wrench(b, mp, w, "upper", [cables.GetOutputPort("spatial_forces")])
    log = LogVectorOutput(mp.plant.get_state_output_port(), b, H) if driven is not None else None
    return b.Build(), mp, driven, log


def cost(m, op, duration: float, repeat: int) -> dict:
    kinds = ["plant", "welded", "welded+top noise", "driven", "driven+noise"]
    times = {k: [] for k in kinds}
    for _ in range(repeat):
        for k in kinds:
            d, *_ = _build(m, op, k, duration)
            sim = Simulator(d)
            sim.Initialize()
            t0 = time.perf_counter()
            sim.AdvanceTo(duration)
            times[k].append((time.perf_counter() - t0) / (duration / H) * 1e6)
    us = {k: statistics.median(v) for k, v in times.items()}
    return {"us_per_step": us, "ratio_to_welded": {k: us[k] / us["welded"] for k in kinds}}


def tracking(m, op, duration: float, frequencies=(2e5, 1e6, 5e6, 5e7)) -> list[dict]:
    rows = []
    for kind, f in [("driven+noise", f) for f in frequencies]:
        base = BaseMotion(noise=thesis_base_noise(), drive_frequency=f)
        d, mp, driven, log = _build(m, op, kind, duration, base)
        sim = Simulator(d)
        sim.AdvanceTo(duration)
        data = log.FindLog(sim.get_context())
        t = data.sample_times()
        q = mp.q_from_plant(data.data()[:mp.plant.num_positions()])[driven.coordinates].T - driven.home
        S = base_motion_samples(base, duration, H)
        command = S.pose[np.rint(t / H).astype(int)][:, [3, 4, 5, 0, 1, 2]]
        late = t > 0.15
        err = np.sqrt(((q - command)[late] ** 2).mean(axis=0)) / command[late].std(axis=0)
        rows.append({"drive": kind, "drive_frequency_Hz": f,
                     "rms_error_over_rms_motion": {n: float(e) for n, e in
                                                   zip(["roll", "pitch", "yaw", "x", "y", "z"], err)},
                     "max_abs_error_m_or_rad": float(np.abs((q - command)[late]).max())})
    return rows


def noise(duration: float = 1.5) -> dict:
    P, Ts = 2e-2, 1.6e-5
    out = {}
    for h in (1e-4, 1.0475e-4):
        t, w = top_wrench_samples(TopWrench(noise=thesis_top_noise()), duration, h)
        y = w[t[:-1] >= 0.1 + h]
        f, S = welch(y, fs=1.0 / h, nperseg=512, axis=0)
        S = S.mean(axis=1)
        m = np.arange(-400, 401)
        g = f[:, None] - m[None, :] / h
        theory = 2.0 * P * np.sum(np.sinc(g * Ts) ** 2 * np.sinc(g * h) ** 2, axis=1)
        bands = [S[lo:lo + 32].mean() / theory[lo:lo + 32].mean() - 1.0 for lo in range(1, 224, 32)]
        out[f"h={h:g}"] = {"rms_N": float(y.std()), "variance_over_P_over_h": float(y.var(axis=0).mean() / (P / h)),
                           "psd_band_errors_max_abs": float(np.max(np.abs(bands))),
                           "psd_at_nyquist_over_P": float(theory[-1] / (2 * P))}
    out["raw_rms_N"] = math.sqrt(P / Ts)
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    m = catalog.load("manipulator")
    op = home_rest_lengths(m)
    res = {"time_step_s": H, "noise": noise(), "cost": cost(m, op, min(args.duration, 0.2), args.repeat),
           "tracking": tracking(m, op, args.duration)}
    print("cost (us/step, median of", args.repeat, "):")
    for k, v in res["cost"]["us_per_step"].items():
        print(f"  {k:18s} {v:8.1f}   x{res['cost']['ratio_to_welded'][k]:.2f} of welded")
    print("base tracking, RMS error / RMS motion (roll pitch yaw x y z):")
    for r in res["tracking"]:
        e = " ".join(f"{v:.4f}" for v in r["rms_error_over_rms_motion"].values())
        print(f"  {r['drive']:16s} {r['drive_frequency_Hz']:10.0f} Hz  {e}")
    print("noise:", json.dumps(res["noise"], indent=1))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return res


if __name__ == "__main__":
    main()
