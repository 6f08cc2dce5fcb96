"""Actuator and sensor placement (thesis ch. 6 and 7.4), solved exactly.

* ch. 6, large motions: :mod:`.responses` (the S3 response table from tensdrake's statics, the
  thesis's table, a user's CSV, and the readings of the chapter), :mod:`.sensitivity` (the balanced
  sensitivity S = c^T Q c, eqs. 6.1-6.6).
* ch. 7.4, vibration: :mod:`.gramian` (DEGC, DEGO and the balanced criterion over operating points,
  basis-free for repeated modes), :mod:`.operating_points` (the tower driven along the spiral),
  :mod:`.hankel` (the balanced criterion from the exact Gramians' Hankel singular values).
* solvers on one interface (a placement vector c with ||c||_1 = n): :mod:`.milp` (exact, with a proof
  of optimality), :mod:`.heuristic` (local search, enumeration), :mod:`.ga` (the thesis's Table 13 GA).
* :mod:`.study` (every n, with the figures of Figs. 37, 44-47) and :mod:`.plots`.

:func:`vibration_operating_points` and :func:`sensitivity_table` choose the data the command line uses.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import fem
from ..model import ModelError, Tensegrity
from ..statics import ground_cables
from . import operating_points as opm
from .gramian import ModalData, modal_data
from .responses import ResponseTable, read_csv, s3_responses, thesis_table


def vibration_operating_points(model: Tensegrity, ops: int | None = None, op_model: str = "plate",
                               bilateral: bool = False, zeta=0.01) -> tuple[list[ModalData], dict]:
    """The operating points a vibration criterion is taken over, and notes on them.

    The ch. 7 tower (catalog ``tower``): ``ops`` = K >= 1 equilibria along the spiral (K = 7, the
    default: the author's snapshots; otherwise K evenly spaced s in [0, 1]); ``ops = 0``: the FEM at the
    published geometry (not an equilibrium). Any other structure: its FEM at the model configuration
    (``ops`` None, 0 or 1).
    """

    if model.name == "tower":
        K = 7 if ops is None else int(ops)
        if K < 0:
            raise ModelError(f"--ops must be >= 0 (got {ops})")
        if K > 0:
            fr = None if K == 7 else np.linspace(0.0, 1.0, K)
            sp = opm.spiral_operating_points(fr, bilateral=bilateral)
            data = opm.operating_point_modal_data(sp, op_model, zeta=zeta)
            notes = {"operating_points": "tower driven along the spiral (nonlinear statics, top plate rigid, "
                                         "centre held)", "spiral_fractions": [float(s) for s in sp.fractions],
                     "op_model": op_model, "cable_law": "bilateral" if bilateral else "tension-only",
                     "op1_distance_from_published_m": sp.distance_from_published,
                     "published_geometry_residual_N": sp.published_residual,
                     "slack_cables": {d.label: list(d.inactive) for d in data}}
            return data, notes
    elif ops not in (None, 0, 1):
        raise ModelError(f"{model.name}: operating points along a trajectory are defined for the ch. 7 tower only "
                         f"(give --ops 1 or leave it out)")
    F = fem.assemble(model, bilateral=bilateral)
    residual = float(np.linalg.norm(fem.equilibrium_residual(F)))
    notes = {"operating_points": "the model configuration (one FEM)", "equilibrium_residual_N": residual,
             "cable_law": "bilateral" if bilateral else "tension-only", "slack_cables": list(F.slack)}
    if residual > 1e-6 * max(1.0, float(np.abs(F.force).max(initial=0.0))):
        notes["note"] = (f"the configuration is not a static equilibrium of the FEM (unbalanced force "
                         f"{residual:.3g} N); its linearisation is used as it is")
    return [modal_data(F, zeta=zeta)], notes


def sensitivity_table(model: Tensegrity, table: str = "computed") -> ResponseTable:
    """``computed`` (the S3 simplex's nonlinear statics), ``thesis`` (the author's table), or a CSV path."""
    names = [c.name for c in model.cables]
    if table == "computed":
        if model.name != "s3-simplex":
            raise ModelError(f"{model.name}: the response table is computed for the S3 simplex (ch. 6) only; "
                             f"give --table FILE with the responses of this structure")
        tab = s3_responses()
    elif table == "thesis":
        if model.name != "s3-simplex":
            raise ModelError(f"{model.name}: the thesis's response table belongs to the S3 simplex")
        tab = thesis_table()
    else:
        tab = read_csv(table)
    if tab.cables != names:
        raise ModelError(f"response table lists cables {', '.join(tab.cables)}; {model.name} has {', '.join(names)}")
    return tab


def without_fixed_cables(model: Tensegrity, ops: list[ModalData]) -> tuple[list[ModalData], dict[int, str]]:
    """The operating points without the cables no motion lengthens (both ends fixed to the ground, or on
    one body: :func:`tensdrake.statics.ground_cables`): such a cable can neither actuate nor sense, so a
    placement never takes it. Returns the data (candidates' cable numbers in ``numbers``) and
    {1-based cable: why} of those left out."""
    fixed = ground_cables(model)
    if not fixed:
        return ops, {}
    names = [c.name for c in model.cables]
    out = []
    for op in ops:
        numbers = list(op.numbers) or [names.index(c) + 1 for c in op.candidates]
        keep = [i for i, k in enumerate(numbers) if k not in fixed]
        out.append(replace(op, b=op.b[:, keep], gain=np.asarray(op.gain)[keep],
                           candidates=[op.candidates[i] for i in keep],
                           inactive=tuple(c for c in op.inactive if c in {op.candidates[i] for i in keep}),
                           numbers=tuple(numbers[i] for i in keep)))
    return out, fixed

