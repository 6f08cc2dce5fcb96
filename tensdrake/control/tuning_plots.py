"""The tuning study's figures: singular-value bounds (Figs. 59-62) and damping against gain (Fig. 26).

matplotlib is imported when a figure is drawn (it is an optional, heavy dependency of the plots only).
"""

from __future__ import annotations

import os

import numpy as np

from ..io import atomic_write
from . import tuning
from .tuning_report import make_law

# the frequency grid of the sigma-bound plots: 1 Hz to 20 kHz
SIGMA_GRID_RAD_S = np.logspace(np.log10(2 * np.pi * 1.0), np.log10(2 * np.pi * 2e4), 1500)


def save_png(fig, path: str) -> None:
    """Write a figure as PNG atomically (complete or not at all) and close it."""
    import matplotlib.pyplot as plt  # noqa: PLC0415 - matplotlib is heavy: loaded when a figure is drawn
    with atomic_write(path, "wb") as f:
        fig.savefig(f, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)


def sigma_bound_plot(ax, problem, curves, w=SIGMA_GRID_RAD_S, open_loop: bool = True) -> None:
    """The sigma bound of w -> z over the operating points on ``ax``: open loop (black) and each
    ``(label, K, style)`` of ``curves`` (K: the law's matrices)."""
    if open_loop:
        ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(problem, None, w)), "k", label="open loop")
    for label, K, style in curves:
        ax.semilogx(w / (2 * np.pi), 20 * np.log10(tuning.sigma_bound(problem, K, w)), style, label=label)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("sigma bound, w -> z (dB)")
    ax.grid(True, which="both", alpha=0.3)


def _agg():
    import matplotlib  # noqa: PLC0415 - matplotlib is heavy: loaded when a figure is drawn
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - after the backend is chosen
    return plt


def plots(problem, law, result, variant: str, out_dir: str, thesis: bool = True) -> list[str]:
    """Sigma bounds (open loop, the tuned law, the thesis's gains when ``thesis``) and damping against
    gain per operating point with Preumont's maximum damping of each mode, as PNG files in ``out_dir``."""
    plt = _agg()
    os.makedirs(out_dir, exist_ok=True)
    written = []
    fig, ax = plt.subplots(figsize=(8, 4.5))
    curves = []
    if result.params is not None:
        tag = "as thesis" if result.as_thesis else "stable"
        curves.append((f"{law.name}{' + high-pass' if law.highpass else ''} ({tag}), "
                       f"g = {', '.join(f'{g:.4g}' for g in result.params[:6])} {law.units}",
                       law.matrices(result.params), "-"))
    if thesis and law.name in ("single", "multi") and variant in tuning.THESIS_GAINS:
        th = tuning.thesis_structure(problem, law.name)[1]     # F1 changes nothing above 1 Hz: the plot's band
        curves.append(("thesis's gains (Table 17), author's structure", th.matrices(tuning.THESIS_GAINS[variant][law.name]),
                       "--"))
    sigma_bound_plot(ax, problem, curves)
    ax.set_title(f"P_{variant[-1]}: singular-value bound over {len(problem.plants)} operating points")
    ax.legend(fontsize=8)
    path = os.path.join(out_dir, f"sigma_bound_{variant}_{law.name}.png")
    save_png(fig, path)
    written.append(path)
    if law.name in ("single", "multi"):
        gains = np.logspace(0, 6, 97)
        loc = tuning.damping_vs_gain(problem, lambda p: tuning.SingleIFF(p, law.highpass, corner_hz=law.corner_hz),
                                     gains, max_hz=120.0)
        ops = loc["operating_points"]
        fig, axes = plt.subplots(1, len(ops), figsize=(4 * len(ops), 3.6), squeeze=False, sharey=True)
        for ax, op in zip(axes[0], ops):
            for b in op["branches"][:4]:
                line, = ax.semilogx(gains, b["damping"], label=f"{b['start_Hz']:.1f} Hz")
                if b["preumont_max_damping"] is not None:
                    ax.axhline(b["preumont_max_damping"], color=line.get_color(), ls=":", lw=1)
            if op["first_unstable_gain"] is not None:
                ax.axvspan(op["first_unstable_gain"], gains[-1], color="red", alpha=0.08, lw=0)
            ax.set_title(f"t = {op['time_s']:.3g} s")
            ax.set_xlabel("IFF gain g (m/s)" + (" , with high-pass" if law.highpass else ""))
            ax.set_ylim(0, 1)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, title="mode", title_fontsize=7)
        axes[0][0].set_ylabel("damping ratio\n(dotted: Preumont's maximum; red: unstable)")
        path = os.path.join(out_dir, f"damping_vs_gain_{variant}{'_highpass' if law.highpass else ''}.png")
        save_png(fig, path)
        written.append(path)
    return written


def compare_plot(problem, comparison: dict, variant: str, corner_hz: float, out_dir: str) -> str:
    """One sigma-bound plot with every law of :func:`~tensdrake.control.tuning_report.compare` (Figs. 61-62
    widened), a PNG file in ``out_dir``."""
    plt = _agg()
    os.makedirs(out_dir, exist_ok=True)
    fig, ax = plt.subplots(figsize=(9, 5))
    curves = []
    for r in comparison["laws"]:
        if r["gains"] is None:
            continue
        law = make_law(problem, r["law"], r["with_highpass"], corner_hz)
        label = (f"{r['law']}{' + HP' if r['with_highpass'] else ''} ({r['search']}"
                 f"{'' if r['stable_at_all_operating_points'] else ', UNSTABLE'})")
        curves.append((label, law.matrices(r["gains"]), "--" if r["search"] == "thesis" else "-"))
    sigma_bound_plot(ax, problem, curves)
    ax.set_title(f"P_{variant[-1]}: singular-value bound of each law over {len(problem.plants)} operating points")
    ax.legend(fontsize=7)
    path = os.path.join(out_dir, f"sigma_bound_{variant}_laws.png")
    save_png(fig, path)
    return path
