"""The ch. 8.2 tuning study of a structure: its plants linearised (or read), one law tuned, or every law.

:class:`TuningStudy` holds every setting of ``tensdrake tune`` as plain values; :func:`run_study` checks
them, builds the tuning problem (:func:`tuning_problem`: the vibration plants along the motion, at the
model's home, with the CTC closed, or from a plant file), tunes and reports
(``tensdrake.control.tuning_report``), and draws the figures when asked. The loop tensions along the
motion that the trajectory-stroke limit needs come from inverse dynamics along the station's reference
(:func:`reference_loop_tensions`) or from a run's time series (:func:`run_loop_tensions`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from tensdrake import checks, documents
from tensdrake.catalog import THESIS_STRUCTURE
from tensdrake.control import registry, tuning_plots
from tensdrake.control.tuning import THESIS_GAINS, THESIS_NOISE_INTENSITY, LoopTensions, near_optimal_range, thesis_structure
from tensdrake.control.tuning_report import (
    PERTURBATIONS,
    Search,
    compare,
    make_law,
    perturbed_model,
    problem_of,
    report,
    robustness,
    trajectory_stroke_report,
    tune_law,
    with_nominal_normalisation,
)
from tensdrake.errors import TuningError
from tensdrake.model import Tensegrity
from tensdrake.systems.trajectory_source import ReferenceTrajectorySource
from tensdrake.trajectory import held_pose_note
from tensdrake.transforms import with_piezo_cables

from .equilibrium import settle
from .inverse_dynamics import InverseDynamics
from .linearization import STROKE_RATE_FILTER_C
from .plant_study import THESIS_TIMES, check_times, check_vibration_structure, read_plants
from .scenario import load_scenario, noise_rms, preset_names
from .simulation import structure_scenario
from .station import _reference_at, reference_tables
from .station_linearization import ctc_loop_plants
from .trajectory_loads import reference_motion, scenario_motion
from .vibration_plants import model_operating_point, operating_point, vibration_plant

HOLDS = ("dynamics", "statics", "model")
METHODS = ("nelder-mead", "nlopt")
TRAJECTORY_STEP_S = 0.004    # the tension history's sample period (the stroke peak moves 0.6 % from 2 ms)


@dataclass(frozen=True)
class TuningStudy:
    """Every setting of a tuning study (the fields of ``tensdrake tune``, by the same names)."""
    plant: str = "pa1"                  # pa1: with base excitation w2; pa2: without
    law: str = "single"                 # single, multi, dvf, ppf, central
    with_highpass: bool = False         # the force sensor's high-pass in front of the law
    highpass_hz: float = 5.0
    as_thesis: bool = False             # the thesis's search (stability not required)
    method: str = "nelder-mead"
    starts: int = 4
    gain_margin: float = 2.0
    stroke_limit_um: float | None = None        # 3 x RMS stroke under Table 19's noise
    trajectory_stroke_um: float | None = None   # the stroke along the motion
    loop_tensions: str | None = None    # a run's timeseries.npz for the trajectory stroke (else inverse dynamics)
    with_ctc: bool = False              # the loop linearised inside the closed CTC (the station)
    times: tuple[float, ...] = THESIS_TIMES
    hold: str = "dynamics"              # dynamics, statics, or model (its home, times ignored)
    piezo_cables: tuple[int, ...] = ()  # the piezo stacks moved to these cables, home tensions kept
    plants: str | None = None           # a plant file (write_plants) instead of linearising
    plot: str | None = None             # a folder for the figures
    robustness: bool = False            # the tuned law on plants with stiffness and masses +-20 %
    compare: bool = False               # every law side by side
    body: str = ""                      # the plant's disturbed and performance body ("": the top platform)
    scenario: str | None = None         # a scenario file whose motion gives the operating points (else ch. 8's)
    filtered_rates: bool = False        # every cable's length rate through c s / (s + c) (the author's plants)

    @property
    def search(self) -> Search:
        return Search(self.method, self.starts, self.gain_margin, self.stroke_limit_um, self.trajectory_stroke_um)


def check_study(st: TuningStudy) -> None:
    """One line naming the first setting that cannot be used (before any plant is linearised)."""
    registry.family(st.law)        # a tuner's name, or a loop law's
    if st.method not in METHODS:
        raise TuningError(f"method {st.method!r}: use one of {', '.join(METHODS)}")
    if st.hold not in HOLDS:
        raise TuningError(f"hold {st.hold!r}: use one of {', '.join(HOLDS)}")
    if isinstance(st.starts, bool) or not isinstance(st.starts, (int, np.integer)) or st.starts < 1:
        raise TuningError(f"starts: need at least 1 start, got {st.starts}")
    if not (checks.number(st.gain_margin, "gain_margin", TuningError) >= 1.0):
        raise TuningError(f"gain_margin: a factor >= 1, got {st.gain_margin}")
    checks.positive(st.highpass_hz, "highpass_hz (the high-pass corner frequency, Hz)", TuningError)
    if st.stroke_limit_um is not None:
        checks.positive(st.stroke_limit_um, "stroke_limit_um", TuningError)
        if st.as_thesis or st.method == "nlopt" or st.law == "central":
            raise TuningError("stroke_limit_um: applies to the default search (not the thesis's search, nlopt or "
                              "the central LQ)")
    if st.trajectory_stroke_um is not None:
        checks.positive(st.trajectory_stroke_um, "trajectory_stroke_um", TuningError)
        if st.as_thesis or st.method == "nlopt" or st.law == "central" or st.compare:
            raise TuningError("trajectory_stroke_um: applies to the default search of one law (not the thesis's "
                              "search, nlopt, the central LQ or the comparison)")
    if st.loop_tensions and st.trajectory_stroke_um is None:
        raise TuningError("loop_tensions: give the stroke limit along the motion too (trajectory_stroke_um)")
    if st.method == "nlopt" and st.law in ("ppf", "central"):
        raise TuningError(f"method nlopt: runs on the gains of single, multi and dvf, not on {st.law}")
    if st.as_thesis and st.law not in ("single", "multi"):
        raise TuningError("as_thesis: the thesis tuned single- and multi-gain IFF only")
    if st.filtered_rates and st.with_ctc:
        raise TuningError("filtered_rates: the CTC-closed plants are linearised with the exact rates; give one or "
                          "the other")
    if st.piezo_cables and st.plants:
        raise TuningError("piezo_cables: the plants of a plant file are already linearised; give one or the other")


def tuning_problem(model: Tensegrity, variant: str = "pa1", times=THESIS_TIMES, hold: str = "dynamics",
                   with_ctc: bool = False, plants_file: str | None = None, body: str = "", motion=None,
                   ctc_scenario=None, filtered_rates: bool = False):
    """The tuning problem (and its description): the vibration plants of ``model`` linearised now (at
    ``times`` along the motion, moving with it or at rest; or at the model's home with ``hold`` model;
    or inside the closed CTC with ``with_ctc``), or read from ``plants_file``. ``body``: the plant's
    disturbed and performance body (default the top platform); ``motion``: the motion the operating
    points lie on (default the chapter-8 motion); ``filtered_rates``: every cable's length rate through
    c s / (s + c), c = 1e4 rad/s (the author's linearisation models)."""
    c = STROKE_RATE_FILTER_C if filtered_rates else None
    check_vibration_structure(model, body or None)
    if with_ctc and (variant != "pa2" or plants_file):
        raise TuningError("with_ctc: the CTC-closed plant has the top wrench as disturbance, not the base: use "
                          "plant pa2, without a plant file")
    if with_ctc:
        times = check_times(times)
        plants, st = ctc_loop_plants(times, scenario=ctc_scenario, model=model)
        rest = [st.rest_lengths] * len(times)
        hold = "CTC closed (thesis station, continuous), at the reference state"
    elif plants_file:
        plants, times, rest = read_plants(plants_file, variant, filtered_rates)
        hold = "from file"
    elif hold == "model":
        op = model_operating_point(model)
        plants, times, rest = ([vibration_plant(model, op, variant, body or None, length_rate_filter_c=c)], [0.0],
                               [op.rest_lengths])
    else:
        motion = motion or reference_motion(model)   # the ch. 8 motion from this structure's home
        times = check_times(times)
        ops = [operating_point(model, t, motion, hold) for t in times]
        plants = [vibration_plant(model, op, variant, body or None, length_rate_filter_c=c) for op in ops]
        rest = [op.rest_lengths for op in ops]
        problem, info = problem_of(model, plants, times, rest, variant, hold)
        # an operating time outside the motion is its held start or end pose, at rest: said, not hidden
        return problem, {**info, "length_rate_filter_c_rad_s": c,
                         "warnings": [n for t in times if (n := held_pose_note(motion.trajectory, t))]}
    problem, info = problem_of(model, plants, times, rest, variant, hold)
    return problem, {**info, "length_rate_filter_c_rad_s": c}


def motion_times(motion) -> tuple[float, ...]:
    """The operating times a motion of one's own is tuned at by default: its start and quarter periods
    over its first cycle (Table 16's pattern for the thesis's)."""
    tr = motion.trajectory
    return tuple(float(tr.t0 + k * tr.period / 4) for k in range(5))


def reference_loop_tensions(model: Tensegrity, cables, step: float = TRAJECTORY_STEP_S, scenario=None) -> LoopTensions:
    """The loop cables' tensions along the reference the station's CTC follows (its tables), by inverse
    dynamics (minimum-norm tensions; unique for the thesis manipulator): what perfect tracking asks."""
    names = [c.name for c in model.cables]
    idx = [names.index(c) for c in cables]
    # the reference the station's CTC follows: the scenario's motion, the ch. 8 motion without one
    amplitude, config = (scenario.ctc.amplitude, scenario.motion) if scenario is not None else (1.0, None)
    tables = reference_tables(model, amplitude, config)
    at = _reference_at(ReferenceTrajectorySource(tables=tables))
    inv = InverseDynamics(model)
    tr = tables.motion.trajectory
    end = tr.t_end if tr.t_end is not None else tr.t0 + tr.period
    times = np.arange(0.0, end + 0.5 * step, step)
    F = np.array([inv.tensions(*at(t))[idx] for t in tqdm(times, desc="loop tensions along the reference",
                                                           unit="t", file=sys.stderr, disable=None)])
    return LoopTensions(times, F, list(cables), "inverse dynamics along the reference")


def read_run_tensions(path, model: Tensegrity):
    """(t, tensions) of a run's timeseries.npz (a simulation's, its CTC's own tracking included)."""
    d = documents.read_npz(path, "loop tensions", ("t", "tensions"), "the timeseries.npz of `tensdrake simulate`")
    t, T = np.asarray(d["t"], float), np.asarray(d["tensions"], float)
    n = len(model.cables)
    if T.ndim != 2 or T.shape[1] != n:
        raise TuningError(f"loop tensions {path}: {T.shape[1] if T.ndim == 2 else '?'} cables, {model.name} has {n}")
    return t, T


def run_loop_tensions(run, path, model: Tensegrity, cables) -> LoopTensions:
    """The loop cables' tensions of a run (``run``: :func:`read_run_tensions` of ``path``)."""
    names = [c.name for c in model.cables]
    t, T = run
    return LoopTensions(t, T[:, [names.index(c) for c in cables]], list(cables), f"run {path}")


def perturbed_problems(model: Tensegrity, nominal, study: TuningStudy) -> list:
    """``(label, problem)`` of the structure with the cables' stiffness or the masses +-20 %
    (:data:`~tensdrake.control.tuning_report.PERTURBATIONS`), at the nominal problem's operating times
    (a plant file's plants are linearised again, moving with the motion); the laws keep the nominal
    normalisation."""
    out = []
    for label, stiffness, mass in PERTURBATIONS:
        changed = perturbed_model(model, stiffness, mass)
        if study.hold == "model" and not study.plants:
            # held by its own rest lengths: the perturbed structure at its own equilibrium (heavier or lighter
            # bodies sag or rise a little under the same prestress)
            changed = settle(changed).model
        p, _ = tuning_problem(changed, study.plant, nominal.times_s, study.hold if not study.plants else "dynamics",
                              study.with_ctc, body=study.body,
                              motion=study_motion(changed, study.scenario) if study.hold != "model" else None,
                              filtered_rates=study.filtered_rates)
        out.append((label, with_nominal_normalisation(p, nominal)))
    return out


def scenario_intensity(scenario: str | None) -> dict | None:
    """The white-noise intensity on w of a scenario with a top-wrench noise (its power, N^2 s per channel;
    the base's, or Table 19's), None otherwise (then Table 19's is used)."""
    if not scenario:
        return None
    s = load_scenario(scenario)
    if s.top_wrench.noise is None:
        return None
    base = s.base_motion.noise
    return {"w1": float(max(s.top_wrench.noise.power)),
            "w2": float(max(base.power)) if base is not None else THESIS_NOISE_INTENSITY["w2"]}


def scenario_noise_rms(scenario: str) -> float:
    return noise_rms(load_scenario(scenario))


def study_motion(model: Tensegrity, scenario: str | None):
    """The motion of a scenario file (its ``motion`` section and amplitude), None without one."""
    return scenario_motion(model, scenario) if scenario else None


def run_study(model: Tensegrity, study: TuningStudy) -> dict:
    """The study's figures (JSON-ready): one tuned law (:func:`~tensdrake.control.tuning_report.report`)
    or the comparison of every law (``study.compare``), the settings that produced them, the plots'
    paths."""
    check_study(study)
    start = time.perf_counter()
    if study.piezo_cables:
        model = with_piezo_cables(model, list(study.piezo_cables))
    run_tensions = read_run_tensions(study.loop_tensions, model) if study.loop_tensions else None  # before any work
    motion = study_motion(model, study.scenario) if study.hold != "model" and not study.plants else None
    times = motion_times(motion) if motion is not None and tuple(study.times) == THESIS_TIMES else study.times
    own = load_scenario(study.scenario) if study.scenario else None
    problem, plant_info = tuning_problem(model, study.plant, times, study.hold, study.with_ctc, study.plants,
                                         study.body, motion, own, filtered_rates=study.filtered_rates)
    problem.intensity = scenario_intensity(study.scenario)
    if problem.intensity is not None:
        plant_info["noise"] = (f"the scenario's top-wrench noise, {problem.intensity['w1']:.3g} N^2 s per channel "
                               f"({scenario_noise_rms(study.scenario):.3g} N rms at its sample time)")
    thesis = model.name == THESIS_STRUCTURE     # the thesis figures are of its structure
    variants = perturbed_problems(model, problem, study) if study.robustness else None
    if study.compare:
        data = compare(problem, study.plant, study.search, study.with_highpass, study.highpass_hz, variants, thesis)
        data.update({"structure": model.name, "plant": study.plant, **plant_info,
                     "wall_s": time.perf_counter() - start})
        if study.plot:
            data["plots"] = [tuning_plots.compare_plot(problem, data, study.plant, study.highpass_hz, study.plot)]
        return data
    if study.as_thesis:      # the author's structure: F0 on y in front of the law, F1 on z
        problem, law = thesis_structure(problem, study.law, highpass=study.with_highpass, corner_hz=study.highpass_hz)
    else:
        law = make_law(problem, study.law, study.with_highpass, study.highpass_hz)
    history = None
    if study.trajectory_stroke_um is not None:
        history = (run_loop_tensions(run_tensions, study.loop_tensions, model, problem.cables) if study.loop_tensions
                   else reference_loop_tensions(model, problem.cables, scenario=own))
    result = tune_law(problem, law, study.search, study.as_thesis, history)
    data = report(problem, law, result, study.plant, thesis)
    if study.as_thesis and law.n_params == 1:
        ref = THESIS_GAINS[study.plant][law.name][0] if thesis and study.plant in THESIS_GAINS else None
        data["near_optimal_range"] = near_optimal_range(problem, law, reference_gain=ref)
    if history is not None:
        data["trajectory_stroke"] = trajectory_stroke_report(law, result, history, study.trajectory_stroke_um)
    if variants is not None:
        data["robustness"] = robustness(variants, law, result)
    data.update({"structure": model.name, "plant": study.plant, **plant_info, "wall_s": time.perf_counter() - start})
    # the loop cables' own piezo stacks: the range the RMS stroke is read against
    stacks = [c.piezo for c in model.cables if c.name in set(problem.cables) and c.piezo is not None]
    data["piezo_half_range_um"] = 1e6 * min(min(-p.stroke_min, p.stroke_max) for p in stacks) if stacks else None
    half, rms = data["piezo_half_range_um"], data.get("rms_stroke_um")
    if half and rms is not None and 3 * rms > half:       # 3 sigma: what --stroke-limit keeps within the range
        data.setdefault("warnings", []).append(
            f"3 x the tuned law's RMS stroke under {'the scenario' if problem.intensity else 'Table 19'}'s noise "
            f"({3 * rms:.3g} um) exceeds the piezo's range (+-{half:.3g} um): its strokes will saturate in a run; "
            f"--stroke-limit {half:g} tunes within the range")
    if study.plot:
        data["plots"] = tuning_plots.plots(problem, law, result, study.plant, study.plot, thesis)
    return data


def tuned_scenario(structure: str, model: Tensegrity, study: TuningStudy, data: dict) -> tuple:
    """A station scenario that runs the law a study tuned: the preset that runs ``structure`` (else its
    own scenario: :func:`~tensdrake.diagrams.simulation.structure_scenario`), the CTC with the tuned
    loop law on the tuned cables (the piezo stacks moved there, if the study moved them), the gains the
    search returned, the force sensor's high-pass as the law was tuned (none without ``with_highpass``).

    Args:
        structure: The structure as the command line named it (catalog name or file).
        model: The structure.
        study: The settings of the study.
        data: What :func:`run_study` returned for it.

    Returns:
        (scenario, warnings): the scenario, and what a user should know before running it (an unstable
        tuned loop, a law tuned without the sensor's high-pass).

    Raises:
        TuningError: The search returned no gains, or the study compared every law.
    """
    if study.compare:
        raise TuningError("scenario_out: a scenario runs one law; tune one law (not compare)")
    if not data.get("feasible") or data.get("gains") is None:
        raise TuningError(f"scenario_out: the search returned no gains ({data.get('message')}): nothing to run")
    names = [c.name for c in model.cables]
    cables = [names.index(c) + 1 for c in data["active_cables"]]
    presets = [p for p in preset_names() if load_scenario(p).structure == structure]
    base = load_scenario("thesis" if "thesis" in presets else presets[0]) if presets else structure_scenario(structure, model)
    g = [float(x) for x in data["gains"]]
    law = registry.family(study.law)[0]
    loop = law.tuned_settings(law.config(cables=cables, gains=g), data)
    changes = {"controller": f"ctc+{law.name}", "loop": loop,
               "sensor": {"highpass_hz": float(study.highpass_hz) if study.with_highpass else 0.0},
               "note": f"tuned by tensdrake tune {structure} --plant {study.plant} --law {study.law}"
                       f"{' --with-highpass' if study.with_highpass else ''}: gains {', '.join(f'{x:.5g}' for x in g[:6])}"
                       f"{' ...' if len(g) > 6 else ''} {data['gain_units']}"}
    if study.piezo_cables:
        changes["piezo_cables"] = list(study.piezo_cables)
    scenario = base.with_(**changes)
    warnings = []
    if not data["stable_at_all_operating_points"]:
        warnings.append("the tuned loop is unstable at an operating point of the linear plants: the scenario will "
                        "likely leave the reference (the loss-of-equilibrium monitor stops it)")
    if not study.with_highpass and base.sensor.highpass_hz > 0:
        warnings.append(f"the law was tuned without the force sensor's high-pass: the scenario runs it so (sensor "
                        f"high-pass off, the {base.sensor.highpass_hz:g} Hz of the base scenario removed); tune with "
                        f"--with-highpass for the sensor as built")
    return scenario, warnings
