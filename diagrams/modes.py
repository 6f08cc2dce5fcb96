"""Natural frequencies and damping ratios: eigen-analysis of a linear state matrix, and the multibody
modes of a model (Drake ``Linearize`` of the continuous plant + cables at a static equilibrium).

:func:`modal_analysis` is independent of how A was obtained (a later linearisation module reuses it).
A mechanical system with n degrees of freedom has 2n eigenvalues; an underdamped mode is a complex
pair lambda = -zeta omega +- i omega sqrt(1 - zeta^2), so omega = |lambda|, zeta = -Re(lambda) / |lambda|.
Eigenvalues with |lambda| ~ 0 are rigid or artefact modes (a strut spinning about its own axis, a
mechanism with exactly zero stiffness): they are excluded and counted, never reported as a frequency.
An overdamped mode (two real negative eigenvalues l1, l2) has omega = sqrt(l1 l2), zeta = -(l1 + l2) /
(2 omega) >= 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# |lambda| below ZERO_RTOL x max |lambda| counts as zero. A double zero eigenvalue (a free coordinate:
# Jordan block) is split by round-off and by the residual torques of the static solve acting on a tiny
# inertia (a strut's spin, I_zz ~ 1e-7 kg m^2): measured 6.6e-7 relative for the S3 simplex. The
# softest genuine modes sit at 1.9e-2 (S3: 11 Hz / 581 Hz) and 2.8e-2 (manipulator) relative:
# 1e-4 lies two decades from both.
ZERO_RTOL = 1e-4


@dataclass
class ModalResult:
    frequencies_Hz: np.ndarray       # sorted ascending
    damping_ratios: np.ndarray       # same order
    eigenvalues: np.ndarray          # one per reported mode (upper half-plane, or -omega for overdamped)
    excluded_modes: int              # rigid / artefact modes (|lambda| ~ 0)
    excluded_eigenvalues: np.ndarray
    n_dof: int
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"frequencies_Hz": self.frequencies_Hz.tolist(), "damping_ratios": self.damping_ratios.tolist(),
                "excluded_modes": int(self.excluded_modes), "n_dof": int(self.n_dof),
                "excluded_eigenvalues_abs_max": float(np.max(np.abs(self.excluded_eigenvalues), initial=0.0)),
                "notes": list(self.notes)}


def modal_analysis(A: np.ndarray, n_dof: int | None = None, zero_rtol: float = ZERO_RTOL) -> ModalResult:
    """Modes of x' = A x for a second-order system (state 2 n_dof). See the module docstring."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be square (got shape {A.shape})")
    n_dof = A.shape[0] // 2 if n_dof is None else int(n_dof)
    if A.shape[0] != 2 * n_dof:
        raise ValueError(f"A is {A.shape[0]} x {A.shape[0]}: not the state matrix of {n_dof} degrees of freedom")
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
    scale = float(np.max(np.abs(lam), initial=0.0))
    zero = np.abs(lam) <= zero_rtol * scale if scale > 0 else np.ones(lam.shape, bool)
    rest = lam[~zero]
    im_tol = 1e-9 * max(scale, 1e-300)
    upper = rest[rest.imag > im_tol]
    real = np.sort(rest[np.abs(rest.imag) <= im_tol].real)
    notes = []
    if np.any(rest.real > 1e-9 * scale):
        notes.append(f"{int(np.sum(rest.real > 1e-9 * scale))} eigenvalue(s) with positive real part: "
                     f"the operating point is unstable")
    omegas = list(np.abs(upper))
    zetas = list(-upper.real / np.abs(upper))
    kept = list(upper)
    # real eigenvalues: pair neighbours as overdamped modes; an odd one out is the damped partner of a
    # zero-stiffness coordinate (lambda = 0 and lambda = -c/m) and belongs to an excluded mode
    odd = None
    if len(real) % 2:
        odd, real = real[np.argmax(np.abs(real))], np.delete(real, np.argmax(np.abs(real)))
    for l1, l2 in zip(real[0::2], real[1::2]):
        if l1 * l2 <= 0:
            notes.append(f"real eigenvalues {l1:.4g}, {l2:.4g} of opposite sign: a divergent (unstable) mode")
            w = float(np.sqrt(abs(l1 * l2)))
        else:
            w = float(np.sqrt(l1 * l2))
        omegas.append(w)
        zetas.append(float(-(l1 + l2) / (2.0 * w)) if w > 0 else np.inf)
        kept.append(complex(-w, 0.0))
    excluded = n_dof - len(omegas)
    excl_eigs = lam[zero] if odd is None else np.append(lam[zero], odd)
    order = np.argsort(omegas)
    return ModalResult(np.array(omegas)[order] / (2.0 * np.pi), np.array(zetas)[order], np.array(kept)[order],
                       int(excluded), excl_eigs, n_dof, notes)


# --------------------------------------------------------------------------------------------------
# Multibody modes
# --------------------------------------------------------------------------------------------------

def linearized_state_matrix(md, q_model) -> np.ndarray:
    """A of the continuous diagram ``md`` (plant + cables) at q (model order), v = 0; Drake's state order."""
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    if md.plant.time_step() != 0.0:
        raise ValueError("linearise the continuous plant (time_step 0): a discrete plant warps frequencies")
    ctx = md.diagram.CreateDefaultContext()
    pctx = md.plant.GetMyContextFromRoot(ctx)
    md.model_plant.set_positions(pctx, q_model)
    md.plant.SetVelocities(pctx, np.zeros(md.plant.num_velocities()))
    # the equilibrium was checked by the static solve (relative residual ~1e-14); Drake's absolute check
    # would trip on a light strut's spin acceleration (I_zz ~ 1e-6 kg m^2) from round-off torques
    lin = Linearize(md.diagram, ctx, InputPortSelection.kNoInput, OutputPortSelection.kNoOutput,
                    equilibrium_check_tolerance=1e6)
    return np.array(lin.A())


def multibody_modes(model, rest_lengths=None, bilateral: bool = False, q_guess=None,
                    zero_rtol: float = ZERO_RTOL):
    """Modes of the Drake model at the static equilibrium nearest ``q_guess`` (default: the model
    configuration). Returns (ModalResult, EquilibriumResult)."""
    from .equilibrium import solve_equilibrium
    from .plant import build_diagram

    md = build_diagram(model, time_step=0.0, bilateral=bilateral, rest_lengths=rest_lengths, visuals=False)
    eq = solve_equilibrium(model, rest_lengths=rest_lengths, q_guess=q_guess, bilateral=bilateral, diagram=md)
    A = linearized_state_matrix(md, eq.q)
    return modal_analysis(A, model.dof, zero_rtol), eq
