"""The ch. 8 vibration plant over operating points of the motion: its figures, and its file.

:func:`plant_study` linearises P_a1 / P_a2 (``tensdrake.diagrams.vibration_plants``) at the operating
times and returns the open-loop figures (what ``tensdrake plant`` prints); :func:`write_plants` saves the
plants as an .npz (A, B, C, D per operating point, signal names, the settings that made them) and
:func:`read_plants` reads one back, so that a tuning need not linearise again.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from importlib.metadata import version

import control
import numpy as np

from tensdrake import checks, documents
from tensdrake.catalog import THESIS_STRUCTURE
from tensdrake.errors import TuningError
from tensdrake.io import atomic_write
from tensdrake.modal import modal_analysis
from tensdrake.model import ModelError, Tensegrity
from tensdrake.trajectory import held_pose_note

from .linearization import BASE_FILTER_TAU, STROKE_RATE_FILTER_C
from .trajectory_loads import scenario_motion
from .vibration_plants import assemble, disturbance_channels, hinf, operating_point, plant_bodies, vibration_plant

THESIS_TIMES = (0.5, 0.75, 1.0, 1.25, 1.5)   # Table 16: 0, T/4, T/2, 3T/4, T of the ch. 8 trajectory
THESIS_HINF_DB = {"pa1": 91.0, "pa2": 14.6}  # the thesis's open-loop H-inf norm of w -> z over Table 16's points


@dataclass
class PlantStudy:
    """The plants and their operating points (what :func:`write_plants` saves) and the figures."""
    plants: list
    operating_points: list
    data: dict = field(default_factory=dict)


def check_times(times, what: str = "operating times") -> list[float]:
    """Operating times along the motion: finite, >= 0 s, at least one."""
    times = [checks.positive(t, what, ModelError, zero_ok=True) for t in times]
    if not times:
        raise ModelError(f"{what}: need at least one time (s)")
    return times


def check_vibration_structure(model: Tensegrity, body: str | None = None) -> None:
    """One line if the plant has no body for the disturbance and the performance output (a structure
    without a platform on a free joint names one)."""
    plant_bodies(model, body)


def _structural_modes(p):
    """Modes of the structure's own states (q_*, v_*), without the input filters: rigid or artefact modes
    (|lambda| ~ 0) are counted, never kept silently."""
    idx = [i for i, n in enumerate(p.state_labels) if n.startswith(("q_", "v_"))]
    return modal_analysis(np.asarray(p.A)[np.ix_(idx, idx)], len(idx) // 2)


def _least_damped(p, below_hz: float = 2000.0, count: int = 8) -> list[dict]:
    """The plant's oscillatory poles below ``below_hz``, the ``count`` least damped, by frequency: Hz and
    damping ratio (from the whole plant, filters included: with the length-rate filter the cables' damping
    acts through its states)."""
    s = np.linalg.eigvals(np.asarray(p.A))
    s = s[(s.imag > 1e-6) & (np.abs(s) < 2 * np.pi * below_hz)]
    zeta = -s.real / np.abs(s)
    k = sorted(np.argsort(zeta)[:count], key=lambda i: abs(s[i]))
    return [{"Hz": float(np.abs(s[i]) / (2 * np.pi)), "damping": float(zeta[i])} for i in k]


def plant_study(model: Tensegrity, variant: str = "pa1", times=THESIS_TIMES, hold: str = "dynamics",
                body: str = "", scenario: str | None = None, length_rate_filter_c: float | None = None) -> PlantStudy:
    """P_a1 / P_a2 of ``model`` at ``times`` along the ch. 8 motion from its home (or a scenario file's
    motion, at its start and quarter periods when ``times`` is Table 16's), the operating points moving
    with it (``hold`` dynamics) or at rest (statics), and the open-loop H-inf figures; ``body``: the
    plant's disturbed and performance body (default the top platform); ``length_rate_filter_c``: every
    cable's length rate through c s / (s + c) (the author's linearisation models,
    ``tensdrake.diagrams.vibration_plants``)."""
    check_vibration_structure(model, body or None)
    motion = scenario_motion(model, scenario)   # the ch. 8 motion from this structure's home without one
    if scenario and tuple(times) == THESIS_TIMES:
        tr = motion.trajectory
        times = tuple(float(tr.t0 + k * tr.period / 4) for k in range(5))
    times = check_times(times)
    start = time.perf_counter()
    ops = [operating_point(model, t, motion, hold) for t in times]
    plants = [vibration_plant(model, op, variant, body or None, length_rate_filter_c=length_rate_filter_c)
              for op in ops]
    per_op = [hinf(disturbance_channels(p)) for p in plants]
    modes = [_structural_modes(p) for p in plants]
    total_db, peak_hz = hinf(disturbance_channels(assemble(plants)))
    data = {
        "structure": model.name, "plant": variant, "operating_times_s": times,
        "hinf_dB": total_db, "peak_Hz": peak_hz,
        "hinf_dB_per_op": [d for d, _ in per_op], "peak_Hz_per_op": [f for _, f in per_op],
        "states_per_op": [p.nstates for p in plants],
        "first_mode_Hz_per_op": [float(m.frequencies_Hz[0]) for m in modes],
        "least_damped_modes_per_op": [_least_damped(p) for p in plants],
        "length_rate_filter_c_rad_s": length_rate_filter_c,
        "excluded_modes_per_op": [int(m.excluded_modes) for m in modes],
        "inputs": list(plants[0].input_labels), "outputs": list(plants[0].output_labels),
        "hold": hold, "operating_point": ops[0].description,
        # the thesis's figure is of its structure over Table 16's points, moving with the motion
        "thesis_hinf_dB": THESIS_HINF_DB[variant] if (
            model.name == THESIS_STRUCTURE and hold == "dynamics" and times == list(THESIS_TIMES)) else None,
        "wall_s": time.perf_counter() - start,
        # an operating time outside the motion is its held start or end pose, at rest: said, not hidden
        "warnings": [n for t in times if (n := held_pose_note(motion.trajectory, t))],
    }
    return PlantStudy(plants, ops, data)


def write_plants(path, study: PlantStudy) -> None:
    """The study's plants as an .npz, written atomically (complete or not at all)."""
    d = study.data
    settings = {"structure": d["structure"], "plant": d["plant"], "hold": d["hold"], "times_s": d["operating_times_s"],
                "base_filter_tau_s": BASE_FILTER_TAU, "stroke_rate_filter_c_rad_s": STROKE_RATE_FILTER_C,
                "length_rate_filter_c_rad_s": d["length_rate_filter_c_rad_s"],
                "cables": "bilateral", "operating_point": d["operating_point"],
                "versions": {p: version(p) for p in ("drake", "numpy", "control", "tensdrake")}}
    arrays = {"times_s": np.array(d["operating_times_s"]), "input_names": np.array(d["inputs"]),
              "output_names": np.array(d["outputs"]), "settings_json": np.array(json.dumps(settings))}
    for k, (p, op) in enumerate(zip(study.plants, study.operating_points)):
        arrays.update({f"A_{k}": p.A, f"B_{k}": p.B, f"C_{k}": p.C, f"D_{k}": p.D,
                       f"state_names_{k}": np.array(p.state_labels), f"rest_lengths_{k}": op.rest_lengths,
                       f"q_{k}": op.q, f"tensions_{k}": op.tensions})
    with atomic_write(path, "wb") as f:
        np.savez(f, **arrays)


def read_plants(path, variant: str, filtered: bool = False):
    """(plants, times, rest lengths) of a plant file of :func:`write_plants` holding ``variant``, written
    with the length-rate filter when ``filtered``."""
    kind = "a plant file of `tensdrake plant --out`"
    d = documents.read_npz(path, "plants", ("settings_json", "input_names", "output_names", "times_s", "A_0"), kind)
    try:
        settings = json.loads(str(d["settings_json"]))
        n = sum(1 for k in d if k.startswith("A_"))
        ins, outs = [str(s) for s in d["input_names"]], [str(s) for s in d["output_names"]]
        plants = [control.ss(d[f"A_{k}"], d[f"B_{k}"], d[f"C_{k}"], d[f"D_{k}"], inputs=ins, outputs=outs)
                  for k in range(n)]
        rest = [d[f"rest_lengths_{k}"] for k in range(n)]
        times = [float(t) for t in d["times_s"]]
    except (KeyError, ValueError) as e:
        raise TuningError(f"plants {path}: not {kind} (its arrays do not fit: {e})") from None
    if settings.get("plant") != variant:
        raise TuningError(f"plants {path}: holds plant {settings.get('plant')!r}, not plant {variant}")
    if bool(settings.get("length_rate_filter_c_rad_s")) != bool(filtered):
        had = "with" if settings.get("length_rate_filter_c_rad_s") else "without"
        raise TuningError(f"plants {path}: written {had} the filtered length rates; ask for the same "
                          f"(filtered_rates {'true' if had == 'with' else 'false'})")
    return plants, times, rest
