"""Modal tools shared by the FEM and the multibody linearisation (thesis ch. 3.4-3.5).

* :func:`modal_analysis`: natural frequencies and damping ratios from a state matrix A (FEM state space
  or Drake linearisation), rigid/artefact modes excluded and counted.
* :func:`strain_energy_fractions`: the fraction nu_i of modal strain energy in the active elements
  (eq. 3.29).
* :func:`transmission_zeros`: frequencies of the structure with the active elements' axial stiffness
  removed (eq. 3.17), and :func:`system_zeros` (the zeros of a SISO/MIMO transfer function) as a
  second formulation.
* :func:`single_mode_iff_optimum`: Preumont's maximum IFF damping and the gain that reaches it.

Sign convention (the package's): element forces are tensions; a positive stroke lengthens the
actuator. The stroke -> tension plant is then G(s) = -k_a (s^2 + omega^2) / (s^2 + Omega^2) for a
single mode, and the dissipative integral force feedback is delta = +(g / (k_a s)) y, whose root
locus is 1 + g (s^2 + omega^2) / (s (s^2 + Omega^2)) = 0. (The thesis's eq. 3.30, delta = -(g/s) y,
with its own eq. 3.28, y = K_a (b^T x - delta), has the opposite sign: it destabilises.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .model import ModelError

# A mechanical system with n degrees of freedom has 2n eigenvalues; an underdamped mode is a complex pair
# lambda = -zeta omega +- i omega sqrt(1 - zeta^2): omega = |lambda|, zeta = -Re(lambda) / |lambda|.
# Eigenvalues with |lambda| ~ 0 are rigid or artefact modes (a strut spinning about its own axis, a
# mechanism with exactly zero stiffness): excluded and counted, never reported as a frequency. An
# overdamped mode (two real negative eigenvalues l1, l2) has omega = sqrt(l1 l2), zeta = -(l1 + l2) / (2 omega).
#
# |lambda| below ZERO_RTOL x max |lambda| counts as zero. A double zero eigenvalue (a free coordinate:
# Jordan block) is split by round-off and by the residual torques of the static solve acting on a tiny
# inertia (a strut's spin, I_zz ~ 1e-7 kg m^2): measured 6.6e-7 relative for the S3 simplex. The
# softest genuine modes sit at 1.9e-2 (S3: 11 Hz / 581 Hz) and 2.8e-2 (manipulator) relative:
# 1e-4 lies two decades from both.
ZERO_RTOL = 1e-4


@dataclass
class ModalResult:
    """The modes of a state matrix (:func:`modal_analysis`).

    Args:
        frequencies_Hz: the natural frequencies, Hz, ascending.
        damping_ratios: the damping ratios, same order.
        eigenvalues: one per reported mode (upper half-plane, or -omega for an overdamped one), rad/s.
        excluded_modes: rigid / artefact modes (abs(lambda) ~ 0), counted.
        excluded_eigenvalues: their eigenvalues, rad/s.
        n_dof: the degrees of freedom.
        notes: what a reader should know (instability, overdamped pairing).
    """
    frequencies_Hz: np.ndarray       # sorted ascending
    damping_ratios: np.ndarray       # same order
    eigenvalues: np.ndarray          # one per reported mode (upper half-plane, or -omega for overdamped)
    excluded_modes: int              # rigid / artefact modes (|lambda| ~ 0)
    excluded_eigenvalues: np.ndarray
    n_dof: int
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        """The result as plain JSON values.

        Returns:
            ``frequencies_Hz``, ``damping_ratios``, ``excluded_modes``, ``n_dof``,
            ``excluded_eigenvalues_abs_max`` and ``notes``.
        """
        return {"frequencies_Hz": self.frequencies_Hz.tolist(), "damping_ratios": self.damping_ratios.tolist(),
                "excluded_modes": int(self.excluded_modes), "n_dof": int(self.n_dof),
                "excluded_eigenvalues_abs_max": float(np.max(np.abs(self.excluded_eigenvalues), initial=0.0)),
                "notes": list(self.notes)}


def modal_analysis(A: np.ndarray, n_dof: int | None = None, zero_rtol: float = ZERO_RTOL) -> ModalResult:
    """Modes of x' = A x for a second-order system (state 2 n_dof). See the module docstring.

    Args:
        A: the state matrix, (2 n_dof, 2 n_dof).
        n_dof: the degrees of freedom (None: half the state size).
        zero_rtol: eigenvalues below this x the largest magnitude count as zero (rigid / artefact).

    Returns:
        The :class:`ModalResult`.

    Raises:
        ModelError: A is not square and finite, or not of size 2 n_dof.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ModelError(f"modal analysis: A must be square (got shape {A.shape})")
    if not np.all(np.isfinite(A)):
        raise ModelError("modal analysis: A has NaN or infinite entries")
    n_dof = A.shape[0] // 2 if n_dof is None else int(n_dof)
    if A.shape[0] != 2 * n_dof:
        raise ModelError(f"modal analysis: A is {A.shape[0]} x {A.shape[0]}: not the state matrix of {n_dof} "
                         f"degrees of freedom")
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
    if len(real) > 2:
        notes.append(f"{len(real) // 2} overdamped modes: their real eigenvalues are paired by magnitude, which "
                     f"may mix modes (a modal damping matrix, as the FEM's, tells them apart)")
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


def strain_energy_fractions(K_active: np.ndarray, K: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    """nu_i = phi_i^T K_active phi_i / phi_i^T K phi_i: the share of mode i's strain energy stored in
    the active elements (K_active: their assembled stiffness, e.g. fem.active_stiffness).

    Args:
        K_active: the active elements' assembled stiffness, (n, n).
        K: the whole stiffness matrix, (n, n).
        Phi: the mode shapes, (n, m).

    Returns:
        nu, (m,).

    Raises:
        ModelError: a mode without strain energy (a rigid mode).
    """
    Phi = np.atleast_2d(np.asarray(Phi, dtype=float))
    num = np.einsum("ij,ik,kj->j", Phi, K_active, Phi)
    den = np.einsum("ij,ik,kj->j", Phi, K, Phi)
    if np.any(den <= 0):
        raise ModelError("strain_energy_fractions: a mode has no strain energy (rigid mode); exclude it first")
    return num / den


def transmission_zeros(K: np.ndarray, M: np.ndarray, K_active: np.ndarray, zero_tol: float = 1e-10) -> np.ndarray:
    """Eq. (3.17): the natural angular frequencies (rad/s, ascending) of (K - K_active, M), the
    structure with the active elements' axial stiffness removed (their prestress kept: an IFF loop at
    infinite gain holds the element force constant, not zero). Zero modes are dropped.

    Args:
        K: the stiffness matrix, (n, n).
        M: the mass matrix, (n, n).
        K_active: the active elements' axial stiffness, (n, n).
        zero_tol: eigenvalues below this x the largest magnitude count as zero.

    Returns:
        The zeros' angular frequencies, rad/s, ascending.
    """
    lam = scipy.linalg.eigh(np.asarray(K) - np.asarray(K_active), np.asarray(M), eigvals_only=True)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    return np.sqrt(lam[lam > zero_tol * scale])


def system_zeros(sys) -> np.ndarray:
    """Invariant zeros of a python-control StateSpace (square: SISO or MIMO), as complex numbers,
    from the generalised eigenvalues of the Rosenbrock pencil [[A, B], [C, D]] - s [[I, 0], [0, 0]].

    Args:
        sys: the state space (as many inputs as outputs).

    Returns:
        The finite zeros, complex, rad/s.

    Raises:
        ModelError: not square.
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if B.shape[1] != C.shape[0]:
        raise ModelError(f"system_zeros: needs as many inputs as outputs (got {B.shape[1]} x {C.shape[0]})")
    n, m = A.shape[0], B.shape[1]
    P = np.block([[A, B], [C, D]])
    E = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((m, n)), np.zeros((m, m))]])
    z = scipy.linalg.eigvals(P, E)
    return z[np.isfinite(z)]


def single_mode_iff_optimum(Omega: float, omega: float) -> tuple[float, float]:
    """Preumont: maximum damping xi_max = (Omega - omega) / (2 omega) of the IFF root locus
    1 + g (s^2 + omega^2) / (s (s^2 + Omega^2)) = 0, reached at g = Omega sqrt(Omega / omega).

    Args:
        Omega: the mode's frequency with the active element, rad/s.
        omega: its frequency with the active element removed, rad/s.

    Returns:
        ``(xi_max, g)``: the damping ratio and the gain, rad/s.

    Raises:
        ModelError: not 0 < omega < Omega.
    """
    if not (omega > 0 and Omega > omega):
        raise ModelError(f"single_mode_iff_optimum: need 0 < omega < Omega (got omega={omega}, Omega={Omega})")
    return (Omega - omega) / (2.0 * omega), Omega * np.sqrt(Omega / omega)
