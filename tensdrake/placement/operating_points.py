"""Operating points of the ch. 7 tower: the top plate driven along the growing spiral, from tensdrake's
own nonlinear statics, and the FEM linearised at each.

The author's Simscape run (reference ``tower_type2.json``, ``operating_points``) drives the centre of
the top plate along x = r_mid s cos(4 pi s), y = r_mid s sin(4 pi s), z = v1 + v2 for s = 0..1 (plate
rotations free) and takes 7 snapshots at s = 0, 1/3, 5/12, 1/2, 5/6, 11/12, 1. The snapshot node
coordinates were not published, so they are computed here: the catalog tower (rest lengths 0.9 x the
initial lengths, tension-only cables, elastic struts) with the top plate as a rigid triangle on
nodes 7, 8, 9 (three bars RIGID_STRUT_FACTOR x stiffer than the stiffest cable) whose centroid is
held on the spiral, solved quasi-statically by continuation in s (:func:`tensdrake.fem.static_equilibrium`).

The published (initial) geometry is not an equilibrium of this tower: the solve at s = 0 moves the
nodes (``SpiralOperatingPoints.distance_from_published``), and that equilibrium is operating point 1.
The author's run also had a parallel spring per cable and rest lengths 0.95 x length; the FEM of
ch. 7 (and the catalog) uses 0.9 x length without springs, which is what is solved here.

Each operating point's linear model (:func:`operating_point_modal_data`):

* ``model="plate"`` (default): what is linearised at the snapshot: the tower with the rigid plate
  (its mass lumped at nodes 7-9) and its centre held by the drive, every element's force taken from
  the equilibrium (15 DOF);
* ``model="thesis"``: the author's FEM, nodes 4-9 free without the plate (18 DOF), at the snapshot's
  node positions with the element forces the cable law gives there (not in equilibrium without the
  plate: the unbalanced force is reported).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .. import catalog, fem
from ..model import ModelError, Tensegrity
from .gramian import ModalData, modal_data_from_matrices

TOP = ("7", "8", "9")
OP_MODELS = ("plate", "thesis")
CONTINUATION_STEPS = 96   # steps in s over the two turns of the spiral (7.5 degrees each)


@dataclass
class SpiralOperatingPoints:
    """The tower's equilibria along the spiral (:func:`spiral_operating_points`).

    Args:
        model: the catalog tower.
        fractions: s of each snapshot, in [0, 1].
        centres: the prescribed plate centre at each snapshot, (K, 3), m.
        positions: the node positions at each snapshot, each (n_nodes, 3), m.
        solutions: the static solutions at the snapshots.
        plate_bars: the three stiff bars that make the top plate rigid.
        plate_mass: the plate's mass, kg (lumped at its three nodes in the ``plate`` model).
        distance_from_published: the largest node distance of operating point 1 from the published
            geometry, m.
        published_residual: the unbalanced force of the plate-less FEM at the published geometry, N.
        bilateral: cables that may push (the thesis's model) instead of tension-only.
    """
    model: Tensegrity
    fractions: np.ndarray            # s of each snapshot
    centres: np.ndarray              # (K, 3) prescribed plate centre
    positions: list[np.ndarray]      # node positions at each snapshot
    solutions: list[fem.StaticSolution]
    plate_bars: tuple[fem.Bar, ...]
    plate_mass: float
    distance_from_published: float   # max node distance (m) of operating point 1 from the published geometry
    published_residual: float        # unbalanced force (N) of the plate-less FEM at the published geometry
    bilateral: bool = False

    @property
    def labels(self) -> list[str]:
        """One label per snapshot, ``OP<k> (s=<fraction>)``."""
        return [f"OP{k + 1} (s={s:.3f})" for k, s in enumerate(self.fractions)]


def spiral_centre(s: float, par: dict) -> np.ndarray:
    """The plate centre the drive holds at spiral parameter s (module docstring).

    Args:
        s: the spiral parameter, 0..1 (two turns).
        par: the reference parameters, with ``r_mid``, ``v1`` and ``v2`` (m).

    Returns:
        The centre [x, y, z], m.
    """
    r = par["r_mid"]
    return np.array([r * s * np.cos(4 * np.pi * s), r * s * np.sin(4 * np.pi * s), par["v1"] + par["v2"]])


def _centroid_rows(model: Tensegrity) -> np.ndarray:
    idx = model._node_index()
    A = np.zeros((3, 3 * len(model.nodes)))
    for nd in TOP:
        A[:, 3 * idx[nd]:3 * idx[nd] + 3] = np.eye(3) / 3.0
    return A


def spiral_operating_points(fractions=None, steps: int = CONTINUATION_STEPS, bilateral: bool = False
                            ) -> SpiralOperatingPoints:
    """The tower's operating points along the spiral (module docstring); ``fractions`` default the author's 7.
    ``bilateral``: cables that may push (the thesis's model) instead of tension-only.

    Args:
        fractions: the spiral parameters s of the snapshots, in [0, 1] (None: the author's 7).
        steps: continuation steps over the whole spiral.
        bilateral: cables that may push instead of tension-only.

    Returns:
        The :class:`SpiralOperatingPoints`.

    Raises:
        ModelError: a fraction outside [0, 1].
    """
    ref = catalog.reference("tower_type2")
    par = ref["parameters"]
    fr = np.array(par["simscape_sim"]["sample_fractions"] if fractions is None else fractions, dtype=float)
    if fr.ndim != 1 or fr.size == 0 or np.any(fr < 0) or np.any(fr > 1):
        raise ModelError(f"spiral fractions must lie in [0, 1] (got {fractions!r})")
    model = catalog.tower()
    x = model.positions()
    idx = model._node_index()
    k_cable = max(c.specific_stiffness / c.rest_length for c in model.cables)
    bars = tuple(fem.Bar(f"plate{a}{b}", (a, b), fem.RIGID_STRUT_FACTOR * k_cable,
                         float(np.linalg.norm(x[idx[a]] - x[idx[b]]))) for a, b in (("7", "8"), ("8", "9"), ("9", "7")))
    side = bars[0].free_length
    plate_mass = par["strut_density"] * par["t_top"] * np.sqrt(3) / 4 * side ** 2
    A = _centroid_rows(model)
    published_residual = float(np.linalg.norm(fem.equilibrium_residual(fem.assemble(model))))
    # continuation: march s through the snapshots in order, no step longer than 1 / steps
    s_all = np.unique(np.r_[np.linspace(0.0, fr.max(), max(2, int(np.ceil(fr.max() * steps)) + 1)), fr])
    sols = {}
    for s in s_all:
        sol = fem.static_equilibrium(model, positions=x, extra=bars, prescribed=(A, spiral_centre(s, par)),
                                     bilateral=bilateral)
        x = sol.positions
        sols[float(s)] = sol
    chosen = [sols[float(s)] for s in fr]
    d0 = float(np.max(np.linalg.norm(sols[0.0].positions - model.positions(), axis=1))) if 0.0 in sols else float("nan")
    return SpiralOperatingPoints(model, fr, np.array([spiral_centre(s, par) for s in fr]),
                                 [c.positions for c in chosen], chosen, bars, float(plate_mass), d0, published_residual,
                                 bilateral)


def operating_point_modal_data(ops: SpiralOperatingPoints, model: str = "plate", zeta=0.01,
                               mass_model: str = "consistent") -> list[ModalData]:
    """The linear model at each operating point (module docstring), as placement data over the 15 cables.

    Args:
        ops: the operating points.
        model: ``plate`` (the rigid plate, its centre held; 15 DOF) or ``thesis`` (the author's FEM,
            18 DOF).
        zeta: the modal damping ratio(s).
        mass_model: the FEM's mass matrix, ``consistent`` or ``thesis`` (see :func:`tensdrake.fem.assemble`).

    Returns:
        One :class:`~tensdrake.placement.gramian.ModalData` per operating point.

    Raises:
        ModelError: an unknown model.
    """
    if model not in OP_MODELS:
        raise ModelError(f"operating-point model must be one of {OP_MODELS} (got {model!r})")
    out = []
    tower = ops.model
    idx = tower._node_index()
    for k, (x, sol) in enumerate(zip(ops.positions, ops.solutions)):
        masses = {nd: ops.plate_mass / 3.0 for nd in TOP} if model == "plate" else None
        F = fem.assemble(tower, positions=x, mass_model=mass_model, node_masses=masses, bilateral=ops.bilateral)
        T = F.basis
        PiH = T.T @ fem.nodal_equilibrium_matrix(x, F.nodes)
        cables = [F.element_index(c) for c in F.cable_names]
        M, K, J = F.M, F.K, PiH[:, cables]
        if model == "plate":
            Kp = np.zeros((3 * len(tower.nodes),) * 2)
            for bar in ops.plate_bars:
                e = sol.names.index(bar.name)
                a, b = idx[bar.nodes[0]], idx[bar.nodes[1]]
                v = x[b] - x[a]
                l = float(np.linalg.norm(v))
                Ke = fem.element_stiffness(bar.stiffness, sol.forces[e], l, v / l)
                dofs = np.r_[3 * a:3 * a + 3, 3 * b:3 * b + 3]
                Kp[np.ix_(dofs, dofs)] += Ke
            N = scipy.linalg.null_space(_centroid_rows(tower) @ T)   # the drive holds the plate centre
            M, K, J = N.T @ M @ N, N.T @ (K + T.T @ Kp @ T) @ N, N.T @ J
        out.append(modal_data_from_matrices(M, K, J, F.gain[cables], F.cable_names, ops.labels[k], zeta,
                                            inactive=tuple(F.slack), positions=x.copy()))
    return out


# --------------------------------------------------------------------------------------------------
# Thesis erratum: the geometry of the author's stored placements (Figs. 48-49)
# --------------------------------------------------------------------------------------------------

# The author's FEM read the Simscape node log whose rows 4-9 hold nominal nodes 5, 6, 4, 9, 7, 8 (the
# sensor order) as if they were nodes 4-9: his "node 4" sat where node 5 is, and so on.
AUTHOR_LOG_ROWS = {"4": "5", "5": "6", "6": "4", "7": "9", "8": "7", "9": "8"}


def mislabelled_elements() -> dict[str, str]:
    """Each element of the author's FEM (thesis label) -> the element of the real tower it lay on.
    Six of his cables lay on struts and six of his struts on cables (his {C5, C9, C15} is {C15, C7, B4}).

    Returns:
        Thesis label -> the real element's label.
    """
    ref = catalog.reference("tower_type2")
    labels = [lab.split("(")[0] for lab in ref["element_labels"]]
    by_pair = {frozenset(map(str, p)): lab for lab, p in zip(labels, ref["incidence_1based"])}
    return {lab: by_pair[frozenset(AUTHOR_LOG_ROWS.get(str(i), str(i)) for i in p)]
            for lab, p in zip(labels, ref["incidence_1based"])}
