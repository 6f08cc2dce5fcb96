"""The placement study of ``tensdrake place``: the optimal actuator / sensor cables of a structure.

:class:`PlacementStudy` holds every setting as plain values; :func:`run_placement` gives one record per
size (``tensdrake.placement.study``): the balanced sensitivity of ch. 6 on a response table, or the
Gramian criteria of ch. 7.4 over the operating points, from the nodal FEM or, for a structure with a
free platform, from the multibody linearisation (``tensdrake.diagrams.placement_data``). ``iterate``
moves the piezo stacks to the choice and places again until the choice repeats; ``judge`` rates a given
placement; ``plot`` saves a figure.
"""

from __future__ import annotations

from dataclasses import dataclass

from tensdrake import placement
from tensdrake.errors import ModelError
from tensdrake.io import atomic_write
from tensdrake.model import Tensegrity
from tensdrake.placement import plots, sensitivity, study

from .placement_data import free_platforms, multibody_placement_data, self_consistent_placement

CRITERIA = ("sensitivity", "degc", "dego", "debi")
SOLVERS = ("exact", "ga", "brute")
MAX_ROUNDS = 8      # rounds of the self-consistent placement (iterate)


@dataclass(frozen=True)
class PlacementStudy:
    """Every setting of a placement (the options of ``tensdrake place``, by the same names)."""
    criterion: str = "degc"
    n: int | str = 6                    # cables to place, or "all" (every size)
    solver: str = "exact"               # exact (MILP with proof), ga (thesis Table 13), brute (enumeration)
    engine: str = "auto"                # exact solver: auto, bnb, highs, enumerate
    ops: int | None = None              # operating points (see tensdrake place --help)
    op_model: str = "plate"             # tower: plate or thesis
    multi_op: str = "text"              # several operating points: eq. 7.26 as printed, or "files"
    per_mode: bool = False              # the thesis's per-mode criterion (default: basis-free)
    bilateral: bool = False             # cables may push
    judge: tuple[int, ...] = ()         # rate this placement (1-based cable numbers)
    table: str = "computed"             # sensitivity: computed, thesis, or a CSV file
    seed: int = 0                       # GA seed
    time_limit: float | None = None     # exact solver: seconds
    workers: int | None = None          # vibration criteria: local processes
    scheduler: str | None = None        # vibration criteria: a dask.distributed scheduler address
    iterate: bool = False               # the self-consistent placement
    plot: str | None = None             # a figure file (PNG/PDF)


def check_placement(st: PlacementStudy) -> None:
    """One line naming the first setting that cannot be used."""
    if st.criterion not in CRITERIA:
        raise ModelError(f"criterion {st.criterion!r}: use one of {', '.join(CRITERIA)}")
    if st.solver not in SOLVERS:
        raise ModelError(f"solver {st.solver!r}: use one of {', '.join(SOLVERS)}")
    if st.n != "all" and (isinstance(st.n, bool) or not isinstance(st.n, int) or st.n < 1):
        raise ModelError(f"n must be a positive integer or 'all' (got {st.n!r})")
    if st.time_limit is not None and not st.time_limit > 0:
        raise ModelError(f"time limit must be positive (got {st.time_limit})")
    vibration = st.criterion != "sensitivity"
    if not vibration and (st.ops is not None or st.per_mode or st.multi_op != "text"):
        raise ModelError("operating points, the per-mode criterion and the multi-point rule belong to the "
                         "vibration criteria (degc, dego, debi)")
    if st.workers is not None and st.workers < 1:
        raise ModelError(f"workers must be >= 1 (got {st.workers})")
    if st.workers is not None and st.scheduler is not None:
        raise ModelError("give local workers or a scheduler, not both")
    if (st.workers or st.scheduler) and not vibration:
        raise ModelError("workers / a scheduler parallelise the vibration criteria (degc, dego, debi)")
    if st.judge and not vibration:
        raise ModelError("judging rates a placement by a vibration criterion (degc, dego, debi)")
    if st.iterate and (not vibration or st.n == "all"):
        raise ModelError("iterate re-places one size (n) with a vibration criterion (degc, dego, debi)")


def operating_points(model: Tensegrity, st: PlacementStudy):
    """The FEM's operating points, or for a free platform (which the nodal FEM refuses) the multibody
    linearisation (same M, K, J = dL/dtheta and gains): at the home a model's own rest lengths hold, or at
    poses of the motion held by inverse statics."""
    if not free_platforms(model):
        return placement.vibration_operating_points(model, st.ops, st.op_model, st.bilateral)
    if st.op_model != "plate":
        raise ModelError(f"{model.name}: the operating-point model (op_model) belongs to the ch. 7 tower")
    return multibody_placement_data(model, st.ops, st.bilateral)


def _iterate(model: Tensegrity, st: PlacementStudy, first, kw) -> dict:
    """Rounds of placement on the structure with the stacks moved to the last choice."""
    last = {}

    def place(data):
        # round 1 is the placement already solved on the model as it is
        res = first if not last else study.vibration_study(data, st.criterion, st.n, st.solver,
                                                           basis_free=not st.per_mode, multi_op=st.multi_op, **kw)
        last.update(res=res, data=data)
        return res["records"][0]["cable_numbers"], res["records"][0]
    rounds, status = self_consistent_placement(model, place, MAX_ROUNDS, st.ops, st.bilateral)
    names = [c.name for c in model.cables]
    res = dict(last["res"], data=last["data"])
    res["records"][0].update(
        self_consistent=status,
        iterations=[{"piezo_cables": [names[k - 1] for k in r["piezo_cables"]],
                     "cables": r["record"]["cables"], "cable_numbers": r["chosen"],
                     "objective": r["record"]["objective"]} for r in rounds])
    return res


def _plot(st: PlacementStudy, model: Tensegrity, records, positions, res) -> None:
    import matplotlib  # noqa: PLC0415 - matplotlib is heavy: loaded when a figure is drawn
    matplotlib.use("Agg")
    if st.n == "all":
        fig = (plots.sensitivity_figure(records) if res is None else
               plots.vibration_figure(res, f"{model.name}: {st.criterion.upper()} over {len(res['operating_points'])} "
                                           f"operating point(s)"))
    else:
        fig = plots.placement_figure(model, records, positions, f"{model.name}: best {st.criterion} placement")
    try:
        with atomic_write(st.plot, "wb") as f:     # complete or not at all
            fig.savefig(f, format=st.plot.rsplit(".", 1)[-1].lower(), dpi=120)
    except OSError as e:
        raise ModelError(f"plot {st.plot}: cannot write it ({e.strerror or e})") from None


def run_placement(model: Tensegrity, st: PlacementStudy):
    """The records of the placement: one per size (a list) with ``n`` all, else the one record."""
    check_placement(st)
    if st.iterate and not free_platforms(model):
        raise ModelError(f"iterate: {model.name} is placed by the nodal FEM, whose cables have no piezo stacks to "
                         f"move; it applies to a free-platform structure (the multibody route)")
    sweep = ({"max_workers": st.workers} if st.workers else {"scheduler": st.scheduler} if st.scheduler else None)
    kw = dict(seed=st.seed) if st.solver == "ga" else {}
    if st.solver == "exact":
        kw.update(engine=st.engine, time_limit=st.time_limit)
    settings = {"structure": model.name, "criterion": st.criterion, "solver": st.solver}
    res = None
    if st.criterion == "sensitivity":
        table = placement.sensitivity_table(model, st.table)
        obj = sensitivity.sensitivity_objective(table)
        if st.n != "all" and st.n > obj.n_vars:
            raise ModelError(f"n = {st.n}: {model.name} has {obj.n_vars} cables")
        records = study.sensitivity_study(obj, st.n, st.solver, **kw)
        settings.update(table=table.source, table_settings=table.settings, weights="Table 11")
        positions = None
        extra = {}
    else:
        ops, notes = operating_points(model, st)
        ops, fixed = placement.without_fixed_cables(model, ops)
        if fixed:
            notes = dict(notes, left_out={model.cables[k - 1].name: why for k, why in fixed.items()})
        N = len(ops[0].candidates)
        if st.n != "all" and st.n > N:
            raise ModelError(f"n = {st.n}: {model.name} has {N} cables" + (" that a motion lengthens" if fixed else ""))
        res = study.vibration_study(ops, st.criterion, st.n, st.solver, basis_free=not st.per_mode,
                                    multi_op=st.multi_op, sweep=sweep, **kw)
        if st.iterate:
            res = _iterate(model, st, res, kw)
            ops = res.pop("data")
        records = res["records"]
        settings.update(basis_free=not st.per_mode, multi_op=st.multi_op, **notes)
        if st.judge:
            judged = study.judge_placement(ops, st.criterion, list(st.judge), basis_free=not st.per_mode,
                                           multi_op=st.multi_op)
            for r in records:
                r["judged"] = judged
        extra = {k: res[k] for k in ("modes", "frequencies_Hz", "dropped_modes")}
        positions = ops[0].positions
    for r in records:
        r.update(settings)
        r.update(extra)
    if st.plot:
        _plot(st, model, records, positions, res)
    return records if st.n == "all" else records[0]
