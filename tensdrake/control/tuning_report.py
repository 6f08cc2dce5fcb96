"""A tuning study on linearised plants: the problem, one law tuned and its figures, the laws compared.

Everything here takes plants already linearised (state spaces with named signals, as
``tensdrake.diagrams.vibration_plants`` makes them or ``tensdrake plant --out`` writes them), so it runs
without Drake: :func:`problem_of` turns them into a :class:`~tensdrake.control.tuning.Problem`,
:func:`tune_law` runs the search a :class:`Search` describes, :func:`report` gives the figures of one
tuned law (with the thesis's beside them on the thesis's structure), :func:`robustness` checks the tuned
law on perturbed plants and :func:`compare` tunes every law on the same plants.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

import control
import numpy as np
from tqdm.auto import tqdm

from ..cable_law import cable_parameters, series_stiffness
from ..errors import TuningError
from ..model import Tensegrity
from . import lti, registry, tuning

# The robustness check's plants: every cable's specific stiffness, or every strut's and platform's mass,
# scaled (label, stiffness factor, mass factor)
PERTURBATIONS = [("cable stiffness x0.8", 0.8, 1.0), ("cable stiffness x1.2", 1.2, 1.0),
                 ("masses x0.8", 1.0, 0.8), ("masses x1.2", 1.0, 1.2)]


@dataclass(frozen=True)
class Search:
    """How the gains are searched (:func:`tensdrake.control.tuning.tune`): ``method`` nelder-mead or nlopt
    from ``starts`` starts; the returned gains stable up to ``gain_margin`` x every gain; optionally 3 x the
    RMS stroke under Table 19's noise within ``stroke_limit_um`` and the stroke along the motion within
    ``trajectory_stroke_um`` (micrometres, the piezo's half range is 60)."""
    method: str = "nelder-mead"
    starts: int = 4
    gain_margin: float = 2.0
    stroke_limit_um: float | None = None
    trajectory_stroke_um: float | None = None


def problem_of(model: Tensegrity, plants, times, rest, variant: str, hold: str = "dynamics"):
    """The tuning problem (and its description) of linearised plants at ``times`` with the operating
    points' rest lengths ``rest``: Table 17's normaliser k_s, the active cables' mean axial stiffness."""
    ks, bs, la, ca = cable_parameters(model)
    names = [c.name for c in model.cables]
    plants = [control.ss(p.A, p.B, p.C, p.D, inputs=list(p.input_labels), outputs=list(p.output_labels),
                         name=f"OP{k + 1}") for k, p in enumerate(plants)]
    active = [names.index(str(n)[2:]) for n in plants[0].input_labels if str(n).startswith("u_")]
    if not active:
        raise TuningError("the plant has no piezo strokes u_<cable>")
    k_s = ks[active]
    if not np.allclose(k_s, k_s[0]):
        raise TuningError(f"the active cables have different specific stiffness {k_s.tolist()}: Table 17's "
                          f"normalisation needs one k_s")
    axial = np.mean([series_stiffness(r, ks, la, ca)[active] for r in rest], axis=0)
    problem = tuning.Problem.from_statespaces(plants, times, float(k_s[0]), axial, name=variant)
    return problem, {"operating_times_s": list(map(float, times)), "hold": hold,
                     "normaliser_N": float(k_s[0]), "active_cables": [names[i] for i in active],
                     "distinct_operating_points": len(problem.unique)}


def make_law(problem, name: str, highpass: bool, corner_hz: float):
    """The gain search ``name`` (a tuner's name, or a loop law's: its first search) on ``problem``."""
    return registry.family(name)[1](problem, highpass=highpass, corner_hz=corner_hz)


def tune_law(problem, law, search: Search = Search(), as_thesis: bool = False, history=None):
    """The law's gains by ``search`` (the central law: its LQ synthesis); ``history``: the loop tensions
    along the motion for the trajectory-stroke limit."""
    if law.name == "central":
        return tuning.central_lq(problem, law, gain_margin=search.gain_margin)
    limit, peak = search.stroke_limit_um, search.trajectory_stroke_um
    return tuning.tune(problem, law, as_thesis=as_thesis, method=search.method, starts=search.starts,
                       gain_margin=search.gain_margin,
                       stroke_rms=None if (limit is None or as_thesis) else limit * 1e-6 / 3.0,
                       trajectory=history, stroke_peak=None if history is None else peak * 1e-6)


def trajectory_stroke_report(law, result, history, limit_um) -> dict:
    """The stroke the tuned law commands along the motion in answer to the loop tensions ``history``."""
    out = {"limit_um": float(limit_um), "source": history.source,
           "sample_period_s": float(history.times_s[1] - history.times_s[0]), "peak_um": None, "peak_time_s": None}
    if result.params is not None:
        s = tuning.trajectory_strokes(law, result.params, history)
        k = int(np.argmax(np.max(np.abs(s), axis=1)))
        out.update(peak_um=1e6 * float(np.max(np.abs(s))), peak_time_s=float(history.times_s[k]),
                   peak_per_loop_um=(1e6 * np.max(np.abs(s), axis=0)).tolist())
    return out


def perturbed_model(model: Tensegrity, stiffness: float, mass: float) -> Tensegrity:
    """``model`` with every cable's specific stiffness x ``stiffness`` and every strut's and platform's
    mass x ``mass``. A prestressed cable keeps its prestress (the tension at the model configuration; its
    rest length follows from the new stiffness), one given by its rest length keeps that."""
    cables = tuple(replace(c, specific_stiffness=c.specific_stiffness * stiffness,
                           rest_length=None if c.prestress is not None else c.rest_length) for c in model.cables)
    struts = tuple(replace(s, mass=None if s.mass is None else s.mass * mass,
                           density=None if s.density is None else s.density * mass) for s in model.struts)
    platforms = tuple(replace(p, density=p.density * mass) for p in model.platforms)
    return replace(model, cables=cables, struts=struts, platforms=platforms)


def with_nominal_normalisation(perturbed, nominal):
    """The perturbed plants with the nominal problem's normalisation: the laws stay the nominal ones."""
    return tuning.Problem(perturbed.plants, perturbed.times_s, nominal.normaliser, nominal.axial_stiffness,
                          perturbed.name, nominal.intensity)


def robustness(variants, law, result) -> list[dict] | None:
    """The tuned controller, unchanged, on each perturbed problem ``(label, problem)``: stable at every
    operating point?"""
    if result.params is None:
        return None
    K = law.matrices(result.params)
    rows = []
    for label, pr in variants:
        ev = tuning.evaluate(pr, K)
        rows.append({"case": label, "stable_at_all_operating_points": ev.stable_all,
                     "max_real_part_rad_s": float(ev.max_real.max()), "hinf_closed_dB": ev.peak_dB})
    return rows


def lowest_modes(A_open, A_closed, n: int = 3) -> list[dict]:
    """The ``n`` lowest oscillatory modes of the open loop (by frequency), each with its frequency (Hz) and
    damping ratio, and those of the closed-loop pole nearest it: what a dB figure of attenuation means in
    damping (36 dB at a peak of damping 4e-5 is a damping of 0.003, a slow decay)."""
    def oscillatory(A):
        p = np.linalg.eigvals(A)
        return p[p.imag > 1e-6 * np.maximum(np.abs(p), 1.0)]
    po, pc = oscillatory(A_open), oscillatory(A_closed)
    rows = []
    for p in po[np.argsort(np.abs(po))][:n]:
        c = pc[np.argmin(np.abs(pc - p))] if pc.size else None
        rows.append({"open_Hz": float(abs(p) / (2 * np.pi)), "open_damping": float(-p.real / abs(p)),
                     "closed_Hz": None if c is None else float(abs(c) / (2 * np.pi)),
                     "closed_damping": None if c is None else float(-c.real / abs(c))})
    return rows


def _min_or_none(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(min(v)) if v else None


def report(problem, law, result, variant: str, thesis: bool = True) -> dict:
    """The figures of one tuned law, with the thesis's beside them when ``thesis`` (the thesis's structure,
    operating points moving with its motion; another structure's figures have no thesis counterpart)."""
    data = {"law": law.name, "with_highpass": law.highpass, "highpass_Hz": law.corner_hz if law.highpass else None,
            "as_thesis": result.as_thesis, "method": result.method, "feasible": result.feasible,
            "gains": None if result.params is None else result.params.tolist(), "gain_units": law.units,
            "hinf_open_dB": result.hinf_open_dB, "hinf_closed_dB": result.hinf_closed_dB,
            "stable_at_all_operating_points": bool(result.evaluation is not None and result.evaluation.stable_all),
            "gain_margin_required": result.gain_margin, "upward_gain_margin": result.upward_gain_margin,
            "search": {"evaluations": result.evaluations, "wall_s": result.wall_s, "starts": result.starts},
            "message": result.message, "law_settings": result.describe,
            "structure": ({"y_weight": f"s / (s + {law.y_weight_rad_s:g})", "z_weight": f"s / (s + {problem.z_weight_rad_s:g})",
                           "cost": "peak over all frequencies of the largest singular value w -> z"}
                          if tuning.is_thesis_structure(problem, law) else None),
            "rms_stroke_um": None if result.params is None or not result.evaluation.stable_all
            else 1e6 * tuning.rms_stroke(problem, law.matrices(result.params))}
    if law.name == "central" and result.params is not None:
        n = len(problem.cables)
        data["gain_matrix"] = np.reshape(result.params, (n, n)).tolist()
    K = None if result.params is None else law.matrices(result.params)
    per_op = []
    for i, lp in enumerate(problem.plants):
        row = {"time_s": problem.times_s[i]}
        if K is not None:
            A = lp.close(*tuning.prune(K))[0]
            row.update(lti.stability(A).as_dict())
            row["hinf_closed_dB"] = lti.db(result.evaluation.peaks[i])
            row["peak_Hz"] = float(result.evaluation.peak_rad_s[i] / (2 * np.pi))
            row["lowest_modes"] = lowest_modes(lp.A, A)
        per_op.append(row)
    data["per_operating_point"] = per_op
    if K is not None:
        data["attenuation_dB"] = tuning.attenuation(problem, K, hinf_open=result.hinf_open_dB,
                                                    hinf_closed=result.hinf_closed_dB)
        if result.evaluation.stable_all:
            m = [lti.margins(problem.plants[j], tuning.prune(K)) for j in problem.unique]
            data["margins"] = {k: _min_or_none([getattr(x, k) for x in m]) for k in m[0].__dict__}
            try:
                data["energy"] = tuning.energy(problem, K)
            except TuningError as e:
                data["energy"] = {"note": str(e)}
    else:
        data["attenuation_dB"] = None
    if law.name in ("single", "multi", "central"):
        data["dc_diagnosis"] = tuning.dc_diagnosis(problem.subset(problem.unique))
    if thesis and law.name in ("single", "multi") and variant in tuning.THESIS_GAINS:
        data["thesis"] = tuning.thesis_comparison(problem, variant, law.name)
    return data


def compare(problem, variant: str, search: Search = Search(), with_highpass: bool = False, corner_hz: float = 5.0,
            variants=None, thesis: bool = True) -> dict:
    """Every law tuned on the same plant, one row each (the comparison table of ch. 8.2 widened), and
    the thesis's two searches; ``variants``: perturbed problems for :func:`robustness`."""
    rows = []
    cases = [(name, with_highpass, False) for name in registry.family_names()] + [("single", False, True),
                                                                                    ("multi", False, True)]
    for name, hp, as_thesis in tqdm(cases, desc="laws", unit="law", file=sys.stderr, disable=None):
        if as_thesis:      # the author's structure: F0 on y in front of the law, F1 on z
            p_law, law = tuning.thesis_structure(problem, name, highpass=hp, corner_hz=corner_hz)
        else:
            p_law, law = problem, make_law(problem, name, hp, corner_hz)
        result = tune_law(p_law, law, search, as_thesis)
        r = report(p_law, law, result, variant, thesis and as_thesis)   # the thesis's figures beside its searches
        K = None if result.params is None else tuning.prune(law.matrices(result.params))
        energy = r.get("energy") if isinstance(r.get("energy"), list) else None
        row = {"law": name, "search": "thesis" if as_thesis else ("lq" if name == "central" else search.method),
               "with_highpass": hp, "feasible": result.feasible, "gains": r["gains"], "gain_units": law.units,
               "hinf_closed_dB": r["hinf_closed_dB"], "attenuation_dB": r["attenuation_dB"],
               "stable_at_all_operating_points": r["stable_at_all_operating_points"],
               "upward_gain_margin": r["upward_gain_margin"], "margins": r.get("margins"),
               "energy": None if not energy else {
                   "mean_power_W": max(e["total_power_W"] for e in energy if e),
                   "rms_stroke_um": 1e6 * max(max(e["rms_stroke_m"]) for e in energy if e)},
               "complexity": None if K is None else {
                   "parameters": int(law.n_params), "controller_states": int(K[0].shape[0]),
                   "centralised": law.name == "central"},
               "search_evaluations": result.evaluations, "search_wall_s": result.wall_s, "message": result.message}
        if variants is not None:
            row["robustness"] = robustness(variants, law, result)
        if as_thesis:
            row["thesis"] = r.get("thesis")
        rows.append(row)
    return {"hinf_open_dB": tuning.open_loop(problem).peak_dB,
            "laws": rows, "noise_intensity": tuning.THESIS_NOISE_INTENSITY,
            "thesis_attenuation_dB": tuning.THESIS_ATTENUATION_DB.get(variant) if thesis else None}
