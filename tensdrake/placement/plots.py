"""Figures of ch. 6 and 7.4-7.5: the chosen cables drawn on the structure (Figs. 38-39, 48-49), the
balanced sensitivity against n_a (Fig. 37), and the relative controllability / observability of the
first, second and least controllable mode against n (Figs. 44-47, error bars: spread over operating points).
"""

from __future__ import annotations

import numpy as np

from ..model import Tensegrity


def _pyplot():
    import matplotlib.pyplot as plt  # noqa: PLC0415 - heavy, when a figure is drawn; the caller chooses the backend
    return plt


def draw_structure(ax, model: Tensegrity, positions=None, chosen=(), title: str = ""):
    """Struts black, cables dashed grey, chosen cables solid red with their labels (3-D axes, metres).

    Args:
        ax: a matplotlib 3-D axes.
        model: the structure.
        positions: the node positions, (n_nodes, 3), m (None: the model configuration).
        chosen: the names of the chosen cables.
        title: the panel's title.
    """
    x = model.positions() if positions is None else np.asarray(positions)
    idx = model._node_index()
    for s in model.struts:
        a, b = (x[idx[n]] for n in s.nodes)
        ax.plot(*np.c_[a, b], color="black", lw=3)
    for c in model.cables:
        a, b = (x[idx[n]] for n in c.nodes)
        on = c.name in chosen
        ax.plot(*np.c_[a, b], color="tab:red" if on else "0.6", lw=2.2 if on else 0.9, ls="-" if on else "--")
        if on:
            ax.text(*((a + b) / 2), c.name, color="tab:red", fontsize=8)
    for nd in model.nodes:
        ax.text(*x[idx[nd.name]], f" N{nd.name}", fontsize=6, color="0.3")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    span = np.ptp(x, axis=0).max() / 2
    mid = (x.max(axis=0) + x.min(axis=0)) / 2
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
        setter(m - span, m + span)
    ax.set_title(title, fontsize=9)


def placement_figure(model, records, positions=None, title: str = ""):
    """One 3-D panel per record (at most four): the chosen cables on the structure.

    Args:
        model: the structure.
        records: study records (with ``n``, ``cables``, ``objective``).
        positions: the node positions to draw at (None: the model configuration).
        title: the figure's title.

    Returns:
        The matplotlib figure.
    """
    plt = _pyplot()
    recs = list(records)[:4]
    fig = plt.figure(figsize=(4.2 * len(recs), 4.4))
    for k, r in enumerate(recs):
        ax = fig.add_subplot(1, len(recs), k + 1, projection="3d")
        draw_structure(ax, model, positions, r["cables"],
                       f"n = {r['n']}: {', '.join(r['cables'])}\nobjective {r['objective']:.4g}")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def sensitivity_figure(records, title: str = "Balanced sensitivity (eq. 6.5) of the best placement (Fig. 37)"):
    """Fig. 37: the best placement's balanced sensitivity against the number of actuators.

    Args:
        records: :func:`~tensdrake.placement.study.sensitivity_study`'s records.
        title: the figure's title.

    Returns:
        The matplotlib figure.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.plot([r["n"] for r in records], [r["objective"] for r in records], "o-")
    ax.set_xlabel("number of actuators $n_a$ (-)")
    ax.set_ylabel("balanced sensitivity $S$ (-)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def vibration_figure(study: dict, title: str = ""):
    """Figs. 44-47: per n, the relative value of modes 1 and 2 and of the least reached mode (labelled by
    its index), relative to the best placement of the same size (left) and to the best single cable
    (right); error bars: standard deviation of the per-operating-point ratios.

    Args:
        study: :func:`~tensdrake.placement.study.vibration_study`'s result.
        title: the figure's title.

    Returns:
        The matplotlib figure.
    """
    plt = _pyplot()
    recs = study["records"]
    what = {"degc": "controllability", "dego": "observability", "debi": "balanced interaction"}[study["criterion"]]
    ns = np.array([r["n"] for r in recs])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.3))
    modes = study["modes"]
    for ax, key, rel in ((axes[0], "relative_same", "the same number of cables"),
                         (axes[1], "relative_single", "the best single cable")):
        for mode, mk in ((1, "o-"), (2, "s-")):
            if mode in modes:
                i = modes.index(mode)
                y = np.array([np.nan if r[key][i] is None else r[key][i] for r in recs], float)
                err = np.array([r["per_op_std"][i] for r in recs]) if key == "relative_same" else None
                ax.errorbar(ns, y, yerr=err, fmt=mk, capsize=2, label=f"mode {mode}")
        least = np.array([np.nan if r[key][modes.index(r["least_mode"]["index"])] is None
                          else r[key][modes.index(r["least_mode"]["index"])] for r in recs], float)
        ax.plot(ns, least, "k^-", label="least reached mode (labelled)")
        for n_, y_, r in zip(ns, least, recs):
            if np.isfinite(y_):
                ax.annotate(str(r["least_mode"]["index"]), (n_, y_), textcoords="offset points", xytext=(0, -11),
                            fontsize=7, ha="center")
        ax.set_xlabel("number of cables placed (-)")
        ax.set_ylabel(f"relative {what} (-)")
        ax.set_title(f"best {what} relative to {rel}", fontsize=10)
        ax.grid(alpha=0.3)
        if key == "relative_single":
            ax.set_yscale("log")
            ax.axhline(1.0, color="grey", lw=0.8)
        else:
            ax.set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
