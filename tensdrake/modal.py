"""Modal tools shared by the FEM and the multibody linearisation (thesis ch. 3.4-3.5).

* :func:`modes_from_state_matrix`: natural frequencies and damping ratios from a state matrix A.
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

import numpy as np
import scipy.linalg

from .model import ModelError


def modes_from_state_matrix(A: np.ndarray, tol: float = 1e-8) -> dict:
    """Natural angular frequencies omega_n (rad/s, ascending) and damping ratios of the complex pairs of
    eigenvalues of A. Real eigenvalues (zero: rigid modes, integrators; negative real: overdamped
    modes, filters) are excluded and counted: an eigenvalue is real if |Im| <= tol |lambda|, zero if
    |lambda| <= tol max |lambda|."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ModelError(f"modes_from_state_matrix: A must be square (got shape {A.shape})")
    lam = np.linalg.eigvals(A)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny) if lam.size else 1.0
    mag = np.abs(lam)
    zero = mag <= tol * scale
    real = (~zero) & (np.abs(lam.imag) <= tol * mag)
    upper = (~zero) & (~real) & (lam.imag > 0)
    wn = mag[upper]
    zeta = -lam[upper].real / wn
    order = np.argsort(wn)
    return {"omega_n": wn[order], "zeta": zeta[order], "frequencies_Hz": wn[order] / (2 * np.pi),
            "zero_eigenvalues": int(zero.sum()), "real_eigenvalues": int(real.sum()),
            "excluded": int(zero.sum() + real.sum())}


def strain_energy_fractions(K_active: np.ndarray, K: np.ndarray, Phi: np.ndarray) -> np.ndarray:
    """nu_i = phi_i^T K_active phi_i / phi_i^T K phi_i: the share of mode i's strain energy stored in
    the active elements (K_active: their assembled stiffness, e.g. fem.active_stiffness)."""
    Phi = np.atleast_2d(np.asarray(Phi, dtype=float))
    num = np.einsum("ij,ik,kj->j", Phi, K_active, Phi)
    den = np.einsum("ij,ik,kj->j", Phi, K, Phi)
    if np.any(den <= 0):
        raise ModelError("strain_energy_fractions: a mode has no strain energy (rigid mode); exclude it first")
    return num / den


def transmission_zeros(K: np.ndarray, M: np.ndarray, K_active: np.ndarray, zero_tol: float = 1e-10) -> np.ndarray:
    """Eq. (3.17): the natural angular frequencies (rad/s, ascending) of (K - K_active, M), the
    structure with the active elements' axial stiffness removed (their prestress kept: an IFF loop at
    infinite gain holds the element force constant, not zero). Zero modes are dropped."""
    lam = scipy.linalg.eigh(np.asarray(K) - np.asarray(K_active), np.asarray(M), eigvals_only=True)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    return np.sqrt(lam[lam > zero_tol * scale])


def system_zeros(sys) -> np.ndarray:
    """Invariant zeros of a python-control StateSpace (square: SISO or MIMO), as complex numbers,
    from the generalised eigenvalues of the Rosenbrock pencil [[A, B], [C, D]] - s [[I, 0], [0, 0]]."""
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
    1 + g (s^2 + omega^2) / (s (s^2 + Omega^2)) = 0, reached at g = Omega sqrt(Omega / omega)."""
    if not (omega > 0 and Omega > omega):
        raise ModelError(f"single_mode_iff_optimum: need 0 < omega < Omega (got omega={omega}, Omega={Omega})")
    return (Omega - omega) / (2.0 * omega), Omega * np.sqrt(Omega / omega)
