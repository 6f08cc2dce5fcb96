"""Closed loops of the vibration plants and what is read off them: stability, H-infinity, margins.

Signals are found by name (``tensdrake/control/__init__.py``): a plant's inputs are disturbances
``w*`` and actuator strokes ``u_<cable>``, its outputs performance signals ``z*`` and measured tensions
``y_<cable>``; a controller maps ``y_<cable>`` to ``u_<cable>`` and is closed with *positive*
feedback, u = C y. :func:`close_loop` assembles that loop with ``control.interconnect`` (matching
names); :class:`LoopPlant` does the same arithmetic on matrices, for searches that close thousands of
loops (``tests/test_tuning.py`` checks the two agree).

**Stability is stated, never assumed.** :func:`peak_gain` is the peak over frequency of the largest
singular value (the L-infinity norm): it is finite for an unstable loop too (as the thesis's sigma
bounds are), and equals the H-infinity norm only when :func:`stability` says the loop is stable.

:func:`peak_gain` is fast (about a hundred times ``control.linfnorm`` on the 60-state loops here): a
complex Schur form T = Z^H A Z once, then (j w - T) X = Z^H B by back-substitution on a frequency grid
that contains every lightly damped pole's frequency, and Brent's method on the highest local maxima.
The test suite checks it against ``control.linfnorm`` (the Hamiltonian bisection of SLICOT ab13dd).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from ..errors import LoopError

DISTURBANCE, ACTUATOR, PERFORMANCE, MEASUREMENT = "w", "u_", "z", "y_"

# A pole counts as unstable when Re(p) > STABLE_RTOL x the largest |p| of the loop: round-off in the
# eigenvalues of these 60-state loops is ~1e-14 relative, and 1e-10 of |p|max (~1e-5 rad/s here,
# a growth time of a day) is below anything a simulation could see.
STABLE_RTOL = 1e-10


def _indices(labels, prefix: str) -> list[int]:
    return [i for i, n in enumerate(labels) if str(n).startswith(prefix)]


def _base(name: str) -> str:
    """Signal name without a multi-OP suffix: ``y_C7#3`` -> ``y_C7``."""
    return str(name).split("#")[0]


@dataclass
class LoopPlant:
    """A plant split into its four channels, ready to be closed many times (u = C y, positive).

    With x' = A x + Bw w + Bu u, z = Cz x + Dzw w + Dzu u and y = Cy x + Dyw w + Dyu u.

    Args:
        A: the state matrix, (n, n).
        Bw: disturbance input matrix, (n, n_w).
        Bu: actuator (stroke) input matrix, (n, n_u).
        Cz: performance output matrix, (n_z, n).
        Cy: measurement (tension) output matrix, (n_u, n).
        Dzw: feedthrough w -> z.
        Dzu: feedthrough u -> z.
        Dyw: feedthrough w -> y.
        Dyu: feedthrough u -> y.
        w: the disturbance inputs' names (``w*``).
        u: the actuator inputs' names (``u_<cable>``, stroke, m).
        z: the performance outputs' names (``z*``).
        y: the measured outputs' names (``y_<cable>``, tension, N), collocated with ``u`` in order.
        name: the plant's name.
    """

    A: np.ndarray
    Bw: np.ndarray
    Bu: np.ndarray
    Cz: np.ndarray
    Cy: np.ndarray
    Dzw: np.ndarray
    Dzu: np.ndarray
    Dyw: np.ndarray
    Dyu: np.ndarray
    w: list[str]
    u: list[str]
    z: list[str]
    y: list[str]
    name: str = "P"

    @classmethod
    def from_ss(cls, P: control.StateSpace) -> "LoopPlant":
        """Split a named plant into its channels by signal name.

        Args:
            P: the plant, with inputs ``w*`` and ``u_<cable>`` and outputs ``z*`` and ``y_<cable>``.

        Returns:
            The split plant.

        Raises:
            LoopError: a channel is missing, or the actuators and sensors are not collocated pairs in
                the same order.
        """
        ins, outs = list(P.input_labels), list(P.output_labels)
        iw, iu = _indices(ins, DISTURBANCE), _indices(ins, ACTUATOR)
        oz, oy = _indices(outs, PERFORMANCE), _indices(outs, MEASUREMENT)
        if not iu or not oy or not iw or not oz:
            raise LoopError(f"plant {P.name}: needs inputs w*, u_* and outputs z*, y_* (got inputs {ins}, "
                            f"outputs {outs})")
        if len(iu) != len(oy):
            raise LoopError(f"plant {P.name}: {len(iu)} actuators but {len(oy)} sensors (collocated pairs needed)")
        for a, s in zip(iu, oy):
            if _base(ins[a])[2:] != _base(outs[s])[2:]:
                raise LoopError(f"plant {P.name}: actuator {ins[a]} and sensor {outs[s]} are not collocated "
                                f"(same cable, same order)")
        A, B, C, D = (np.asarray(m, float) for m in (P.A, P.B, P.C, P.D))
        return cls(A, B[:, iw], B[:, iu], C[oz], C[oy], D[np.ix_(oz, iw)], D[np.ix_(oz, iu)],
                   D[np.ix_(oy, iw)], D[np.ix_(oy, iu)], [ins[i] for i in iw], [ins[i] for i in iu],
                   [outs[i] for i in oz], [outs[i] for i in oy], P.name)

    @property
    def cables(self) -> list[str]:
        """The actuated cables' names, in the order of ``u`` (and ``y``)."""
        return [_base(n)[2:] for n in self.u]

    def open_loop(self) -> tuple[np.ndarray, ...]:
        """The open loop w -> z (no controller).

        Returns:
            ``(A, B, C, D)``.
        """
        return self.A, self.Bw, self.Cz, self.Dzw

    def close(self, Ak, Bk, Ck, Dk) -> tuple[np.ndarray, ...]:
        """(A, B, C, D) of w -> z with u = K y, K = (Ak, Bk, Ck, Dk) (positive feedback).

        With y = Cy x + Dyw w + Dyu u and u = Ck xk + Dk y, the algebraic loop is solved once:
        u = E (Ck xk + Dk Cy x + Dk Dyw w), E = (I - Dk Dyu)^-1.

        Args:
            Ak: the controller's state matrix, (nk, nk) (nk may be 0).
            Bk: its input matrix, (nk, n_u), inputs the tensions in the order of ``y``.
            Ck: its output matrix, (n_u, nk), outputs the strokes in the order of ``u``.
            Dk: its feedthrough, (n_u, n_u), m/N.

        Returns:
            ``(A, B, C, D)`` of the closed loop, states the plant's then the controller's.
        """
        n_u = self.Bu.shape[1]
        Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(m, float)) for m in (Ak, Bk, Ck, Dk))
        nk = Ak.shape[0] if Ak.size else 0
        Ak = Ak.reshape(nk, nk)
        Bk, Ck = Bk.reshape(nk, n_u), Ck.reshape(n_u, nk)
        Dk = Dk.reshape(n_u, n_u)
        E = np.linalg.inv(np.eye(n_u) - Dk @ self.Dyu)
        Ux, Uk, Uw = E @ Dk @ self.Cy, E @ Ck, E @ Dk @ self.Dyw   # u = Ux x + Uk xk + Uw w
        Yx, Yk, Yw = self.Cy + self.Dyu @ Ux, self.Dyu @ Uk, self.Dyw + self.Dyu @ Uw
        A = np.block([[self.A + self.Bu @ Ux, self.Bu @ Uk], [Bk @ Yx, Ak + Bk @ Yk]])
        B = np.vstack([self.Bw + self.Bu @ Uw, Bk @ Yw])
        C = np.hstack([self.Cz + self.Dzu @ Ux, self.Dzu @ Uk])
        D = self.Dzw + self.Dzu @ Uw
        return A, B, C, D

    def static_gain(self) -> np.ndarray:
        """G_yu(0): the tension change per unit stroke at DC, square over the collocated pairs.

        Returns:
            The matrix (n_u, n_u), N/m.
        """
        return self.Dyu - self.Cy @ np.linalg.solve(self.A, self.Bu)


def controller_matrices(K: control.StateSpace, cables: list[str]) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of a controller with its inputs/outputs ordered as ``y_<cable>`` / ``u_<cable>``.

    Args:
        K: the controller, inputs ``y_<cable>`` and outputs ``u_<cable>`` (any order).
        cables: the cables' names, in the order wanted.

    Returns:
        ``(A, B, C, D)`` with the columns of B and D and the rows of C and D in that order.

    Raises:
        LoopError: K lacks a signal of one of the cables.
    """
    ins, outs = [str(n) for n in K.input_labels], [str(n) for n in K.output_labels]
    try:
        ii = [ins.index(f"y_{c}") for c in cables]
        oo = [outs.index(f"u_{c}") for c in cables]
    except ValueError:
        raise LoopError(f"controller {K.name}: needs inputs y_<cable> and outputs u_<cable> for cables {cables} "
                        f"(got inputs {ins}, outputs {outs})") from None
    A, B, C, D = (np.asarray(m, float) for m in (K.A, K.B, K.C, K.D))
    n = A.shape[0]
    return A.reshape(n, n), B.reshape(n, -1)[:, ii], C.reshape(-1, n)[oo], D[np.ix_(oo, ii)]


def close_loop(P: control.StateSpace, K: control.StateSpace, name: str = "closed_loop") -> control.StateSpace:
    """The loop w -> z of plant P with controller K (u = K y), assembled by named signals with
    ``control.interconnect``: each ``u_<cable>`` output of K drives the plant input of that name, each
    ``y_<cable>`` of P feeds the controller input of that name (positive feedback, summing junctions).

    Args:
        P: the plant (see :meth:`LoopPlant.from_ss` for its signals).
        K: the controller, inputs ``y_<cable>`` and outputs ``u_<cable>``.
        name: the closed loop's name.

    Returns:
        The closed loop w -> z, a ``control.StateSpace``.

    Raises:
        LoopError: the plant's signals are not as required, or K lacks one of its signals.
    """
    lp = LoopPlant.from_ss(P)
    missing = sorted(set(lp.y) - set(map(str, K.input_labels))) + sorted(set(lp.u) - set(map(str, K.output_labels)))
    if missing:
        raise LoopError(f"controller {K.name} lacks the signals {missing} of plant {P.name}")
    return control.interconnect([P, K], inplist=lp.w, outlist=lp.z, inputs=lp.w, outputs=lp.z, name=name,
                                check_unused=False)


# --------------------------------------------------------------------------------------------------
# Stability
# --------------------------------------------------------------------------------------------------

@dataclass
class Stability:
    """The poles' verdict on a loop (:func:`stability`).

    Args:
        stable: every pole's real part is below the tolerance.
        max_real: the largest real part of the poles, rad/s (the growth rate if > 0).
        unstable_poles: the poles at or right of the tolerance, one of each conjugate pair, fastest
            growing first, rad/s.
        slowest_unstable: the unstable pole of smallest real part, rad/s (None when stable).
    """
    stable: bool
    max_real: float                  # rad/s: the largest real part of the poles (growth rate if > 0)
    unstable_poles: np.ndarray       # sorted by growth rate, fastest first
    slowest_unstable: complex | None  # the unstable pole of smallest real part (None when stable)

    @property
    def doubling_time_s(self) -> float | None:
        """ln 2 / growth rate of the fastest unstable pole (None when stable)."""
        return float(np.log(2.0) / self.max_real) if not self.stable and self.max_real > 0 else None

    def as_dict(self) -> dict:
        """The verdict as plain JSON values.

        Returns:
            ``stable``, ``max_real_part_rad_s``, the number of ``unstable_poles``, the fastest and
            slowest unstable poles as [real, abs(imag)] in rad/s (or None) and ``doubling_time_s``.
        """
        pole = lambda p: None if p is None else [float(p.real), float(abs(p.imag))]  # noqa: E731
        return {"stable": bool(self.stable), "max_real_part_rad_s": float(self.max_real),
                "unstable_poles": int(len(self.unstable_poles)),
                "fastest_unstable_pole": pole(self.unstable_poles[0]) if len(self.unstable_poles) else None,
                "slowest_unstable_pole": pole(self.slowest_unstable),
                "doubling_time_s": self.doubling_time_s}


def stability(A, rtol: float = STABLE_RTOL) -> Stability:
    """Poles of x' = A x: stable when every real part is below -rtol x max |pole| (see STABLE_RTOL).

    Args:
        A: the state matrix, (n, n).
        rtol: the tolerance, relative to the largest pole magnitude.

    Returns:
        The :class:`Stability`.
    """
    A = np.asarray(A, float)
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
    scale = float(np.max(np.abs(poles), initial=0.0))
    bad = poles[poles.real >= -rtol * scale]
    bad = bad[np.argsort(-bad.real)]
    bad = bad[bad.imag >= 0]          # one of each conjugate pair
    return Stability(len(bad) == 0, float(np.max(poles.real, initial=-np.inf)), bad,
                     complex(bad[-1]) if len(bad) else None)


# --------------------------------------------------------------------------------------------------
# Frequency response and its peak
# --------------------------------------------------------------------------------------------------

def _response_kernel(TT, inv, Ct, Y):
    """Y[r, j, k] = (Ct[r] (j w_k - T)^-1)_j for upper triangular T, given as TT = T^T (columns
    contiguous) and inv[j, k] = 1 / (j w_k - T_jj): forward substitution of y (j w - T) = c,
    y_j = (c_j + sum_{i<j} y_i T_ij) / (j w - T_jj), with the frequencies innermost (vectorised)."""
    p, n = Ct.shape
    N = inv.shape[1]
    for r in range(p):
        for j in range(n):
            for k in range(N):
                Y[r, j, k] = Ct[r, j]
            for i in range(j):
                t = TT[j, i]
                if t != 0:
                    for k in range(N):
                        Y[r, j, k] += Y[r, i, k] * t
            for k in range(N):
                Y[r, j, k] *= inv[j, k]


try:  # numba is a dependency; without it the same loop runs (slowly) in Python
    import numba
    _response = numba.njit(cache=True, nogil=True)(_response_kernel)
except ImportError:  # pragma: no cover
    _response = _response_kernel


class FrequencyResponse:
    """G(j w) = C (j w I - A)^-1 B + D of one state-space system, evaluated fast at many frequencies:
    a complex Schur form A = Z T Z^H once, then a triangular solve per frequency (compiled).

    Args:
        A: the state matrix, (n, n).
        B: the input matrix, (n, m).
        C: the output matrix, (p, n).
        D: the feedthrough, (p, m).
    """

    def __init__(self, A, B, C, D):
        A = np.asarray(A, float)
        B, C, D = np.asarray(B, float), np.asarray(C, float), np.asarray(D, float)
        self.n = A.shape[0]
        self.transposed = C.shape[0] > B.shape[1]     # solve on the side with fewer signals
        if self.transposed:                            # G^T = B^T (j w - A^T)^-1 C^T + D^T
            A, B, C, D = A.T, C.T, B.T, D.T
        T, Z = scipy.linalg.schur(A.astype(complex), output="complex")
        self.TT = np.ascontiguousarray(T.T)
        self.Bt = np.ascontiguousarray(Z.conj().T @ B)
        self.Ct = np.ascontiguousarray(C @ Z)
        self.D = np.ascontiguousarray(D, dtype=complex)
        self.poles = np.ascontiguousarray(np.diag(T))

    def __call__(self, omega) -> np.ndarray:
        """G at the frequencies ``omega`` (rad/s, 1-D): array (len(omega), outputs, inputs)."""
        w = np.atleast_1d(np.asarray(omega, float))
        p = self.Ct.shape[0]
        inv = np.ascontiguousarray(1.0 / (1j * w[None, :] - self.poles[:, None]))
        Y = np.empty((p, self.n, len(w)), complex)
        _response(self.TT, inv, self.Ct, Y)
        G = (Y.transpose(0, 2, 1) @ self.Bt).transpose(1, 0, 2) + self.D       # (N, p, m)
        return G.transpose(0, 2, 1) if self.transposed else G

    def sigma_max(self, omega) -> np.ndarray:
        """Largest singular value of G(j w) at each frequency.

        Args:
            omega: the frequencies, rad/s, 1-D.

        Returns:
            sigma_max, shape (len(omega),), in the system's units.
        """
        G = self(omega)
        if G.shape[1] == 1 or G.shape[2] == 1:
            return np.linalg.norm(G.reshape(len(G), -1), axis=1)
        # the largest eigenvalue of the smaller Gram matrix G G^H or G^H G (Hermitian, batched)
        H = G @ G.conj().transpose(0, 2, 1) if G.shape[1] <= G.shape[2] else G.conj().transpose(0, 2, 1) @ G
        return np.sqrt(np.maximum(np.linalg.eigvalsh(H)[:, -1], 0.0))

    def sigma(self, omega) -> np.ndarray:
        """All singular values of G(j w), largest first.

        Args:
            omega: the frequencies, rad/s, 1-D.

        Returns:
            The singular values, shape (len(omega), min(outputs, inputs)).
        """
        return np.linalg.svd(self(omega), compute_uv=False)


def default_grid(poles, points_per_decade: int = 5) -> np.ndarray:
    """Frequencies (rad/s) for a peak search: 0 (DC), a log grid over the poles' range (a decade either
    side) and every oscillatory pole's frequency |Im p|, where a lightly damped resonance peaks.

    Args:
        poles: the system's poles, rad/s.
        points_per_decade: the log grid's density.

    Returns:
        The sorted frequencies, rad/s.
    """
    p = np.asarray(poles)
    mag = np.abs(p[np.abs(p) > 0])
    lo = max(float(mag.min()) if mag.size else 1.0, 1e-6) / 10.0
    hi = (float(mag.max()) if mag.size else 1.0) * 10.0
    grid = np.logspace(np.log10(lo), np.log10(hi), int(np.ceil(np.log10(hi / lo) * points_per_decade)) + 1)
    return np.unique(np.concatenate([[0.0], grid, p.imag[p.imag > 0]]))


def peak_gain(A, B, C, D, refine: int = 3, band: tuple[float, float] | None = None) -> tuple[float, float]:
    """L-infinity norm of (A, B, C, D): (max over w >= 0 of sigma_max(G(j w)), its frequency in rad/s).

    The H-infinity norm when the system is stable (check :func:`stability`). A pole on the imaginary
    axis gives inf. ``refine``: how many of the highest local maxima on the grid are polished, by
    zooming (nine points across each bracket, all maxima in one call) to 1e-4 of the frequency and a
    parabola's vertex; agrees with ``control.linfnorm`` to ~3e-7 (tests/test_lti.py). ``band``: (lo, hi)
    in rad/s, the peak over that band only (the peak of a plotted sigma bound).

    Args:
        A: the state matrix, (n, n).
        B: the input matrix, (n, m).
        C: the output matrix, (p, n).
        D: the feedthrough, (p, m).
        refine: how many of the highest local maxima are polished.
        band: (lo, hi), rad/s, or None for all w >= 0.

    Returns:
        ``(peak, frequency)``: the peak gain (in the system's units, inf for a pole on the imaginary
        axis) and where it is, rad/s.
    """
    fr = FrequencyResponse(A, B, C, D)
    if band is None and np.any(fr.poles.real == 0.0):
        k = int(np.argmax(fr.poles.real == 0.0))
        return float("inf"), float(abs(fr.poles[k].imag))
    return _peak(fr, refine, band)


def _peak(fr: "FrequencyResponse", refine: int, band=None) -> tuple[float, float]:
    grid = default_grid(fr.poles)
    if band is not None:
        lo, hi = float(band[0]), float(band[1])
        grid = np.unique(np.concatenate([[lo, hi], grid[(grid > lo) & (grid < hi)]]))
    s = fr.sigma_max(grid)
    if not np.all(np.isfinite(s)):
        k = int(np.argmax(~np.isfinite(s)))
        return float("inf"), float(grid[k])
    best = int(np.argmax(s))
    best_s, best_w = float(s[best]), float(grid[best])
    inner = np.where((s[1:-1] >= s[:-2]) & (s[1:-1] >= s[2:]))[0] + 1
    # a maximum below 0.8 of the highest cannot overtake it: a resonance is sampled at its pole frequency,
    # within ~zeta^2 of its peak, and a broad maximum is sampled by the grid within a few %
    inner = inner[np.argsort(-s[inner])][:refine]
    inner = inner[s[inner] >= 0.8 * best_s]
    if len(inner):
        # brackets: the neighbours on the grid, narrowed to +-3 half-power widths where a pole sits
        lo, hi = grid[inner - 1].astype(float), grid[inner + 1].astype(float)
        osc = fr.poles[fr.poles.imag > 0]
        if osc.size:
            k = np.argmin(np.abs(osc.imag[None, :] - grid[inner][:, None]), axis=1)
            at_pole = np.isclose(osc.imag[k], grid[inner], rtol=1e-12)
            width = 3.0 * np.abs(osc.real[k])
            lo = np.where(at_pole, np.maximum(lo, grid[inner] - width), lo)
            hi = np.where(at_pole, np.minimum(hi, grid[inner] + width), hi)
        rows = np.arange(len(lo))
        for _ in range(40):
            pts = np.linspace(lo, hi, 9, axis=1)                 # (peaks, 9)
            vals = fr.sigma_max(pts.ravel()).reshape(pts.shape)
            j = np.clip(np.argmax(vals, axis=1), 1, 7)
            lo, hi = pts[rows, j - 1], pts[rows, j + 1]
            top = vals.max(axis=1)
            if top.max() > best_s:
                best_s, best_w = float(top.max()), float(pts.ravel()[np.argmax(vals)])
            if np.all(hi - lo <= 1e-4 * hi):
                break
        # the vertex of the parabola through the last three points of each bracket (resonance peaks
        # are smooth: this takes the frequency from 1e-4 to far below rtol)
        f0, f1, f2 = vals[rows, j - 1], vals[rows, j], vals[rows, j + 1]
        h = (hi - lo) / 2.0
        curv = f0 - 2.0 * f1 + f2
        with np.errstate(divide="ignore", invalid="ignore"):
            x = pts[rows, j] + np.where(curv < 0, 0.5 * h * (f0 - f2) / curv, 0.0)
        x = np.clip(x, lo, hi)
        fx = fr.sigma_max(x)
        if fx.max() > best_s:
            best_s, best_w = float(fx.max()), float(x[np.argmax(fx)])
    return best_s, best_w


def db(x) -> float:
    """A gain in decibels.

    Args:
        x: the gain (a magnitude, > 0).

    Returns:
        20 log10(x), dB.
    """
    return float(20.0 * np.log10(x))


# --------------------------------------------------------------------------------------------------
# Margins
# --------------------------------------------------------------------------------------------------

def loop_transfer(lp: LoopPlant, K: tuple, broken: int | None = None) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) of the loop transfer for margins, in the negative-feedback form L (closed: I + L).

    ``broken=None``: the MIMO loop at the actuators, L = -K G_yu (u_in -> -u_out, all loops open).
    ``broken=i``: loop i alone opened, the others closed (the loop-at-a-time margin of cable i).

    Args:
        lp: the plant.
        K: the controller ``(Ak, Bk, Ck, Dk)``, ordered as ``lp.y`` -> ``lp.u`` (positive feedback).
        broken: the index of the one loop opened, or None for all.

    Returns:
        ``(A, B, C, D)`` of L (n_u x n_u, or 1 x 1 with ``broken``).
    """
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(m, float)) for m in K)
    nk = Ak.shape[0] if Ak.size else 0
    n_u = lp.Bu.shape[1]
    Ak, Bk, Ck, Dk = Ak.reshape(nk, nk), Bk.reshape(nk, n_u), Ck.reshape(n_u, nk), Dk.reshape(n_u, n_u)
    # series G_yu then K: input u (n_u), output v = K y; L = -v
    A = np.block([[lp.A, np.zeros((lp.A.shape[0], nk))], [Bk @ lp.Cy, Ak]])
    B = np.vstack([lp.Bu, Bk @ lp.Dyu])
    C = -np.hstack([Dk @ lp.Cy, Ck])
    D = -(Dk @ lp.Dyu)
    if broken is None:
        return A, B, C, D
    # close every loop but `broken` (u_j = v_j for j != broken): u = S r + (I - S) v, S selects `broken`
    S = np.zeros((n_u, n_u))
    S[broken, broken] = 1.0
    Q = np.eye(n_u) - S
    # v = -(C x + D u);  u = S r - Q (C x + D u)  =>  u = M (S r - Q C x),  M = (I + Q D)^-1
    M = np.linalg.inv(np.eye(n_u) + Q @ D)
    Acl = A - B @ M @ Q @ C
    Bcl = B @ M @ S[:, [broken]]
    Ccl = (C - D @ M @ Q @ C)[[broken]]
    Dcl = (D @ M @ S[:, [broken]])[[broken]]
    return Acl, Bcl, Ccl, Dcl


@dataclass
class Margins:
    """Stability margins of a loop (:func:`margins`).

    Args:
        gain_margin_dB: the smallest loop-at-a-time gain margin over the loops, dB (inf: no phase
            crossover).
        phase_margin_deg: the smallest loop-at-a-time phase margin, deg (inf: no gain crossover).
        disk_gain_margin_dB: the balanced multiloop disk margin's gain part (a simultaneous change in
            every loop), dB.
        disk_phase_margin_deg: its phase part, deg.
    """
    gain_margin_dB: float          # smallest over the loops (inf: no phase crossover)
    phase_margin_deg: float        # smallest over the loops (inf: no gain crossover)
    disk_gain_margin_dB: float     # multiloop disk margin (balanced, simultaneous in every loop)
    disk_phase_margin_deg: float

    def as_dict(self) -> dict:
        """The margins as plain JSON values.

        Returns:
            Field name -> value, None where infinite.
        """
        return {k: (float(v) if np.isfinite(v) else None) for k, v in self.__dict__.items()}


def _siso_margins(fr: FrequencyResponse, omega) -> tuple[float, float]:
    """Classical gain and phase margin of a negative-feedback SISO loop from a dense frequency response."""
    L = fr(omega)[:, 0, 0]
    gm, pm = np.inf, np.inf
    mag, ph = np.abs(L), np.unwrap(np.angle(L))
    # phase crossovers: Im L changes sign with Re L < 0
    for k in np.where(np.sign(L.imag[:-1]) * np.sign(L.imag[1:]) < 0)[0]:
        t = L.imag[k] / (L.imag[k] - L.imag[k + 1])
        re = L.real[k] + t * (L.real[k + 1] - L.real[k])
        if re < 0:
            gm = min(gm, abs(db(-re)))   # the factor (up or down) that reaches -1
    # gain crossovers: |L| = 1
    for k in np.where(np.sign(mag[:-1] - 1) * np.sign(mag[1:] - 1) < 0)[0]:
        t = (1 - mag[k]) / (mag[k + 1] - mag[k])
        phase = np.degrees(ph[k] + t * (ph[k + 1] - ph[k]))
        pm = min(pm, abs((phase + 360.0) % 360.0 - 180.0))   # distance of the phase from -180 deg
    return gm, pm


def margins(lp: LoopPlant, K: tuple, omega=None) -> Margins:
    """Gain and phase margins of the closed loop of ``lp`` with K (see :func:`loop_transfer`): the
    smallest loop-at-a-time margins over the loops, and the balanced multiloop disk margin
    (skew 0: a simultaneous, independent gain-and-phase change in every loop).

    Args:
        lp: the plant.
        K: the controller ``(Ak, Bk, Ck, Dk)``, ordered as ``lp.y`` -> ``lp.u`` (positive feedback).
        omega: the frequency grid, rad/s (None: 1e-2 to 1e6 rad/s, log-spaced, with the loop's pole
            frequencies).

    Returns:
        The :class:`Margins`.
    """
    A, B, C, D = loop_transfer(lp, K)
    fr = FrequencyResponse(A, B, C, D)
    if omega is None:
        omega = np.unique(np.concatenate([np.logspace(-2, 6, 2401), default_grid(fr.poles)[1:]]))
    L = fr(omega)
    n = L.shape[1]
    # disk margin (skew 0): alpha = 1 / max_w sigma_max(S - I/2), S = (I + L)^-1
    S = np.linalg.inv(np.eye(n)[None] + L)
    alpha = 1.0 / np.max(np.linalg.svd(S - 0.5 * np.eye(n)[None], compute_uv=False)[:, 0])
    if alpha >= 2.0:
        dgm, dpm = np.inf, 90.0
    else:
        dgm = db((1 + alpha / 2) / (1 - alpha / 2))
        dpm = float(np.degrees(2 * np.arctan(alpha / 2)))
    gm, pm = np.inf, np.inf
    for i in range(n):
        g, p = _siso_margins(FrequencyResponse(*loop_transfer(lp, K, broken=i)), omega)
        gm, pm = min(gm, g), min(pm, p)
    return Margins(gm, pm, dgm, dpm)
