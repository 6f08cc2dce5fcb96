"""H-infinity gain synthesis over operating points (thesis ch. 8.2, Tables 17 and 18), written on the
linear plants only (the plants themselves come from ``tensdrake.diagrams.vibration_plants``).

The multi-OP closed loop P_aCL is block diagonal (Figure 58), so its H-infinity norm is the largest of
the operating points' norms, and it is stable only if every operating point's loop is. A law family
(:class:`Law`) maps a parameter vector to a controller; :func:`tune` minimises the largest norm.

* ``as_thesis=True``: the thesis's search as its author ran it (his files ``iff_multiop.m``,
  ``hinfsingle.m``, ``iff_single_altopt.m``): on the structure of :func:`thesis_structure`, the tensions
  weighted by F0(s) = s / (s + 1) in front of the law and every performance output by
  F1(s) = s / (s + 1e-3), the cost mag2db(norm(T1, Inf)): the peak over all frequencies of the largest
  singular value w -> z (finite for an unstable loop: the L-infinity norm), minimised by Nelder-Mead with
  fminsearch's start and tolerances (simplex +5 % of each coordinate, 0.00025 where it is 0; TolX =
  TolFun = 1e-4; 200 evaluations per parameter), single gain from g = 0, multi-gain from the single
  optimum. Stability is reported beside the result, not used. F0 turns the integrator into a low-pass
  g / (k_s (s + 1)) (its zero cancels the pole at s = 0; the author's unsimplified interconnection keeps
  that pole, reached by no signal, which no response sees; here it is removed), so the all-frequency
  norm stays finite at low frequency; without F0 the slow unstable poles near s = 0 give P_a2 a DC gain
  of 17.4 dB that no gain changes and fminsearch would not leave g = 0. F1 changes nothing above 1 Hz.
* default: the same cost, constrained to loops that are stable at every operating point, at the gains
  returned and at ``gain_margin`` times them (a stable optimum sits on the stability boundary otherwise;
  2 = 6 dB by default). One gain: a log-spaced scan of the stable interval and Brent's method on the
  best bracket (the scan is the brute-force check of globality). Several gains: Nelder-Mead on log10 of
  the gains from the single optimum, unstable points rejected.
* ``method="nlopt"``: a Drake ``MathematicalProgram`` over log10 of the gains (bounds, the stability
  constraint, the cost as a Python function) solved by ``NloptSolver`` with COBYLA (derivative-free,
  takes the constraint) from several starts: the starts' spread says whether an optimum is global.

**Why pure IFF cannot be stable on this manipulator.** IFF's zeros are the structure with the active
cables' stiffness removed (eq. 3.17): with 18 cables for 18 degrees of freedom and no self-stress,
dropping the six mid cables leaves a 6-DOF mechanism, held only by gravity's geometric stiffness, which
is negative along part of it. The stroke-to-tension plant then has real zero pairs +-sigma (sigma = 7.5
to 16 rad/s at home, up to 101 rad/s at T/2), and the integrator poles at s = 0 move into the right
half-plane towards +sigma as soon as g > 0 (at small g, s = g lambda(G_yu(0)) / k_s with G_yu(0)
positive definite: a stroke barely changes the static tension, and changes it the wrong way).
:func:`dc_diagnosis` reports both. The force sensor's high-pass cancels the integrator; then gains
up to a limit set by the operating point at T/2 are stable.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.linalg
from pydrake.autodiffutils import AutoDiffXd
from pydrake.solvers import MathematicalProgram, NloptSolver, SolverOptions
from scipy.optimize import linear_sum_assignment, minimize, minimize_scalar
from scipy.signal import find_peaks
from threadpoolctl import threadpool_limits

from tensdrake.modal import system_zeros

from ..errors import TuningError
from . import laws as lawlib, registry
from .filters import highpass, weight_highpass
from .iff import iff_controller, preumont_max_damping
from .lti import FrequencyResponse, LoopPlant, _peak, controller_matrices, db

# Table 17 (C0 = g / (s k_s) I or diag(k) / (s k_s)) and Table 18 (dB), as printed in the thesis.
THESIS_GAINS = {
    "pa1": {"single": [25.58e3], "multi": [65.46e3, 21.24e3, 72.01e3, 24.39e3, 69.10e3, 17.94e3]},
    "pa2": {"single": [4.0e3], "multi": [2.96e3, 4.45e3, 5.15e3, 4.29e3, 4.70e3, 4.32e3]},
}
THESIS_ATTENUATION_DB = {
    "pa1": {"single": {"mode1": 39.23, "mode2": 32.90, "mode3": 31.49, "hinf": 14.15},
            "multi": {"mode1": 38.72, "mode2": 32.03, "mode3": 30.63, "hinf": 14.46}},
    "pa2": {"single": {"mode1": 23.95, "mode2": 11.32, "mode3": 24.03, "hinf": 20.97},
            "multi": {"mode1": 23.53, "mode2": 10.83, "mode3": 23.72, "hinf": 21.13}},
}
THESIS_OPEN_DB = {"pa1": 91.0, "pa2": 14.6}
THESIS_NONLINEAR_GAIN = 70.0          # ch. 8.3: the gain the nonlinear run could use, with a 5 Hz high-pass
# The weights of the author's synthesis (iff_multiop.m): F0 = s / (s + 1) on y, F1 = s / (s + 1e-3) on z.
THESIS_Y_WEIGHT_RAD_S = 1.0
THESIS_Z_WEIGHT_RAD_S = 1e-3
THESIS_BAND_HZ = (1.0, 1e5)           # the band of the thesis's sigma-bound figures (Figs. 59-62)
NEAR_OPTIMAL_DB = 0.5                 # near_optimal_range: gains whose cost is within this of the minimum

GAIN_MARGIN = 2.0                     # default: stable at the gains and at twice them (6 dB)
STABLE_RTOL = 1e-10                   # as lti.STABLE_RTOL


# --------------------------------------------------------------------------------------------------
# Operating points and law families
# --------------------------------------------------------------------------------------------------

@dataclass
class Problem:
    """The plants of one multi-OP assembly, split for fast loops; ``unique`` indexes the distinct ones
    (T/4 and 3T/4, 0 and T of the thesis's trajectory are mirror or identical poses: identical matrices
    are evaluated once).

    Args:
        plants: the operating points' split plants (same signals).
        times_s: the operating points' times on the motion, s.
        normaliser: the gains' normalisation k_s, N (Table 17).
        axial_stiffness: N/m of each active cable (for DVF and PPF).
        name: the assembly's name.
        intensity: the noise on w (see :func:`noise_intensity`); None: Table 19's.
        unique: the indices of the distinct plants (filled in).
        copies: for each plant, the index of its distinct twin (filled in).
        z_weight_rad_s: rad/s, the corner a of F1 = s / (s + a) the plants' z carry (None: unweighted).

    Raises:
        TuningError: no operating points, plants with other signals, or a bad normaliser.
    """

    plants: list[LoopPlant]
    times_s: list[float]
    normaliser: float                  # N: the gains' normalisation (k_s, Table 17)
    axial_stiffness: np.ndarray        # N/m of each active cable (for DVF and PPF)
    name: str = "P_a"
    intensity: dict | None = None      # the noise on w (see noise_intensity); None: Table 19's
    unique: list[int] = field(default_factory=list)
    copies: list[int] = field(default_factory=list)   # for each plant, the index of its unique twin
    z_weight_rad_s: float | None = None   # the plants' z carry F1 = s / (s + a) (thesis_structure)

    def __post_init__(self):
        if not self.plants:
            raise TuningError("no operating points")
        cables = self.plants[0].cables
        for p in self.plants:
            if p.cables != cables or p.w != self.plants[0].w or p.z != self.plants[0].z:
                raise TuningError(f"operating point {p.name} has other signals than {self.plants[0].name}")
        if not (np.isfinite(self.normaliser) and self.normaliser > 0):
            raise TuningError(f"normaliser must be a positive stiffness in N (got {self.normaliser!r})")
        self.axial_stiffness = np.broadcast_to(np.asarray(self.axial_stiffness, float), (len(cables),)).copy()
        self.unique, self.copies = [], []
        for i, p in enumerate(self.plants):
            twin = next((j for j in self.unique if _same_plant(p, self.plants[j])), None)
            if twin is None:
                self.unique.append(i)
                twin = i
            self.copies.append(twin)

    @classmethod
    def from_statespaces(cls, plants: list[control.StateSpace], times_s, normaliser: float, axial_stiffness,
                         name: str = "P_a") -> "Problem":
        """A problem from named plants (see :meth:`tensdrake.control.lti.LoopPlant.from_ss`).

        Args:
            plants: the operating points' plants.
            times_s: their times, s.
            normaliser: k_s, N.
            axial_stiffness: N/m of each active cable.
            name: the assembly's name.

        Returns:
            The problem.
        """
        return cls([LoopPlant.from_ss(p) for p in plants], list(times_s), float(normaliser), axial_stiffness, name)

    @property
    def cables(self) -> list[str]:
        """The loop cables' names."""
        return self.plants[0].cables

    def subset(self, indices) -> "Problem":
        """Some of the operating points.

        Args:
            indices: their indices.

        Returns:
            The problem on those.
        """
        return Problem([self.plants[i] for i in indices], [self.times_s[i] for i in indices], self.normaliser,
                       self.axial_stiffness, self.name, self.intensity, z_weight_rad_s=self.z_weight_rad_s)

    def with_output_weight(self, corner_rad_s: float = THESIS_Z_WEIGHT_RAD_S) -> "Problem":
        """Every operating point's performance outputs through F1(s) = s / (s + a) (the author's weight on
        z), appended to the plant: x_f' = -a x_f + z, z_F = z - a x_f, z = Cz x + Dzw w + Dzu u.

        Args:
            corner_rad_s: a, rad/s (> 0).

        Returns:
            The weighted problem.

        Raises:
            TuningError: outputs weighted already, or a bad corner.
        """
        if self.z_weight_rad_s is not None:
            raise TuningError(f"{self.name}: its outputs are weighted already")
        a = float(corner_rad_s)
        if not (np.isfinite(a) and a > 0):
            raise TuningError(f"output weight corner must be a positive frequency in rad/s (got {corner_rad_s!r})")
        out = []
        for lp in self.plants:
            nx, nz = lp.A.shape[0], lp.Cz.shape[0]
            A = np.block([[lp.A, np.zeros((nx, nz))], [lp.Cz, -a * np.eye(nz)]])
            Cz = np.hstack([lp.Cz, -a * np.eye(nz)])
            out.append(LoopPlant(A, np.vstack([lp.Bw, lp.Dzw]), np.vstack([lp.Bu, lp.Dzu]), Cz,
                                 np.hstack([lp.Cy, np.zeros((lp.Cy.shape[0], nz))]), lp.Dzw, lp.Dzu, lp.Dyw, lp.Dyu,
                                 lp.w, lp.u, lp.z, lp.y, lp.name))
        return Problem(out, self.times_s, self.normaliser, self.axial_stiffness, self.name, self.intensity,
                       z_weight_rad_s=a)


def _same_plant(a: LoopPlant, b: LoopPlant) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("A", "Bw", "Bu", "Cz", "Cy", "Dzw", "Dzu",
                                                                       "Dyw", "Dyu"))


class Law:
    """A family of controllers u = C(p) y over a parameter vector p (positive feedback), with the
    signal names of the plant's cables. ``log``: the searches run on log10 of p (gains over decades).

    Args:
        problem: the operating points' plants.
        highpass: put the force sensor's high-pass in front of the law.
        corner_hz: the high-pass's corner, Hz.
        zeta: its damping ratio.
        y_weight_rad_s: rad/s, the corner of F0 = s / (s + a) in front of the law (the thesis's weight),
            or None.
    """

    name = "law"
    units = ""
    log = True
    log_bounds = (-1.0, 7.0)     # the search box, log10 of the parameters

    def __init__(self, problem: Problem, highpass: bool = False, corner_hz: float = lawlib.FORCE_HIGHPASS_HZ,
                 zeta: float = lawlib.FORCE_HIGHPASS_ZETA, y_weight_rad_s: float | None = None):
        self.problem = problem
        self.cables = problem.cables
        self.highpass = bool(highpass)
        self.corner_hz, self.zeta = corner_hz, zeta
        self.y_weight_rad_s = None if y_weight_rad_s is None else float(y_weight_rad_s)

    n_params = 1

    def controller(self, p) -> control.StateSpace:
        """The controller at parameters p, with its filters.

        Args:
            p: the parameters (the law's units).

        Returns:
            The ``control.StateSpace`` (inputs ``y_<cable>``, outputs ``u_<cable>``).
        """
        K = self._law(np.asarray(p, float))
        if self.y_weight_rad_s is not None:
            K = behind_y_weight(K, self.y_weight_rad_s)
        return lawlib.with_highpass(K, self.corner_hz, self.zeta) if self.highpass else K

    def matrices(self, p) -> tuple:
        """Controller matrices (ordered by the plant's cables). Without an integrator to cancel, the
        high-pass goes in front by the series formula (no minimal realisation needed).

        Args:
            p: the parameters (the law's units).

        Returns:
            ``(Ak, Bk, Ck, Dk)``.
        """
        if self.y_weight_rad_s is not None:
            return controller_matrices(self.controller(p), self.cables)
        K = controller_matrices(self._law(np.asarray(p, float)), self.cables)
        if not self.highpass:
            return K
        if not hasattr(self, "_hp"):
            names = [f"y_{c}" for c in self.cables]
            H = highpass(len(names), self.corner_hz, self.zeta, inputs=names, outputs=names)
            self._hp = tuple(np.asarray(m, float) for m in (H.A, H.B, H.C, H.D))
        Ah, Bh, Ch, Dh = self._hp
        Ak, Bk, Ck, Dk = K
        A = np.block([[Ah, np.zeros((Ah.shape[0], Ak.shape[0]))], [Bk @ Ch, Ak]])
        return A, np.vstack([Bh, Bk @ Dh]), np.hstack([Dk @ Ch, Ck]), Dk @ Dh

    def _law(self, p) -> control.StateSpace:  # pragma: no cover - abstract
        raise NotImplementedError

    def describe(self, p) -> dict:
        """The law and its parameters as plain JSON values.

        Args:
            p: the parameters (the law's units).

        Returns:
            ``law``, ``params``, ``units``, ``highpass_Hz``, ``y_weight_rad_s``.
        """
        return {"law": self.name, "params": np.asarray(p, float).tolist(), "units": self.units,
                "highpass_Hz": self.corner_hz if self.highpass else None, "y_weight_rad_s": self.y_weight_rad_s}


def behind_y_weight(K: control.StateSpace, corner_rad_s: float = THESIS_Y_WEIGHT_RAD_S) -> control.StateSpace:
    """The law K behind F0(s) = s / (s + a) in every loop (the author's weight on y), as one minimal
    state space with K's signal names: F0's zero at s = 0 cancels K's integrators (IFF: g / (k_s s)
    becomes g / (k_s (s + a))); those poles, reached by no signal, are removed.

    Args:
        K: the law, inputs ``y_<cable>``.
        corner_rad_s: a, rad/s.

    Returns:
        The weighted law (``<K's name>+F0``).
    """
    y = [str(n) for n in K.input_labels]
    F0 = weight_highpass(len(y), corner_rad_s, inputs=y, outputs=[f"{n}_F0" for n in y], name="F0")
    Kin = control.ss(K.A, K.B, K.C, K.D, inputs=[f"{n}_F0" for n in y], outputs=list(K.output_labels))
    series = control.interconnect([F0, Kin], inplist=y, outlist=list(K.output_labels), inputs=y,
                                  outputs=list(K.output_labels), name=f"{K.name}+F0")
    A = np.asarray(K.A)
    integrators = int(np.sum(np.abs(np.linalg.eigvals(A)) < 1e-12)) if A.size else 0
    return lawlib.minimal(series, expected_removed=integrators)


class _LinearGainLaw(Law):
    """Laws whose gains scale the controller's input: C(g) = C(1) diag(g) (IFF and the central law:
    the gain passes through the high-pass and the integrator unchanged). Matrices are built once."""

    def __init__(self, problem, highpass=False, **kw):
        super().__init__(problem, highpass, **kw)
        self._unit = controller_matrices(self.controller(self.unit_params()), self.cables)

    def unit_params(self) -> np.ndarray:
        """The parameters whose gain matrix is the identity."""
        return np.ones(self.n_params)

    def gain_matrix(self, p) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def matrices(self, p) -> tuple:
        A, B, C, D = self._unit
        G = self.gain_matrix(np.asarray(p, float))
        return A, B @ G, C, D @ G


class SingleIFF(_LinearGainLaw):
    """One gain g (m/s) for every loop: C0 = g / (s k_s) I (Table 17)."""
    name, units, n_params = "single", "m/s", 1

    def _law(self, p):
        return iff_controller(float(p[0]), [self.problem.normaliser] * len(self.cables), self.cables)

    def gain_matrix(self, p):
        """The gain matrix g I.

        Args:
            p: [g], m/s.

        Returns:
            g I, (n, n).
        """
        return p[0] * np.eye(len(self.cables))


class MultiIFF(_LinearGainLaw):
    """One gain per loop: C0 = diag(k) / (s k_s) (Table 17)."""
    name, units = "multi", "m/s"

    @property
    def n_params(self):
        """One gain per loop."""
        return len(self.cables)

    def _law(self, p):
        return iff_controller(p, [self.problem.normaliser] * len(self.cables), self.cables)

    def gain_matrix(self, p):
        """The gain matrix diag(p).

        Args:
            p: the gains, m/s, one per loop.

        Returns:
            diag(p).
        """
        return np.diag(p)


class CentralIFF(_LinearGainLaw):
    """A full gain matrix G (m/s), row-major in p: C0 = G / (s k_s) (the centralised law of eqs. 3.2-3.7)."""
    name, units, log = "central", "m/s", False

    @property
    def n_params(self):
        """n^2: the whole matrix."""
        return len(self.cables) ** 2

    def _law(self, p):
        n = len(self.cables)
        return lawlib.central_controller(np.reshape(p, (n, n)), self.problem.normaliser, self.cables)

    def gain_matrix(self, p):
        """G from its row-major entries.

        Args:
            p: G's entries, row-major, m/s.

        Returns:
            G, (n, n).
        """
        n = len(self.cables)
        return np.reshape(p, (n, n))

    def unit_params(self):
        """The identity matrix's entries.

        Returns:
            I, row-major.
        """
        return np.eye(len(self.cables)).ravel()


class SingleDVF(Law):
    """Direct velocity feedback, one damper coefficient g (N s/m) for every active cable."""
    name, units = "dvf", "N s/m"
    log_bounds = (-1.0, 6.0)

    def _law(self, p):
        return lawlib.dvf_controller(float(p[0]), self.problem.axial_stiffness, self.cables)


class SinglePPF(Law):
    """Positive position feedback, one gain g (dimensionless, < 1) for every loop, the filter tuned to
    ``frequency_hz`` (default: the lowest open-loop mode over the operating points).

    Args:
        problem: the operating points' plants.
        highpass: put the force sensor's high-pass in front of the law.
        frequency_hz: the filter's frequency, Hz (None: :func:`first_mode_hz`).
        damping: the filter's damping ratio.
        **kw: :class:`Law`'s ``corner_hz``, ``zeta``, ``y_weight_rad_s``.
    """
    name, units = "ppf", "1"
    log_bounds = (-6.0, np.log10(0.999))     # g < 1: above, the filter itself is unstable

    def __init__(self, problem, highpass=False, frequency_hz: float | None = None,
                 damping: float = lawlib.PPF_DAMPING, **kw):
        self.frequency_hz = frequency_hz if frequency_hz is not None else first_mode_hz(problem)
        self.damping = damping
        super().__init__(problem, highpass, **kw)

    def _law(self, p):
        return lawlib.ppf_controller(float(p[0]), self.problem.axial_stiffness, self.frequency_hz, self.cables,
                                     self.damping)

    def describe(self, p):
        """As :meth:`Law.describe`, with the filter's frequency and damping.

        Args:
            p: [g].

        Returns:
            The description.
        """
        d = super().describe(p)
        d.update({"filter_Hz": float(self.frequency_hz), "filter_damping": float(self.damping)})
        return d


LAWS = registry.FAMILIES   # {the tuner's name: Law subclass} of every registered loop law (single, multi, dvf, ...)


def thesis_structure(problem: Problem, law: str, highpass: bool = False,
                     corner_hz: float = lawlib.FORCE_HIGHPASS_HZ, zeta: float = lawlib.FORCE_HIGHPASS_ZETA,
                     y_weight_rad_s: float = THESIS_Y_WEIGHT_RAD_S,
                     z_weight_rad_s: float = THESIS_Z_WEIGHT_RAD_S) -> tuple[Problem, Law]:
    """The author's synthesis structure (``iff_multiop.m``): the problem with F1 = s / (s + 1e-3) on
    every z, and the law ``single`` or ``multi`` behind F0 = s / (s + 1) on every y. ``tune(...,
    as_thesis=True)`` runs on it; its stability is that loop's.

    Args:
        problem: the operating points' plants.
        law: ``single`` or ``multi``.
        highpass: put the force sensor's high-pass in front of the law too.
        corner_hz: the high-pass's corner, Hz.
        zeta: its damping ratio.
        y_weight_rad_s: F0's corner, rad/s.
        z_weight_rad_s: F1's corner, rad/s.

    Returns:
        ``(problem, law)``: the weighted problem and the law behind F0.

    Raises:
        TuningError: another law.
    """
    if law not in ("single", "multi"):
        raise TuningError(f"the thesis tuned single- and multi-gain IFF only (got {law!r})")
    weighted = problem if problem.z_weight_rad_s is not None else problem.with_output_weight(z_weight_rad_s)
    return weighted, LAWS[law](weighted, highpass=highpass, corner_hz=corner_hz, zeta=zeta,
                               y_weight_rad_s=y_weight_rad_s)


def is_thesis_structure(problem: Problem, law: Law) -> bool:
    """Whether ``problem`` and ``law`` carry the thesis's weights (F1 on the outputs, F0 on the tensions),
    as :func:`thesis_structure` makes them.

    Args:
        problem: the operating points' plants.
        law: the law.

    Returns:
        True if both weights are there.
    """
    return problem.z_weight_rad_s is not None and law.y_weight_rad_s is not None


def first_mode_hz(problem: Problem) -> float:
    """The lowest lightly damped structural pole (Hz) over the operating points' open loops.

    Args:
        problem: the operating points' plants.

    Returns:
        The frequency, Hz.
    """
    f = []
    for i in problem.unique:
        p = np.linalg.eigvals(problem.plants[i].A)
        p = p[(p.imag > 1.0) & (-p.real < 0.5 * np.abs(p))]
        f.append(np.min(np.abs(p)) / (2 * np.pi))
    return float(min(f))


# --------------------------------------------------------------------------------------------------
# Evaluation
# --------------------------------------------------------------------------------------------------

@dataclass
class Evaluation:
    """Every operating point's loop judged (:func:`evaluate`).

    Args:
        peaks: the L-infinity norm w -> z per operating point (absolute).
        peak_rad_s: its frequency, rad/s.
        max_real: the largest real part of the closed-loop poles per operating point, rad/s.
        stable: per operating point.
    """
    peaks: np.ndarray            # L-infinity norm w -> z per operating point (absolute)
    peak_rad_s: np.ndarray       # its frequency
    max_real: np.ndarray         # largest real part of the closed-loop poles per operating point (rad/s)
    stable: np.ndarray           # per operating point

    @property
    def peak(self) -> float:
        """The largest peak over the operating points."""
        return float(np.max(self.peaks))

    @property
    def peak_dB(self) -> float:
        """That peak, dB."""
        return db(self.peak)

    @property
    def stable_all(self) -> bool:
        """Every operating point's loop is stable."""
        return bool(np.all(self.stable))


def _loop_poles(A) -> np.ndarray:
    return np.linalg.eigvals(A)


def _is_stable(poles) -> tuple[bool, float]:
    mr = float(np.max(poles.real))
    return mr < -STABLE_RTOL * float(np.max(np.abs(poles))), mr


def prune(K: tuple) -> tuple:
    """Controller matrices without the states no input reaches (structurally: a zero-gain integrator,
    e.g. IFF at g = 0, is no loop; its stroke just keeps its initial value).

    Args:
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.

    Returns:
        The pruned matrices.
    """
    A, B, C, D = K
    reached = np.any(B != 0, axis=1)
    while True:
        more = reached | np.any(A[:, reached] != 0, axis=1)
        if np.array_equal(more, reached):
            break
        reached = more
    if reached.all():
        return K
    k = np.where(reached)[0]
    return A[np.ix_(k, k)], B[k], C[:, k], D


def evaluate(problem: Problem, K: tuple, need_peak: bool = True, band_hz: tuple | None = None) -> Evaluation:
    """Peak gain (over ``band_hz`` only if given) and stability of every operating point's loop with
    controller matrices K.

    Args:
        problem: the operating points' plants.
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.
        need_peak: compute the peaks (False: stability only, peaks NaN).
        band_hz: (lo, hi), Hz, or None (all frequencies).

    Returns:
        The :class:`Evaluation`.
    """
    K = prune(K)
    band = None if band_hz is None else (2 * np.pi * band_hz[0], 2 * np.pi * band_hz[1])
    n = len(problem.plants)
    peaks, freqs, mr, st = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n), np.zeros(n, bool)
    cache = {}
    for i, lp in enumerate(problem.plants):
        j = problem.copies[i]
        if j not in cache:
            A, B, C, D = lp.close(*K)
            fr = FrequencyResponse(A, B, C, D)       # its Schur form gives the poles too
            ok, m = _is_stable(fr.poles)
            pk = _peak(fr, 3, band) if need_peak else (np.nan, np.nan)
            cache[j] = (pk, m, ok)
        (pk, w), m, ok = cache[j]
        peaks[i], freqs[i], mr[i], st[i] = pk, w, m, ok
    return Evaluation(peaks, freqs, mr, st)


def stable_at(problem: Problem, K: tuple) -> tuple[bool, float]:
    """(stable at every operating point, largest real part over them) for controller matrices K.

    Args:
        problem: the operating points' plants.
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.

    Returns:
        ``(stable, max_real)``, rad/s.
    """
    worst, ok = -np.inf, True
    K = prune(K)
    for j in problem.unique:
        A = problem.plants[j].close(*K)[0]
        s, m = _is_stable(_loop_poles(A))
        ok &= s
        worst = max(worst, m)
    return ok, worst


def open_loop(problem: Problem) -> Evaluation:
    """The open loop's evaluation (peak of w -> z and stability) at every operating point.

    Args:
        problem: the operating points' plants.

    Returns:
        The :class:`Evaluation`.
    """
    n = len(problem.plants)
    out = [None] * n
    for i, lp in enumerate(problem.plants):
        j = problem.copies[i]
        if out[j] is None:
            A, B, C, D = lp.open_loop()
            fr = FrequencyResponse(A, B, C, D)
            out[j] = (_peak(fr, 3), *_is_stable(fr.poles))
        out[i] = out[j]
    return Evaluation(np.array([o[0][0] for o in out]), np.array([o[0][1] for o in out]),
                      np.array([o[2] for o in out]), np.array([o[1] for o in out]))


# --------------------------------------------------------------------------------------------------
# Searches
# --------------------------------------------------------------------------------------------------

@dataclass
class TuneResult:
    """The result of :func:`tune` (or :func:`central_lq`).

    Args:
        law: the law's tuner name.
        params: the parameters found (None: no stable parameters found).
        units: their unit.
        hinf_open_dB: the open loop's peak, dB.
        hinf_closed_dB: the closed loop's, dB (None without parameters).
        evaluation: the closed loop's :class:`Evaluation` (None without parameters).
        feasible: stable (with the margin) at the parameters.
        method: the search.
        as_thesis: the thesis's search.
        highpass: the law had the high-pass.
        evaluations: cost evaluations.
        wall_s: wall time, s.
        gain_margin: the margin asked for (None for the thesis's search).
        upward_gain_margin: the factor on every gain that first destabilises an operating point.
        starts: per start: where it began and ended.
        message: what the search said.
        describe: the law's description (:meth:`Law.describe`).
    """
    law: str
    params: np.ndarray | None            # None: no stable parameters found
    units: str
    hinf_open_dB: float
    hinf_closed_dB: float | None
    evaluation: Evaluation | None
    feasible: bool
    method: str
    as_thesis: bool
    highpass: bool
    evaluations: int
    wall_s: float
    gain_margin: float | None
    upward_gain_margin: float | None     # factor on every gain that first destabilises an operating point
    starts: list[dict] = field(default_factory=list)
    message: str = ""
    describe: dict = field(default_factory=dict)


class _Counter:
    def __init__(self, fn):
        self.fn, self.n = fn, 0

    def __call__(self, x):
        self.n += 1
        return self.fn(x)


def _to_params(law: Law, x):
    x = np.asarray(x, float)
    return 10.0 ** x if law.log else x


def _fminsearch(fun, x0, maxfev=None):
    """scipy's Nelder-Mead with MATLAB fminsearch's start and stopping rules (TolX = TolFun = 1e-4,
    200 n evaluations and iterations, simplex x0 + 5 % per coordinate, 0.00025 for a zero one)."""
    x0 = np.atleast_1d(np.asarray(x0, float))
    n = x0.size
    simplex = [x0.copy()]
    for i in range(n):
        v = x0.copy()
        v[i] = v[i] * 1.05 if v[i] != 0 else 0.00025
        simplex.append(v)
    return minimize(fun, x0, method="Nelder-Mead",
                    options={"initial_simplex": np.array(simplex), "xatol": 1e-4, "fatol": 1e-4,
                             "maxiter": 200 * n, "maxfev": maxfev or 200 * n})


def upward_gain_margin(problem: Problem, law: Law, params, limit: float = 1e4) -> float | None:
    """The factor a >= 1 on every parameter at which an operating point first goes unstable (bisection on
    a log scale after a scan; None if stable up to ``limit``, nan if unstable at a = 1).

    Args:
        problem: the operating points' plants.
        law: the law.
        params: its parameters.
        limit: the largest factor tried.

    Returns:
        The factor, None or nan.
    """
    params = np.asarray(params, float)
    if not stable_at(problem, law.matrices(params))[0]:
        return float("nan")
    def stable(a):
        try:
            return stable_at(problem, law.matrices(params * a))[0]
        except ValueError:       # not buildable there (PPF at g >= 1)
            return False

    factors = np.logspace(0, np.log10(limit), 25)[1:]
    lo = 1.0
    for a in factors:
        if not stable(a):
            hi = a
            for _ in range(30):
                mid = np.sqrt(lo * hi)
                if stable(mid):
                    lo = mid
                else:
                    hi = mid
                if hi / lo < 1 + 1e-4:
                    break
            return float(lo)
        lo = a
    return None


def _stable_with_margin(problem, law, params, margin) -> tuple[bool, float]:
    """Stable at params and at margin x params: (both, the worst largest real part). (The upward gain
    margin reported with a result is found by a scan and bisection, not assumed from these two.)"""
    worst, ok = -np.inf, True
    for a in ([1.0] if margin <= 1 else [1.0, margin]):
        try:
            s, m = stable_at(problem, law.matrices(np.asarray(params) * a))
        except ValueError:       # not buildable there (PPF at g >= 1)
            return False, np.inf
        ok &= s
        worst = max(worst, m)
        if not ok:
            break
    return ok, worst


def _stable_scaled(problem, law, params, factor) -> bool:
    try:
        return stable_at(problem, law.matrices(np.asarray(params) * factor))[0]
    except ValueError:       # not buildable there (PPF at g >= 1)
        return False


def tune(problem: Problem, law: Law, as_thesis: bool = False, method: str = "nelder-mead", x0=None,
         gain_margin: float = GAIN_MARGIN, starts: int = 4, seed: int = 0, progress=None,
         max_evaluations: int | None = None, stroke_rms: float | None = None,
         trajectory: "LoopTensions | None" = None, stroke_peak: float | None = None) -> TuneResult:
    """H-infinity-optimal parameters of ``law`` over the operating points of ``problem`` (module docstring).

    ``x0``: the start (parameters, not logs; default: 0 as the thesis for one gain, the single-gain
    optimum for multi-gain laws, computed here). ``starts``: NLopt starts (the first is x0).
    ``max_evaluations``: a cap on the cost evaluations of a multi-parameter search (per start).
    ``stroke_rms``: the default search also keeps the RMS stroke under Table 19's noise below this (m;
    the piezo's range / 3 keeps 3 sigma inside it), the linear part of "gains that hold in the
    nonlinear run". ``trajectory`` and ``stroke_peak``: also keep the strokes the law commands in answer
    to the loop cables' own tension history along the motion (:func:`trajectory_strokes`) within
    +-``stroke_peak`` (m), the part that makes the feedback set-up (thesis-ctc-unlimited) collapse
    (docs/guide/station.md). ``progress``: a
    callable taking the number of evaluations so far (a tqdm update).

    Args:
        problem: the operating points' plants.
        law: the law family.
        as_thesis: the thesis's unconstrained search (on :func:`thesis_structure`).
        method: ``nelder-mead`` or ``nlopt``.
        x0: the start, or None.
        gain_margin: the factor >= 1 the gains must stay stable at.
        starts: NLopt starts.
        seed: NLopt starts' random seed.
        progress: a callable, or None.
        max_evaluations: a cap per start, or None.
        stroke_rms: m, or None.
        trajectory: the loop cables' tensions along the motion (:class:`LoopTensions`), or None.
        stroke_peak: m, with ``trajectory``.

    Returns:
        The :class:`TuneResult`.

    Raises:
        TuningError: settings out of range or that do not fit together.
    """
    if stroke_rms is not None and not (np.isfinite(stroke_rms) and stroke_rms > 0):
        raise TuningError(f"stroke limit must be a positive RMS stroke in m (got {stroke_rms!r})")
    if (trajectory is None) != (stroke_peak is None):
        raise TuningError("a trajectory stroke limit needs both the loop tensions and the peak stroke")
    if stroke_peak is not None and not (np.isfinite(stroke_peak) and stroke_peak > 0):
        raise TuningError(f"trajectory stroke limit must be a positive stroke in m (got {stroke_peak!r})")
    if trajectory is not None and list(trajectory.cables) != list(problem.cables):
        raise TuningError(f"loop tensions of cables {list(trajectory.cables)}, the plant's loops are {problem.cables}")
    if trajectory is not None and (as_thesis or method != "nelder-mead"):
        raise TuningError("the trajectory stroke limit applies to the default search (not --as-thesis or nlopt)")
    peak = None if trajectory is None else (trajectory, stroke_peak)
    if method not in ("nelder-mead", "nlopt"):
        raise TuningError(f"method must be 'nelder-mead' or 'nlopt' (got {method!r})")
    if as_thesis and not is_thesis_structure(problem, law):
        raise TuningError("the thesis's search runs on its author's structure (F0 on y, F1 on z): pass "
                          "tuning.thesis_structure(problem, law_name)")
    if not (np.isfinite(gain_margin) and gain_margin >= 1.0):
        raise TuningError(f"gain margin must be a factor >= 1 (got {gain_margin!r})")
    t0 = time.perf_counter()
    with threadpool_limits(1, user_api="blas"):   # 60-state loops: BLAS threads only add overhead
        open_ev = open_loop(problem)
        if as_thesis and method == "nlopt":      # the thesis's cost, unconstrained, from several starts
            res = _tune_nlopt(problem, law, x0, 1.0, starts, seed, progress, max_evaluations, constrained=False)
        elif as_thesis:
            res = _tune_as_thesis(problem, law, x0, progress)
        elif method == "nlopt":
            res = _tune_nlopt(problem, law, x0, gain_margin, starts, seed, progress, max_evaluations)
        else:
            res = _tune_constrained(problem, law, x0, gain_margin, progress, max_evaluations, stroke_rms, peak)
        params, n_eval, starts_info, message = res
        ev = None if params is None else evaluate(problem, law.matrices(params))
        ugm = None
        if params is not None and ev.stable_all:
            ugm = upward_gain_margin(problem, law, params)
    return TuneResult(law.name, params, law.units, open_ev.peak_dB, None if ev is None else ev.peak_dB, ev,
                      params is not None, method, as_thesis, law.highpass,
                      n_eval, time.perf_counter() - t0, None if as_thesis else gain_margin, ugm, starts_info,
                      message, {} if params is None else law.describe(params))


def _single_like(problem, law) -> "SingleIFF":
    """The single-gain law with ``law``'s filters (the multi-gain searches start from its optimum)."""
    return SingleIFF(problem, law.highpass, corner_hz=law.corner_hz, zeta=law.zeta, y_weight_rad_s=law.y_weight_rad_s)


def _tune_as_thesis(problem, law, x0, progress):
    """fminsearch on the raw parameters, cost = peak of the sigma bound over all operating points."""
    def cost(x):   # gains are >= 0 in the law; the simplex may step below
        v = evaluate(problem, law.matrices(np.abs(x))).peak
        if progress:
            progress(1)
        return v
    if x0 is None:
        x0 = np.zeros(law.n_params) if law.n_params == 1 else None
    if x0 is None:
        single = _single_like(problem, law)
        s_params, n0, _, _ = _tune_as_thesis(problem, single, None, progress)
        x0 = np.full(law.n_params, s_params[0])
    else:
        n0 = 0
    f = _Counter(cost)
    r = _fminsearch(f, np.asarray(x0, float))
    return np.abs(r.x), f.n + n0, [{"x0": np.asarray(x0, float).tolist(), "params": np.abs(r.x).tolist(),
                                    "peak_dB": db(r.fun), "evaluations": f.n, "message": r.message}], ""


def _stable_interval_1d(problem, law, margin) -> tuple[float | None, float | None]:
    """For a one-parameter law: (bottom of the box, the largest log10 p such that the loop is stable from
    the bottom up to margin x p), by a scan up the box and bisection on the first instability; (None,
    None) when even the box's smallest gain is unstable."""
    lo_b, hi_b = law.log_bounds

    def stable(x):
        try:
            return stable_at(problem, law.matrices(_to_params(law, [x])))[0]
        except ValueError:       # a law that cannot be built there (PPF at g >= 1) is not allowed
            return False

    grid = np.linspace(lo_b, hi_b + np.log10(margin), 33)
    if not stable(grid[0]):
        return None, None
    a, b = grid[0], None
    for x in grid[1:]:
        if not stable(x):
            b = x
            break
        a = x
    if b is not None:
        while b - a > 1e-4:
            m = 0.5 * (a + b)
            a, b = (m, b) if stable(m) else (a, m)
    top = a - np.log10(margin)
    if top < grid[0]:
        return None, None
    return lo_b, min(top, hi_b)


def _infeasible_message(problem, law, margin) -> str:
    diag = dc_diagnosis(problem)
    z = max((max(d["rhp_zeros_rad_s"], default=0.0) for d in diag), default=0.0)
    text = (f"no {law.name} parameters give a loop stable at every operating point"
            + (f" (with a gain margin of {margin:g})" if margin > 1 else ""))
    unstable = open_loop_instability(problem)
    if unstable:
        worst = max(r for _, r in unstable)
        return (text + f": the plant itself is unstable without the loop at {len(unstable)} of {len(problem.plants)} "
                f"operating points (t = {', '.join(f'{t:g}' for t, _ in unstable)} s; largest real part {worst:.3g} "
                f"1/s, doubling in {np.log(2) / worst:.3g} s), which a loop on these cables does not stabilise")
    if law.name in ("single", "multi", "central") and not law.highpass:
        text += (f": the integrators' poles at s = 0 move into the right half-plane for any gain (G_yu(0) has "
                 f"positive eigenvalues at {sum(d['dc_gain_positive'] > 0 for d in diag)} of {len(diag)} operating "
                 f"points; real transmission zeros up to +{z:.1f} rad/s: the structure with the active cables' "
                 f"stiffness removed is a mechanism gravity destabilises); the force high-pass removes DC "
                 f"(--with-highpass), --as-thesis reproduces the thesis's unconstrained search")
    return text


@dataclass
class LoopTensions:
    """The loop cables' tensions along the motion (N, one column per cable, in ``cables`` order) at
    ``times_s``: what the trajectory control makes them carry, e.g. inverse dynamics along the reference
    or the log of a run of the CTC alone.

    Args:
        times_s: evenly spaced, increasing, >= 3 samples, s.
        tensions: (samples, cables), N.
        cables: the loop cables' names.
        source: where the tensions come from.

    Raises:
        TuningError: a bad table.
    """
    times_s: np.ndarray
    tensions: np.ndarray
    cables: list[str]
    source: str = ""

    def __post_init__(self):
        self.times_s = np.asarray(self.times_s, float)
        self.tensions = np.atleast_2d(np.asarray(self.tensions, float))
        t, F = self.times_s, self.tensions
        if t.ndim != 1 or len(t) < 3 or F.shape != (len(t), len(self.cables)):
            raise TuningError(f"loop tensions: need a time vector (>= 3 samples) and a {len(t)} x {len(self.cables)} "
                              f"tension table (got {F.shape})")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(F))):
            raise TuningError("loop tensions: times and tensions must be finite")
        dt = np.diff(t)
        if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * dt.mean():
            raise TuningError("loop tensions: the times must be evenly spaced and increasing")


def trajectory_strokes(law: Law, params, history: LoopTensions) -> np.ndarray:
    """The strokes (m; samples x loops) the law commands in answer to the loop cables' own tensions along
    the motion: the controller (high-pass included) simulated on F(t), from rest (zero states) at the
    first sample, as the station starts. With the high-pass and the integrator, IFF turns the slow
    tension changes of the motion into strokes, (g / k_s) dF/dt / omega_c^2 for a ramp; near the fold at
    the cycle's peak the tensions change fast and the strokes reach hundreds of um at g = 70 (docs/guide/station.md).

    Args:
        law: the law.
        params: its parameters.
        history: the loop cables' tensions along the motion.

    Returns:
        The strokes, (samples, loops), m.
    """
    Ak, Bk, Ck, Dk = law.matrices(params)
    sys = control.ss(Ak, Bk, Ck, Dk) if Ak.shape[0] else control.ss([], [], [], Dk)
    r = control.forced_response(sys, history.times_s, history.tensions.T)
    return np.atleast_2d(r.outputs).reshape(len(law.cables), -1).T


def trajectory_stroke_peak(law: Law, params, history: LoopTensions) -> float:
    """max over time and loops of abs(trajectory stroke) (m).

    Args:
        law: the law.
        params: its parameters.
        history: the loop cables' tensions along the motion.

    Returns:
        The peak stroke, m.
    """
    return float(np.max(np.abs(trajectory_strokes(law, params, history))))


def rms_stroke(problem: Problem, K: tuple, intensity: dict | None = None) -> float:
    """The largest RMS stroke (m) over the operating points and loops under white noise on w (Table 19's
    intensity by default): sqrt(diag(C_u X C_u^T)), A X + X A^T + B W B^T = 0; inf if a loop is unstable.

    Args:
        problem: the operating points' plants.
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.
        intensity: the noise intensity per disturbance-name prefix (None: the problem's, else Table 19's).

    Returns:
        The RMS stroke, m.
    """
    K = prune(K)
    Ak, Bk, Ck, Dk = K
    W = np.diag(noise_intensity(problem, intensity))
    worst = 0.0
    for j in problem.unique:
        lp = problem.plants[j]
        A, B, _, _ = lp.close(*K)
        if not _is_stable(np.linalg.eigvals(A))[0]:
            return np.inf
        X = scipy.linalg.solve_continuous_lyapunov(A, -B @ W @ B.T)
        Mu = np.hstack([np.zeros((Ck.shape[0], lp.A.shape[0])), Ck])
        worst = max(worst, float(np.sqrt(np.max(np.diag(Mu @ X @ Mu.T)))))
    return worst


def _tune_constrained(problem, law, x0, margin, progress, max_evaluations=None, stroke_rms=None, peak=None):
    counter = {"n": 0}

    def within_stroke(p):
        if peak is not None and trajectory_stroke_peak(law, p, peak[0]) > peak[1]:
            return False
        return stroke_rms is None or rms_stroke(problem, law.matrices(p)) <= stroke_rms

    def cost_log(x, checked=False):
        counter["n"] += 1
        if progress:
            progress(1)
        p = _to_params(law, x)
        ev = evaluate(problem, law.matrices(p))
        if not checked and not (ev.stable_all and (margin <= 1 or _stable_scaled(problem, law, p, margin))
                                and within_stroke(p)):
            return np.inf
        return ev.peak

    if law.n_params == 1:
        lo, hi = _stable_interval_1d(problem, law, margin)
        if hi is not None and (stroke_rms is not None or peak is not None) and not within_stroke(_to_params(law, [hi])):
            # the RMS stroke grows with the gain: bisection for the largest gain within the limit
            if not within_stroke(_to_params(law, [lo])):
                return None, counter["n"], [], (f"even the smallest {law.name} gain asks more stroke than allowed "
                                                f"(RMS under the noise / peak along the trajectory)")
            a, b = lo, hi
            while b - a > 1e-4:
                m = 0.5 * (a + b)
                a, b = (m, b) if within_stroke(_to_params(law, [m])) else (a, m)
            hi = a
        if hi is None:
            return None, counter["n"], [], _infeasible_message(problem, law, margin)
        # brute force over the stable interval, then Brent's method on the best bracket
        # (inside [lo, hi] every gain is stable with the margin: the interval was found that way)
        grid = np.linspace(lo, hi, 25)
        vals = np.array([cost_log([x], checked=True) for x in grid])
        k = int(np.argmin(vals))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        r = minimize_scalar(lambda x: cost_log([x], checked=True), bounds=(a, b), method="bounded",
                            options={"xatol": 1e-5})
        best_x, best_f = (r.x, r.fun) if r.fun <= vals[k] else (grid[k], vals[k])
        params = _to_params(law, [best_x])
        scan = {"log10_grid": grid.tolist(), "peak_dB": [db(v) if np.isfinite(v) else None for v in vals],
                "stable_upper_log10": float(hi)}
        return params, counter["n"], [{"x0": None, "params": params.tolist(), "peak_dB": db(best_f), "scan": scan}], ""
    # several parameters: Nelder-Mead in log10 from the single-gain optimum (unstable points rejected)
    if x0 is None:
        single = _single_like(problem, law)
        sp, n0, _, msg = _tune_constrained(problem, single, None, margin, progress, stroke_rms=stroke_rms, peak=peak)
        counter["n"] += n0
        if sp is None:
            return None, counter["n"], [], _infeasible_message(problem, law, margin)
        x0 = np.full(law.n_params, sp[0]) if law.name != "central" else (sp[0] * np.eye(len(law.cables))).ravel()
    x0 = np.asarray(x0, float)
    start = np.log10(x0) if law.log else x0
    if not np.isfinite(cost_log(start)):
        return None, counter["n"], [], _infeasible_message(problem, law, margin)
    simplex = [start] + [start + np.eye(len(start))[i] * (0.05 if law.log else 0.05 * max(abs(start[i]), 1.0))
                         for i in range(len(start))]
    r = minimize(cost_log, start, method="Nelder-Mead",
                 options={"initial_simplex": np.array(simplex), "xatol": 1e-3, "fatol": 1e-5 * abs(cost_log(start)),
                          "maxiter": 200 * len(start), "maxfev": max_evaluations or 200 * len(start),
                          "adaptive": len(start) > 2})
    params = _to_params(law, r.x)
    return params, counter["n"], [{"x0": x0.tolist(), "params": params.tolist(), "peak_dB": db(r.fun),
                                   "message": r.message}], ""


def _tune_nlopt(problem, law, x0, margin, n_starts, seed, progress, max_evaluations=None, constrained=True):
    """COBYLA through Drake's NloptSolver from several starts, over log10 of the gains in the box, with
    the stability constraint max Re(pole) <= 0 (at the gains and margin x the gains); ``constrained=False``:
    the thesis's cost alone (BOBYQA, bounds only), to see whether its optimum is global."""

    if not law.log:
        raise TuningError(f"the NLopt search runs on log10 of positive gains; law {law.name!r} has other parameters")
    n = law.n_params
    counter = {"n": 0}

    def values(v):
        return np.array([a.value() if isinstance(a, AutoDiffXd) else float(a) for a in v])

    def wrap(f, v):    # NloptSolver calls with AutoDiffXd; the LN_ algorithms ignore the gradient
        return AutoDiffXd(f, np.zeros(len(v))) if isinstance(v[0], AutoDiffXd) else f


    def cost(v):
        counter["n"] += 1
        if progress:
            progress(1)
        return wrap(db(evaluate(problem, law.matrices(10.0 ** values(v))).peak), v)

    def constraint(v):
        ok, worst = _stable_with_margin(problem, law, 10.0 ** values(v), margin)
        return np.array([wrap(worst, v)])

    if x0 is None:
        single = _single_like(problem, law)
        if constrained:
            sp, n0, _, _ = _tune_constrained(problem, single, None, margin, progress)
        else:
            sp, n0, _, _ = _tune_as_thesis(problem, single, None, progress)
        counter["n"] += n0
        if sp is None:
            return None, counter["n"], [], _infeasible_message(problem, law, margin)
        x0 = np.full(n, sp[0])
    rng = np.random.default_rng(seed)
    first = np.log10(np.asarray(x0, float).ravel())
    lo_b, hi_b = law.log_bounds
    starts = [first] + [np.clip(first + rng.uniform(-1.0, 0.3, size=n), lo_b, hi_b) for _ in range(max(n_starts - 1, 0))]
    solver = NloptSolver()
    best, info = None, []
    for s in starts:
        prog = MathematicalProgram()
        x = prog.NewContinuousVariables(n, "log10_gain")
        prog.AddBoundingBoxConstraint(np.full(n, lo_b), np.full(n, hi_b), x)
        prog.AddCost(cost, vars=x)
        if constrained:
            # real parts are in rad/s: feasible below -1e-6 rad/s (well inside round-off of the eigenvalues)
            prog.AddConstraint(constraint, lb=[-np.inf], ub=[-1e-6], vars=x)
        opts = SolverOptions()
        opts.SetOption(solver.id(), NloptSolver.AlgorithmName(), "LN_COBYLA" if constrained else "LN_BOBYQA")
        opts.SetOption(solver.id(), NloptSolver.MaxEvalName(), int(max_evaluations or 150 * n))
        opts.SetOption(solver.id(), NloptSolver.XRelativeToleranceName(), 1e-5)
        before = counter["n"]
        r = solver.Solve(prog, s, opts)
        xs = np.asarray(r.GetSolution(x), float)
        p = 10.0 ** xs
        ok, _ = _stable_with_margin(problem, law, p, margin) if constrained else (True, None)
        f = evaluate(problem, law.matrices(p)).peak_dB
        info.append({"x0": (10.0 ** s).tolist(), "params": p.tolist(), "peak_dB": f, "stable_with_margin": bool(ok),
                     "evaluations": counter["n"] - before, "result": str(r.get_solution_result())})
        if ok and (best is None or f < best[1]):
            best = (p, f)
    if best is None:
        return None, counter["n"], info, _infeasible_message(problem, law, margin)
    return best[0], counter["n"], info, ""


# --------------------------------------------------------------------------------------------------
# What is read off a tuned loop
# --------------------------------------------------------------------------------------------------

def open_loop_instability(problem: Problem) -> list[tuple[float, float]]:
    """(time s, largest real part 1/s) of each operating point whose plant is unstable without the loop
    (a pole right of 1e-9 x its largest pole magnitude): no loop is sought to stabilise it.

    Args:
        problem: the operating points' plants.

    Returns:
        ``(time, max_real)`` pairs.
    """
    out = []
    for i, lp in enumerate(problem.plants):
        ev = np.linalg.eigvals(lp.A)
        if ev.size and ev.real.max() > 1e-9 * max(1.0, float(np.abs(ev).max())):
            out.append((float(problem.times_s[i]), float(ev.real.max())))
    return out


def dc_diagnosis(problem: Problem) -> list[dict]:
    """Per operating point: the eigenvalues of the static stroke-to-tension gain G_yu(0) (N/m) and the
    real right-half-plane transmission zeros of G_yu (rad/s): where the integrators' poles go.

    Args:
        problem: the operating points' plants.

    Returns:
        One dict per operating point.
    """
    out = []
    for i, lp in enumerate(problem.plants):
        G0 = lp.static_gain()
        lam = np.sort(np.linalg.eigvals(G0).real)
        z = system_zeros(control.ss(lp.A, lp.Bu, lp.Cy, lp.Dyu))
        scale = max(float(np.max(np.abs(z))), 1.0)
        rhp = np.sort(z[(z.real > 1e-9 * scale) & (np.abs(z.imag) <= 1e-9 * scale)].real)
        out.append({"time_s": problem.times_s[i], "dc_gain_eigenvalues_N_per_m": lam.tolist(),
                    "dc_gain_positive": int(np.sum(lam > 0)), "rhp_zeros_rad_s": rhp.tolist()})
    return out


def sigma_bound(problem: Problem, K: tuple | None, omega) -> np.ndarray:
    """sigma_b(w) = max over operating points of the largest singular value of w -> z (Figs. 59-62);
    K None: open loop.

    Args:
        problem: the operating points' plants.
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.
        omega: rad/s.

    Returns:
        sigma_b, one value per frequency.
    """
    s = np.zeros(len(omega))
    done = {}
    for i, lp in enumerate(problem.plants):
        j = problem.copies[i]
        if j in done:
            continue
        A, B, C, D = lp.open_loop() if K is None else lp.close(*prune(K))
        done[j] = FrequencyResponse(A, B, C, D).sigma_max(omega)
        s = np.maximum(s, done[j])
    return s


def near_optimal_range(problem: Problem, law: Law, within_dB: float = NEAR_OPTIMAL_DB, gains=None,
                       reference_gain: float | None = None) -> dict:
    """A one-parameter law's cost curve: the largest peak gain w -> z over the operating points (dB, all
    frequencies, on the structure given) and the loops' stability on a log grid of gains (default 1e1
    to 1e6, 24 per decade), its minimum, and the interval of gains around the grid's minimum whose cost
    is within ``within_dB`` of it (edges by bisection to 1e-3 in log10; open at a grid end). A flat
    optimum says that the argmin moves with any small change of the plant: compare costs at equal gains
    (``reference_gain``, e.g. the thesis's) as well as gains.

    Args:
        problem: the operating points' plants.
        law: a one-parameter law.
        within_dB: the range's tolerance, dB (> 0).
        gains: the grid, or None.
        reference_gain: a gain whose cost is reported too, or None.

    Returns:
        The curve, its minimum and the range.

    Raises:
        TuningError: a law of several parameters, or a bad tolerance.
    """
    if law.n_params != 1:
        raise TuningError(f"near_optimal_range: a one-parameter law, not {law.name!r} ({law.n_params} parameters)")
    if not (np.isfinite(within_dB) and within_dB > 0):
        raise TuningError(f"near_optimal_range: the tolerance must be a positive number of dB (got {within_dB!r})")
    grid = np.logspace(1.0, 6.0, 121) if gains is None else np.asarray(gains, float)

    def at(g):
        return evaluate(problem, law.matrices([g]))

    evs = [at(g) for g in grid]
    cost = np.array([e.peak_dB for e in evs])
    k = int(np.argmin(cost))
    top = cost[k] + within_dB

    def edge(inside, outside):
        a, b = np.log10(inside), np.log10(outside)
        while abs(b - a) > 1e-3:
            m = 0.5 * (a + b)
            a, b = (m, b) if at(10.0 ** m).peak_dB <= top else (a, m)
        return float(10.0 ** a)

    lo = k
    while lo > 0 and cost[lo - 1] <= top:
        lo -= 1
    hi = k
    while hi < len(grid) - 1 and cost[hi + 1] <= top:
        hi += 1
    out = {"within_dB": float(within_dB), "gains": grid.tolist(), "peak_dB": cost.tolist(),
           "stable": [bool(e.stable_all) for e in evs], "minimum_dB": float(cost[k]), "argmin_gain": float(grid[k]),
           "range": [edge(grid[lo], grid[lo - 1]) if lo > 0 else None,
                     edge(grid[hi], grid[hi + 1]) if hi < len(grid) - 1 else None],
           "units": law.units}
    if reference_gain is not None:
        r = at(float(reference_gain))
        lo_g, hi_g = out["range"]
        out.update(reference_gain=float(reference_gain), reference_peak_dB=r.peak_dB,
                   reference_inside=bool((lo_g is None or reference_gain >= lo_g) and (hi_g is None or reference_gain <= hi_g)))
    return out


def thesis_comparison(problem: Problem, variant: str, law: str) -> dict:
    """Tables 17-18 as printed beside what the thesis's gains give on its author's structure here
    (:func:`thesis_structure` of the unweighted ``problem``): the peak over all frequencies, the loops'
    stability and Table 18's attenuations at those gains.

    Args:
        problem: the unweighted operating points' plants.
        variant: ``pa1`` or ``pa2``.
        law: ``single`` or ``multi``.

    Returns:
        The thesis's gains and figures beside ours.

    Raises:
        TuningError: another variant or law.
    """
    if variant not in THESIS_GAINS or law not in ("single", "multi"):
        raise TuningError(f"the thesis tabulates single and multi IFF on pa1 and pa2 (got {law!r} on {variant!r})")
    weighted, th = thesis_structure(problem, law)
    gains = THESIS_GAINS[variant][law]
    K = th.matrices(gains)
    ev = evaluate(weighted, K)
    return {"gains": gains, "attenuation_dB": THESIS_ATTENUATION_DB[variant][law],
            "hinf_open_dB": THESIS_OPEN_DB[variant], "nonlinear_gain_with_5Hz_highpass": THESIS_NONLINEAR_GAIN,
            "our_model_at_thesis_gains": {
                "structure": "author's (F0 on y, F1 on z)", "peak_dB": ev.peak_dB,
                "stable_at_all_operating_points": ev.stable_all, "max_real_part_rad_s": ev.max_real.tolist(),
                "attenuation_dB": attenuation(weighted, K, hinf_open=open_loop(weighted).peak_dB,
                                              hinf_closed=ev.peak_dB)}}


MODE_FAMILY_RATIO = 1.25     # peaks within 25 % above a mode's first peak belong to that mode (Table 18)


def mode_families(problem: Problem, count: int = 3, prominence_dB: float = 3.0,
                  family_ratio: float = MODE_FAMILY_RATIO) -> list[np.ndarray]:
    """The first ``count`` modes of the open-loop sigma bound (Table 18), each as the frequencies (rad/s)
    of its peaks: local maxima that stand ``prominence_dB`` above the valleys either side, a peak within
    ``family_ratio`` of a mode's first peak taken as part of that mode. The bound is the largest over the operating
    points, and their resonances do not coincide: on the manipulator the peaks at 34.9, 36.4, 39.6 and
    42.5 Hz are the lowest resonances of the points at 0, T/4, 3T/4 and T/2's second, one band the
    thesis's figures show as its "2nd mode" (15.4 and 67.3 Hz, modes 1 and 3, are T/2's).

    Args:
        problem: the operating points' plants.
        count: the modes.
        prominence_dB: a peak's prominence, dB.
        family_ratio: how far above a mode's first peak (a factor) a peak joins it.

    Returns:
        One array of peak frequencies (rad/s) per mode.
    """
    poles = np.concatenate([np.linalg.eigvals(problem.plants[j].A) for j in problem.unique])
    w = np.unique(np.concatenate([np.logspace(0, 5, 4001), np.abs(poles.imag[poles.imag > 0])]))
    s = 20 * np.log10(sigma_bound(problem, None, w))
    peaks, _ = find_peaks(s, prominence=prominence_dB)
    families: list[list[float]] = []
    for f in w[peaks]:
        if families and f < family_ratio * families[-1][0]:
            families[-1].append(float(f))
        elif len(families) < count:
            families.append([float(f)])
        else:
            break
    return [np.array(f) for f in families]


def mode_frequencies(problem: Problem, count: int = 3, prominence_dB: float = 3.0) -> np.ndarray:
    """The frequencies (rad/s) of the first ``count`` resonance peaks of the open-loop sigma bound, one
    peak each (no families).

    Args:
        problem: the operating points' plants.
        count: the peaks.
        prominence_dB: a peak's prominence, dB.

    Returns:
        The frequencies, rad/s.
    """
    return np.concatenate(mode_families(problem, count, prominence_dB, family_ratio=1.0))


def attenuation(problem: Problem, K: tuple, families=None, hinf_open=None, hinf_closed=None) -> dict:
    """Table 18 (eq. 8.2): sigma_bOL - sigma_bCL (dB) at the first three modes (:func:`mode_families`;
    a mode of several peaks: the mean over its peaks, each listed under ``per_peak``) and between the
    peaks (``hinf``: open minus closed H-infinity norm).

    Args:
        problem: the operating points' plants.
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.
        families: the modes' peak frequencies, rad/s (None: :func:`mode_families`).
        hinf_open: the open loop's peak (absolute), or None.
        hinf_closed: the closed loop's, or None.

    Returns:
        ``mode1``.. (dB), ``mode_frequencies_Hz``, ``per_peak`` and ``hinf`` when both peaks are given.
    """
    families = mode_families(problem) if families is None else [np.atleast_1d(np.asarray(f, float)) for f in families]
    out, per_peak = {}, []
    for i, f in enumerate(families):
        att = 20 * np.log10(sigma_bound(problem, None, f)) - 20 * np.log10(sigma_bound(problem, K, f))
        out[f"mode{i + 1}"] = float(np.mean(att))
        per_peak.append([{"Hz": float(x / (2 * np.pi)), "dB": float(a)} for x, a in zip(f, att)])
    out["mode_frequencies_Hz"] = [[float(x / (2 * np.pi)) for x in f] for f in families]
    out["per_peak"] = per_peak
    if hinf_open is not None and hinf_closed is not None:
        out["hinf"] = float(hinf_open - hinf_closed)
    return out


def damping_vs_gain(problem: Problem, law_factory, gains, max_hz: float = 500.0, end_gain: float | None = None) -> dict:
    """Root locus (Fig. 26) of a one-parameter law (``law_factory(problem)``) at every distinct operating
    point, followed branch by branch: the closed-loop poles at consecutive gains are matched by the
    assignment of least total distance, so each branch is one mode as the gain grows. For each branch
    that starts oscillatory below ``max_hz``: its damping ratio against gain, where it starts (Omega,
    the mode with the active cables) and ends (at ``end_gain``, default 1e4 x the last gain: the
    transmission zero omega it tends to), and Preumont's single-mode maximum (Omega - omega)/(2 omega)
    when it ends oscillatory below Omega.

    Args:
        problem: the operating points' plants.
        law_factory: problem -> a one-parameter law.
        gains: the gains, increasing.
        max_hz: the highest starting frequency of a branch kept, Hz.
        end_gain: the last gain, or None (1e4 x the last of ``gains``).

    Returns:
        ``gains`` and per distinct operating point its branches.
    """
    law = law_factory(problem)
    gains = np.asarray(gains, float)
    # from a millionth of the first gain (the open-loop modes) through the gains to end_gain (the zeros)
    lead = np.logspace(np.log10(gains[0]) - 6, np.log10(gains[0]), 25)[:-1]
    steps = np.concatenate([lead, gains, np.logspace(np.log10(gains[-1]), np.log10(end_gain or gains[-1] * 1e4), 40)[1:]])
    out = {"gains": gains.tolist(), "operating_points": []}
    for j in problem.unique:
        track = None
        for g in steps:
            p = np.linalg.eigvals(problem.plants[j].close(*prune(law.matrices([g])))[0])
            if track is None:
                track = [p]
                continue
            prev = track[-1]
            cost = np.abs(prev[:, None] - p[None, :])
            rows, cols = linear_sum_assignment(cost)
            nxt = np.empty_like(prev)
            nxt[rows] = p[cols]
            track.append(nxt)
        T = np.array(track)                    # (steps, poles), columns are branches
        T, start = T[len(lead):], T[0]
        n = len(gains)
        branches = []
        for b in np.argsort(np.abs(start)):
            p0, pend = start[b], T[-1, b]
            if not (p0.imag > 1e-9 * abs(p0) and abs(p0) < 2 * np.pi * max_hz):
                continue
            damping = (-T[:n, b].real / np.abs(T[:n, b]))
            damping = np.where(np.abs(T[:n, b].imag) > 1e-9 * np.abs(T[:n, b]), damping, np.nan)   # real: no mode
            Om, om = abs(p0), abs(pend)
            ends_oscillatory = abs(pend.imag) > 1e-6 * max(abs(pend), 1e-300) and abs(pend.real) < 0.05 * abs(pend)
            xi_max = float(preumont_max_damping(Om, om)) if ends_oscillatory and om < Om else None
            branches.append({"start_Hz": Om / (2 * np.pi), "end_Hz": om / (2 * np.pi),
                             "end_pole": [float(pend.real), float(pend.imag)], "damping": damping.tolist(),
                             "max_damping": float(np.nanmax(damping)) if np.any(np.isfinite(damping)) else None,
                             "preumont_max_damping": xi_max})
        unstable = [float(g) for g, row in zip(gains, T[:n]) if np.max(row.real) > 0]
        out["operating_points"].append({"time_s": problem.times_s[j], "branches": branches,
                                        "first_unstable_gain": unstable[0] if unstable else None})
    return out


# Table 19 / the reference model's noise: band-limited white noise of "noise power" P is white noise of
# intensity P (two-sided PSD P: variance P / Ts at sample time Ts). Top platform 0.02 N^2 s per
# channel (35 N RMS at Ts = 1.6e-5 s), base 1e-12 m^2 s.
THESIS_NOISE_INTENSITY = {"w1": 0.02, "w2": 1e-12}


def noise_intensity(problem: Problem, intensity: dict | None = None) -> np.ndarray:
    """Diagonal intensity (per disturbance channel) from the channel-name prefixes: ``intensity``, else the
    problem's own (a scenario's noise), else Table 19's.

    Args:
        problem: the operating points' plants.
        intensity: the noise intensity per disturbance-name prefix (None: the problem's, else Table 19's).

    Returns:
        The intensity per disturbance channel.
    """
    intensity = intensity if intensity is not None else (problem.intensity or THESIS_NOISE_INTENSITY)
    names = problem.plants[0].w
    w = []
    for n in names:
        match = [v for k, v in intensity.items() if str(n).startswith(k)]
        if not match:
            raise TuningError(f"no noise intensity given for disturbance channel {n}")
        w.append(float(match[0]))
    return np.array(w)


def energy(problem: Problem, K: tuple, intensity: dict | None = None) -> list[dict]:
    """Stationary response to white noise on w (intensity per channel, default Table 19's) per distinct
    operating point, from the closed loop's covariance X (A X + X A^T + B W B^T = 0): RMS stroke (m),
    RMS tension fluctuation (N) and mean power F_i d(delta_i)/dt each actuator takes from the structure
    (W, eq. 8.6 with this package's sign: positive dissipates). Strictly proper laws only (a
    feedthrough would differentiate white noise); None for an unstable loop.

    Args:
        problem: the operating points' plants.
        K: controller matrices ``(Ak, Bk, Ck, Dk)``, ordered by the plant's cables.
        intensity: the noise intensity per disturbance-name prefix (None: the problem's, else Table 19's).

    Returns:
        One dict per distinct operating point (None where unstable).

    Raises:
        TuningError: a law with feedthrough, or tensions that respond to the noise without delay.
    """
    K = prune(K)
    Ak, Bk, Ck, Dk = K
    if np.any(Dk != 0):
        raise TuningError("energy: the law has a feedthrough; its stroke rate under white noise is unbounded")
    W = np.diag(noise_intensity(problem))
    out = []
    for j in problem.unique:
        lp = problem.plants[j]
        A, B, C, D = lp.close(*K)
        if not _is_stable(np.linalg.eigvals(A))[0]:
            out.append(None)
            continue
        X = scipy.linalg.solve_continuous_lyapunov(A, -B @ W @ B.T)
        nx = lp.A.shape[0]
        # with Dk = 0: u = Ck xk, y = Cy x + Dyu Ck xk + Dyw w, u_dot = Ck (Ak xk + Bk y)
        My = np.hstack([lp.Cy, lp.Dyu @ Ck])
        Mu = np.hstack([np.zeros((Ck.shape[0], nx)), Ck])
        Mud = Ck @ np.hstack([Bk @ lp.Cy, Ak + Bk @ lp.Dyu @ Ck])
        if np.any(lp.Dyw != 0) and np.any(Ck @ Bk != 0):
            raise TuningError("energy: the tensions respond to the noise without delay; the power is unbounded")
        power = np.einsum("ij,jk,ik->i", Mud, X, My)
        out.append({"time_s": problem.times_s[j], "rms_stroke_m": np.sqrt(np.diag(Mu @ X @ Mu.T)).tolist(),
                    "rms_tension_N": np.sqrt(np.diag(My @ X @ My.T)).tolist(),
                    "mean_power_W": power.tolist(), "total_power_W": float(power.sum())})
    return out


# --------------------------------------------------------------------------------------------------
# The centralised law by the quadratic cost of eqs. 3.5-3.7
# --------------------------------------------------------------------------------------------------

def _augmented(lp: LoopPlant, unit: tuple):
    """The plant with the law's unit dynamics (per loop, gain 1) appended, for static output feedback
    v = G y_hat (eq. 3.2 with positive feedback): A_c = A + B G C (eq. 3.4's sign flipped)."""
    A1, B1, C1, D1 = unit
    if np.any(D1 != 0):
        raise TuningError("central LQ: the law's unit dynamics must be strictly proper")
    if np.any(lp.Dyw != 0) or np.any(lp.Dzw != 0):
        raise TuningError(f"central LQ: plant {lp.name} has a feedthrough from the disturbances; its H2 cost is infinite")
    nx, nk = lp.A.shape[0], A1.shape[0]
    A = np.block([[lp.A, lp.Bu @ C1], [np.zeros((nk, nx)), A1]])
    B = np.vstack([np.zeros((nx, B1.shape[1])), B1])
    C = np.hstack([lp.Cy, lp.Dyu @ C1])
    Bw = np.vstack([lp.Bw, np.zeros((nk, lp.Bw.shape[1]))])
    Cz = np.hstack([lp.Cz, lp.Dzu @ C1])
    return A, B, C, Bw, Cz


def lq_cost(problem: Problem, law: Law, G, rho: float = 0.0, intensity: dict | None = None):
    """J(G) = sum over operating points of trace(P X0) (eq. 3.5 with X0 = Bw W Bw^T, Q = Cz^T Cz, R = rho I)
    and its gradient (eq. 3.6, signs for u = +G y): dJ/dG = 2 (R G C L C^T + B^T P L C^T), with P from
    eq. 3.7 and L from A_c L + L A_c^T + X0 = 0. (inf, None) when a loop is unstable.

    Args:
        problem: the operating points' plants.
        law: the central law.
        G: the gain matrix, m/s.
        rho: the controller input's weight.
        intensity: the noise intensity per disturbance-name prefix (None: the problem's, else Table 19's).

    Returns:
        ``(J, dJ/dG)``.
    """
    G = np.asarray(G, float)
    W = np.diag(noise_intensity(problem, intensity))
    J, grad = 0.0, np.zeros_like(G)
    unit = law._unit
    for i, lp in enumerate(problem.plants):
        A, B, C, Bw, Cz = _augmented(lp, unit)
        Ac = A + B @ G @ C
        if not _is_stable(np.linalg.eigvals(Ac))[0]:
            return np.inf, None
        Q = Cz.T @ Cz + rho * C.T @ G.T @ G @ C
        X0 = Bw @ W @ Bw.T
        P = scipy.linalg.solve_continuous_lyapunov(Ac.T, -Q)
        L = scipy.linalg.solve_continuous_lyapunov(Ac, -X0)
        J += float(np.trace(P @ X0))
        grad += 2.0 * (rho * G @ C @ L @ C.T + B.T @ P @ L @ C.T)
    return J, grad


def central_lq(problem: Problem, law: Law, rho: float = 0.0, gain_margin: float = GAIN_MARGIN, G0=None,
               max_iter: int = 200) -> TuneResult:
    """The centralised gain matrix minimising the quadratic cost of eqs. 3.5-3.7 over the operating points
    (response to Table 19's noise; ``rho`` weights the controller input), by gradient descent with the
    analytic gradient of eq. 3.6 and backtracking that keeps every step stable with ``gain_margin``.
    Starts (as [28]'s algorithm needs a stabilising guess) from the decentralised single-gain optimum.

    Args:
        problem: the operating points' plants.
        law: the central law (:class:`CentralIFF`).
        rho: the controller input's weight.
        gain_margin: the factor >= 1 every step must stay stable at.
        G0: the start, or None.
        max_iter: the most descent steps.

    Returns:
        The :class:`TuneResult` (no parameters when no stabilising start is found).

    Raises:
        TuningError: another law.
    """
    if law.name != "central":
        raise TuningError(f"central_lq tunes the central law, not {law.name!r}")
    t0 = time.perf_counter()
    n = len(problem.cables)
    with threadpool_limits(1, user_api="blas"):
        open_ev = open_loop(problem)
        n_eval = 0
        if G0 is None:
            single = tune(problem, SingleIFF(problem, law.highpass, corner_hz=law.corner_hz, zeta=law.zeta),
                          gain_margin=gain_margin)
            n_eval += single.evaluations
            if single.params is None:
                return TuneResult(law.name, None, law.units, open_ev.peak_dB, None, None, False, "lq", False,
                                  law.highpass, n_eval, time.perf_counter() - t0, gain_margin, None, [],
                                  _infeasible_message(problem, law, gain_margin))
            G0 = single.params[0] * np.eye(n)
        G = np.asarray(G0, float).copy()
        scale = float(np.max(np.abs(G)))

        def feasible(Gm):
            return _stable_with_margin(problem, law, Gm.ravel(), gain_margin)[0]

        J, g = lq_cost(problem, law, G, rho)
        J_start = J
        step = 0.1 * scale / max(np.linalg.norm(g), 1e-300)
        history = [J]
        for it in range(max_iter):
            d = -g / max(np.linalg.norm(g), 1e-300) * scale
            t = min(step * np.linalg.norm(g) / scale, 1.0) if it else 0.1
            while t > 1e-8:
                Gn = G + t * d
                if feasible(Gn):
                    Jn, gn = lq_cost(problem, law, Gn, rho)
                    n_eval += 1
                    if Jn < J - 1e-4 * t * scale * np.linalg.norm(g):
                        break
                t *= 0.5
            else:
                break
            G, J, g = Gn, Jn, gn
            history.append(J)
            step = 2.0 * t * scale / max(np.linalg.norm(g), 1e-300)
            if len(history) > 3 and history[-4] - J < 1e-6 * abs(J):
                break
        params = G.ravel()
        ev = evaluate(problem, law.matrices(params))
        ugm = upward_gain_margin(problem, law, params) if ev.stable_all else None
    info = [{"x0": np.asarray(G0).ravel().tolist(), "params": params.tolist(), "lq_cost_start": J_start,
             "lq_cost": J, "iterations": len(history) - 1, "rho": rho}]
    return TuneResult(law.name, params, law.units, open_ev.peak_dB, ev.peak_dB, ev, True, "lq (eqs. 3.5-3.7)",
                      False, law.highpass, n_eval, time.perf_counter() - t0, gain_margin, ugm, info, "",
                      law.describe(params))
