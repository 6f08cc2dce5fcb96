"""The response table of thesis ch. 6: task-space motion of the S3 simplex for a 20 mm contraction of
each cable, from the nonlinear nodal statics (:func:`tensdrake.fem.static_equilibrium`), and the
readings of the chapter that decide how it is computed.

Task coordinates (ch. 6, Figure 35): the base frame has its XY plane in the constraint plane (nodes
11, 21, 31) and X parallel to node 11 -> node 21; the task frame is built the same way on the top
nodes 12, 22, 32. The six task DOF are the rotation of the task frame relative to the base frame
(x-tilt, y-tilt, z-rotation, degrees) and the offset of its origin in base axes (x-shear, y-shear,
z-extension, mm), each as the change from the unloaded simplex.

What the chapter leaves open is a named option (:data:`READINGS`, defaults first):

* ``contraction``: 20 mm as the chapter says; 40, 80 and 100 mm test whether the table's amplitudes
  belong to a larger contraction (they do: see notebooks/ch6_s3_simplex.ipynb and docs/guide/placement.md).
* ``actuation``: ``"rest-length"`` shortens the cable's rest length by the contraction (the cable
  stretches, the structure gives); ``"length"`` imposes the cable's length (a bar of the shortened
  length replaces it: the kinematic limit of an infinitely stiff actuator).
* ``bilateral``: tension-only cables (default) or cables that may push (the thesis's own model).
* ``stiffness_factor``: the cable specific stiffness relative to the catalog's 140 kN.
* ``strut_force``: the prestress (the author's rest-length rows for 1, 10, 100, 1000 N strut force).
* ``origin``: frame origins at the triangle centroids, or at the first strut's nodes (11 and 12).
* ``shear_axes``: x-shear along base X (default) or the two shears swapped (``"swapped"``).
* ``angles``: the Euler sequence of R_base^T R_task: scipy's ``"XYZ"`` (intrinsic x-y-z, default),
  ``"xyz"`` (extrinsic, easily taken for the intrinsic sequence), ``"ZYX"``, ``"zyx"``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import catalog, documents, fem
from ..model import ModelError, Tensegrity
from ..sweep import run_sweep

TASK_DOFS = ("xtilt", "ytilt", "zrot", "xshear", "yshear", "zext")
DOF_LABELS = ("x-tilt (deg)", "y-tilt (deg)", "z-rot (deg)", "x-shear (mm)", "y-shear (mm)", "z-ext (mm)")
CONTRACTION = 0.020   # m (ch. 6: "single cable contractions of 20 mm")
BOTTOM, TOP = ("11", "21", "31"), ("12", "22", "32")
READINGS = {
    "contraction": (0.020, 0.040, 0.080, 0.100),
    "actuation": ("rest-length", "length"),
    "bilateral": (False, True),
    "stiffness_factor": (1.0, 0.1, 10.0),
    "strut_force": (100.0, 1.0, 10.0, 1000.0),
    "origin": ("centroid", "node"),
    "shear_axes": ("base", "swapped"),
    "angles": ("XYZ", "xyz", "ZYX", "zyx"),
}
STATICS_KEYS = ("contraction", "actuation", "bilateral", "stiffness_factor", "strut_force")
LENGTH_BAR_FACTOR = 1e4   # "length": the replacing bar is this much stiffer than the cable was


@dataclass
class ResponseTable:
    """r_ji: response of task DOF i to a contraction of cable j (rows cables, columns TASK_DOFS;
    degrees and mm). ``settings`` says how it was obtained.

    Args:
        values: the responses, (n_cables, 6), deg (tilts, rotation) and mm (shears, extension).
        cables: the cables' labels, one per row.
        source: where the table comes from.
        settings: how it was obtained (the reading).

    Raises:
        ModelError: a shape that does not match, or a value that is not finite.
    """
    values: np.ndarray
    cables: list[str]
    source: str
    settings: dict = field(default_factory=dict)

    def __post_init__(self):
        self.values = np.asarray(self.values, dtype=float)
        if self.values.ndim != 2 or self.values.shape[1] != len(TASK_DOFS) or self.values.shape[0] != len(self.cables):
            raise ModelError(f"response table: need one row of {len(TASK_DOFS)} responses ({', '.join(TASK_DOFS)}) "
                             f"per cable (got {self.values.shape} for {len(self.cables)} cables)")
        if not np.all(np.isfinite(self.values)):
            raise ModelError("response table: responses must be finite numbers")

    def as_dict(self) -> dict:
        """The table as plain JSON values.

        Returns:
            ``columns``, ``units``, ``rows`` (label then the six responses), ``source`` and ``settings``.
        """
        return {"columns": ["cable", *TASK_DOFS], "units": "deg (tilts, rotation), mm (shears, extension)",
                "rows": [[c, *map(float, r)] for c, r in zip(self.cables, self.values)], "source": self.source,
                "settings": self.settings}

    def to_csv(self, path) -> None:
        """Write the table as CSV (header ``cable,xtilt,...,zext``; the form :func:`read_csv` reads).

        Args:
            path: the file to write.
        """
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["cable", *TASK_DOFS])
            for c, r in zip(self.cables, self.values):
                w.writerow([c, *(repr(float(v)) for v in r)])


def thesis_table() -> ResponseTable:
    """The author's table (reference ``s3_simplex.json``, Figure 36 unsorted), cables C1..C12.

    Returns:
        The :class:`ResponseTable`.

    Raises:
        ModelError: the reference data has other columns.
    """
    ref = catalog.reference("s3_simplex")["response_table_20mm_contraction"]
    if ref["columns"] != ["cable", *TASK_DOFS]:
        raise ModelError(f"reference response table has columns {ref['columns']}")
    rows = np.array(ref["rows"], dtype=float)
    return ResponseTable(rows[:, 1:], [f"C{int(c)}" for c in rows[:, 0]], "thesis (author's Simulink table)")


def read_csv(path) -> ResponseTable:
    """A user's table: a header ``cable,xtilt,ytilt,zrot,xshear,yshear,zext`` and one row per cable
    (cable label or 1-based number; degrees and mm).

    Args:
        path: the CSV file.

    Returns:
        The :class:`ResponseTable` (numbered cables labelled ``C<number>``).

    Raises:
        ModelError: the file is missing or unreadable, empty, has another header, a row of the wrong
            length or a value that is not a number, or a cable twice.
    """
    p = Path(path)
    text = documents.read_text(p, "response table", "a CSV file")     # missing, a folder, binary: one line
    rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r and any(x.strip() for x in r)]
    if not rows:
        raise ModelError(f"response table {str(p)!r} is empty")
    head = [h.strip().lower() for h in rows[0]]
    if head != ["cable", *TASK_DOFS]:
        raise ModelError(f"response table {str(p)!r}: the header must be 'cable,{','.join(TASK_DOFS)}' (got {','.join(rows[0])})")
    cables, values = [], []
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(head):
            raise ModelError(f"response table {str(p)!r}, line {k}: {len(r)} fields, expected {len(head)}")
        try:
            values.append([float(x) for x in r[1:]])
        except ValueError:
            raise ModelError(f"response table {str(p)!r}, line {k}: responses must be numbers (got {r[1:]})") from None
        label = r[0].strip()
        cables.append(f"C{label}" if label.isdigit() else label)
    if len(set(cables)) != len(cables):
        raise ModelError(f"response table {str(p)!r}: a cable appears twice")
    return ResponseTable(np.array(values), cables, f"file {p}")


# --------------------------------------------------------------------------------------------------
# Task coordinates
# --------------------------------------------------------------------------------------------------

def _frame(x: np.ndarray, idx: dict, nodes, origin: str):
    a, b, c = (x[idx[k]] for k in nodes)
    X = (b - a) / np.linalg.norm(b - a)
    Z = np.cross(b - a, c - a)
    Z /= np.linalg.norm(Z)
    R = np.column_stack([X, np.cross(Z, X), Z])
    o = (a + b + c) / 3.0 if origin == "centroid" else a
    return R, o


def task_coordinates(model: Tensegrity, x: np.ndarray, origin: str = "centroid", angles: str = "XYZ",
                     shear_axes: str = "base") -> np.ndarray:
    """[x-tilt, y-tilt, z-rot (deg), x-shear, y-shear, z-ext (mm)] of the task frame in the base frame.

    Args:
        model: the S3 simplex (its node names 11, 21, 31, 12, 22, 32).
        x: the node positions, (n_nodes, 3), m.
        origin: ``centroid`` or ``node`` (module docstring's readings).
        angles: the Euler sequence, ``XYZ``, ``xyz``, ``ZYX`` or ``zyx``.
        shear_axes: ``base`` or ``swapped``.

    Returns:
        The six task coordinates (not yet relative to the unloaded simplex).

    Raises:
        ModelError: a node missing or a reading not among the options.
    """
    idx = model._node_index()
    missing = [k for k in BOTTOM + TOP if k not in idx]
    if missing:
        raise ModelError(f"{model.name}: task coordinates need the S3 node names {', '.join(BOTTOM + TOP)} "
                         f"(missing {', '.join(missing)})")
    for key, val in (("origin", origin), ("angles", angles), ("shear_axes", shear_axes)):
        if val not in READINGS[key]:
            raise ModelError(f"{key} must be one of {READINGS[key]} (got {val!r})")
    Rb, ob = _frame(x, idx, BOTTOM, origin)
    Rt, ot = _frame(x, idx, TOP, origin)
    ang = Rotation.from_matrix(Rb.T @ Rt).as_euler(angles, degrees=True)
    if angles[0] in "Zz":   # sequences starting at z: report as (x, y, z) all the same
        ang = ang[::-1]
    d = 1e3 * Rb.T @ (ot - ob)
    if shear_axes == "swapped":
        d = d[[1, 0, 2]]
    return np.r_[ang, d]


# --------------------------------------------------------------------------------------------------
# The computed table
# --------------------------------------------------------------------------------------------------

def _model(strut_force: float, stiffness_factor: float) -> Tensegrity:
    model = catalog.s3_simplex(strut_force=strut_force)
    if stiffness_factor != 1.0:
        if not stiffness_factor > 0:
            raise ModelError(f"stiffness_factor must be positive (got {stiffness_factor})")
        cables = tuple(dataclasses.replace(c, specific_stiffness=c.specific_stiffness * stiffness_factor)
                       for c in model.cables)
        model = dataclasses.replace(model, cables=cables)
    return model


def contracted_positions(model: Tensegrity, j: int, contraction: float = CONTRACTION,
                         actuation: str = "rest-length", bilateral: bool = False) -> np.ndarray:
    """Node positions of the equilibrium with cable j (0-based) contracted.

    Args:
        model: the structure.
        j: the contracted cable, 0-based.
        contraction: m.
        actuation: ``rest-length`` or ``length`` (module docstring).
        bilateral: cables may push.

    Returns:
        The positions, (n_nodes, 3), m.

    Raises:
        ModelError: an unknown actuation.
    """
    if actuation not in READINGS["actuation"]:
        raise ModelError(f"actuation must be one of {READINGS['actuation']} (got {actuation!r})")
    L0 = np.array([c.rest_length for c in model.cables], float)
    if actuation == "rest-length":
        L = L0.copy()
        L[j] -= contraction
        return fem.static_equilibrium(model, rest_lengths=L, bilateral=bilateral).positions
    cable = model.cables[j]
    length = float(model.cable_lengths()[j])
    others = tuple(c for i, c in enumerate(model.cables) if i != j)
    reduced = dataclasses.replace(model, cables=others)
    bar = fem.Bar(f"{cable.name}-held", cable.nodes, LENGTH_BAR_FACTOR * cable.specific_stiffness / length,
                  length - contraction)
    return fem.static_equilibrium(reduced, bilateral=bilateral, extra=(bar,)).positions


def s3_responses(contraction: float = CONTRACTION, actuation: str = "rest-length", bilateral: bool = False,
                 stiffness_factor: float = 1.0, strut_force: float = 100.0, origin: str = "centroid",
                 angles: str = "XYZ", shear_axes: str = "base") -> ResponseTable:
    """The computed response table (module docstring), one nonlinear static solve per cable.

    Args:
        contraction: each cable's contraction, m, in (0, 0.2).
        actuation: ``rest-length`` or ``length``.
        bilateral: cables may push.
        stiffness_factor: the cables' specific stiffness relative to the catalog's.
        strut_force: the prestress's strut force, N.
        origin: ``centroid`` or ``node``.
        angles: the Euler sequence, ``XYZ``, ``xyz``, ``ZYX`` or ``zyx``.
        shear_axes: ``base`` or ``swapped``.

    Returns:
        The :class:`ResponseTable`.

    Raises:
        ModelError: a setting out of range.
    """
    if not 0 < contraction < 0.2:
        raise ModelError(f"contraction must lie in (0, 0.2) m (got {contraction})")
    model = _model(strut_force, stiffness_factor)
    positions = [contracted_positions(model, j, contraction, actuation, bilateral) for j in range(len(model.cables))]
    return table_from_positions(model, positions, origin, angles, shear_axes,
                                dict(contraction_m=contraction, actuation=actuation, bilateral=bilateral,
                                     stiffness_factor=stiffness_factor, strut_force_N=strut_force))


def table_from_positions(model, positions, origin="centroid", angles="XYZ", shear_axes="base", settings=None):
    """The response table from the contracted equilibria, relative to the unloaded simplex.

    Args:
        model: the S3 simplex.
        positions: the node positions with each cable contracted, one (n_nodes, 3) array per cable, m.
        origin: ``centroid`` or ``node``.
        angles: the Euler sequence.
        shear_axes: ``base`` or ``swapped``.
        settings: the statics reading, kept in the table.

    Returns:
        The :class:`ResponseTable`.
    """
    x0 = fem.static_equilibrium(model).positions     # the unloaded simplex, same solver
    ref = task_coordinates(model, x0, origin, angles, shear_axes)
    values = np.array([task_coordinates(model, x, origin, angles, shear_axes) - ref for x in positions])
    s = dict(settings or {})
    s.update(origin=origin, angles=angles, shear_axes=shear_axes)
    return ResponseTable(values, [c.name for c in model.cables], "computed (tensdrake nodal statics)", s)


# --------------------------------------------------------------------------------------------------
# How close a reading comes to the thesis's table
# --------------------------------------------------------------------------------------------------

def compare(ours: ResponseTable, reference: ResponseTable) -> dict:
    """Per task DOF: Pearson correlation, RMS amplitude ratio (ours / reference), share of equal signs.

    Args:
        ours: a table.
        reference: the table compared with (same cables).

    Returns:
        DOF name -> ``correlation``, ``amplitude_ratio``, ``sign_agreement``.

    Raises:
        ModelError: the tables list other cables.
    """
    if ours.cables != reference.cables:
        raise ModelError(f"tables list different cables ({ours.cables} vs {reference.cables})")
    out = {}
    for i, d in enumerate(TASK_DOFS):
        a, b = ours.values[:, i], reference.values[:, i]
        r = float(np.corrcoef(a, b)[0, 1]) if a.std() > 0 and b.std() > 0 else float("nan")
        out[d] = {"correlation": r, "amplitude_ratio": float(np.sqrt(np.mean(a ** 2) / np.mean(b ** 2))),
                  "sign_agreement": float(np.mean(np.sign(a) == np.sign(b)))}
    return out


def statics_positions(settings: dict) -> list[np.ndarray]:
    """The contracted equilibria for one statics reading (a sweep task: picklable in and out).

    Args:
        settings: ``strut_force``, ``stiffness_factor``, ``contraction``, ``actuation``, ``bilateral``.

    Returns:
        The node positions with each cable contracted, one (n_nodes, 3) array per cable, m.
    """
    model = _model(settings["strut_force"], settings["stiffness_factor"])
    return [contracted_positions(model, j, settings["contraction"], settings["actuation"], settings["bilateral"])
            for j in range(len(model.cables))]


def investigate(levels: dict | None = None, full: bool = True, sweep_kwargs: dict | None = None) -> dict:
    """Score readings against the thesis's table: each reading varied alone from the default (every
    level in ``levels``, default :data:`READINGS`), and with ``full`` every combination (the best is
    returned). Returns {"default": ..., "one_at_a_time": [...], "best": ...}; each entry has the
    reading, per-DOF scores (:func:`compare`), their mean correlation and the table.

    The static solves (one per distinct statics reading) run through :func:`tensdrake.sweep.run_sweep`
    with ``sweep_kwargs`` (e.g. ``{"max_workers": 2}`` or ``{"executor": SerialExecutor()}``).

    Args:
        levels: reading -> the levels to try (None: every level of :data:`READINGS`; a reading left out
            stays at its default).
        full: also score every combination.
        sweep_kwargs: passed to :func:`tensdrake.sweep.run_sweep`.

    Returns:
        ``default``, ``one_at_a_time`` (with ``varied``) and ``best`` (None without ``full``).
    """

    levels = {k: tuple(levels.get(k, (v[0],))) if levels is not None else v for k, v in READINGS.items()}
    default = {k: v[0] for k, v in READINGS.items()}
    thesis = thesis_table()
    one_readings = [dict(default)] + [dict(default, **{k: v}) for k, vals in levels.items() for v in vals
                                      if v != default[k]]
    if full:
        every = [dict(zip(READINGS, combo)) for combo in itertools.product(*levels.values())]
    else:
        every = []
    statics = list(dict.fromkeys(tuple(r[k] for k in STATICS_KEYS) for r in one_readings + every))
    kw = {"progress": False}
    kw.update(sweep_kwargs or {})
    solved = dict(zip(statics, run_sweep(statics_positions, [dict(zip(STATICS_KEYS, s)) for s in statics], **kw)))

    def score(reading: dict) -> dict:
        model = _model(reading["strut_force"], reading["stiffness_factor"])
        tab = table_from_positions(model, solved[tuple(reading[k] for k in STATICS_KEYS)], reading["origin"],
                                   reading["angles"], reading["shear_axes"], {k: reading[k] for k in STATICS_KEYS})
        cmp_ = compare(tab, thesis)
        return {"reading": dict(reading), "per_dof": cmp_,
                "mean_correlation": float(np.nanmean([v["correlation"] for v in cmp_.values()])), "table": tab}

    one = []
    for r in one_readings[1:]:
        varied = next(k for k in READINGS if r[k] != default[k])
        one.append({"varied": varied, **score(r)})
    best = max((score(r) for r in every), key=lambda d: d["mean_correlation"]) if every else None
    return {"default": score(default), "one_at_a_time": one, "best": best}
