"""Co-design of a vibration loop on a prestressed structure, on its linear plants along the motion.

A design is where the loops are (the piezo cables), the loop's settings (IFF gains, one or per loop; the
force sensor's second-order high-pass corner; the integrator's leak, ``tensdrake.control.antiwindup``)
and the prestress level the structure is built at. Its linear data (:class:`DesignData`, built by
``tensdrake.diagrams.codesign`` from Drake linearisations) are the plants P_a1 at operating points along
the motion, every cable's tension as an extra output, the nominal tensions along the motion and the
design disturbances (Table 19's noise, the 148 N pulse). :func:`predict` closes the loop on them and
returns, with the objective, what the constraints need:

* **stability** at every operating point, at the gains and at ``gain_margin`` times them;
* **stroke**: the strokes the loop commands along the motion (its answer to the nominal tensions) plus
  the pulse's (simulated on the first operating point's closed loop, the pulse starting with the motion)
  or plus ``sigmas`` x the noise's RMS (Lyapunov), within the piezo's half range;
* **sensor range**: the same for the high-passed tension the sensor reads;
* **tension floor and working load**: every cable's nominal tension along the motion plus the pulse's
  tension change, or +- ``sigmas`` x the noise's RMS, within [floor, working load].

Objectives (smaller is better in :attr:`Prediction.cost`): ``table20`` the linear forecast of Table 20
(eq. 8.5 on the first operating point's plant: the pulse's deviation power after its falling edge, the
noise's stationary variances; the cost is minus the mean of its 24 entries, and a design must keep every
entry positive), ``hinf`` the H-infinity norm w -> z over the operating points (dB), ``damping`` the
smallest damping ratio of the closed-loop modes up to ``damping_hz`` over the operating points (negated).

Searches: :func:`tune_loop` (the loop's continuous settings for fixed plants: Nelder-Mead on a penalty,
or NLopt's COBYLA through Drake's ``MathematicalProgram`` with the margins as constraints) and, over
placements, :func:`alternating_search` (placement by a criterion on the moved structure <-> tuning) and
:func:`swap_search` (one cable in, one out, the loop tuned inside); both accept a placement only if the
tuned cost drops, so on the finite set of placements they stop (module functions say where).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg
from pydrake.autodiffutils import AutoDiffXd
from pydrake.solvers import MathematicalProgram, NloptSolver, SolverOptions
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

from .control.lti import FrequencyResponse, LoopPlant, _peak, db
from .errors import TensdrakeError

OBJECTIVES = ("table20", "hinf", "damping")
SIGNALS = ("u", "u_dot", "phi", "phi_dot")
AXES = ("x", "y", "z")
NOISE_INTENSITY = {"w1": 0.02, "w2": 1e-12}      # Table 19 (tensdrake.control.tuning.THESIS_NOISE_INTENSITY)


class CodesignError(TensdrakeError):
    """A co-design input that cannot be used (the message names it)."""


# --------------------------------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Limits:
    """The constraints a design must meet under the design disturbances (SI units)."""
    stroke_m: float = 60e-6            # the piezo's half range (APA120ML: +-60 um about mid-stroke)
    sensor_N: float = 444.8            # the force sensor's range (ICP 208C02)
    floor_N: float = 0.0               # the least tension a cable may reach (0: no cable slack)
    working_load_N: float = 1000.0     # the largest (tensdrake.prestress.T_MAX)
    gain_margin: float = 2.0           # stable up to this factor on every gain
    sigmas: float = 3.0                # the noise's peak as this many RMS

    def check(self) -> None:
        for name in ("stroke_m", "sensor_N", "working_load_N", "sigmas"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise CodesignError(f"limit {name} must be finite and positive (got {v!r})")
        if not math.isfinite(self.floor_N) or self.floor_N >= self.working_load_N:
            raise CodesignError(f"tension floor {self.floor_N!r} N must be finite and below the working load")
        if not (math.isfinite(self.gain_margin) and self.gain_margin >= 1.0):
            raise CodesignError(f"gain margin must be a factor >= 1 (got {self.gain_margin!r})")


@dataclass
class Pulse:
    """A force step on the top platform: ``amplitude`` N along ``direction`` (world), for ``duration`` s
    from ``start`` s (the thesis's 148 N, 0.2365 s from 0.5 s: the motion's start)."""
    amplitude: float = 148.0
    duration: float = 0.2365
    start: float = 0.5
    direction: tuple = (1.0, 0.0, 0.0)
    window_end: float = 1.5            # the metric's window closes here (the run's end)


@dataclass
class OperatingPlant:
    """The linear plant at one operating point: the loop (w, u -> z, y), every cable's tension
    t = Ct x + Dtw w + Dtu u, the top platform's pose [x y z roll pitch yaw] = Cp x."""
    loop: LoopPlant
    Ct: np.ndarray
    Dtw: np.ndarray
    Dtu: np.ndarray
    Cp: np.ndarray
    time_s: float
    tensions: np.ndarray               # the nominal tensions here (N, every cable)


@dataclass
class DesignData:
    """The linear data of one structure (a placement at a prestress level), see the module docstring."""
    cables: list[int]                  # 1-based loop cables
    cable_names: list[str]             # every cable
    plants: list[OperatingPlant]
    normaliser: float                  # N: the gains' normalisation g / (s k_s)
    motion_times: np.ndarray           # s, evenly spaced, from the motion's start
    motion_tensions: np.ndarray        # (times, every cable) N: the nominal tensions along the motion
    prestress_N: float                 # the structure's prestress floor
    pulse: Pulse = field(default_factory=Pulse)
    noise: dict = field(default_factory=lambda: dict(NOISE_INTENSITY))
    label: str = ""
    # False: a what-if where the loop is fed the tension minus the trajectory control's planned one, so
    # the motion's own tension changes never reach the integrator (the sensor still reads them)
    motion_in_loop: bool = True

    def __post_init__(self):
        if not self.plants:
            raise CodesignError("a design needs at least one operating point")
        n = len(self.cables)
        for p in self.plants:
            if p.loop.Bu.shape[1] != n:
                raise CodesignError(f"plant at t = {p.time_s} s has {p.loop.Bu.shape[1]} loops, the design {n}")
        t = np.asarray(self.motion_times, float)
        if t.ndim != 1 or len(t) < 3 or np.ptp(np.diff(t)) > 1e-9 * np.mean(np.diff(t)):
            raise CodesignError("motion tensions need evenly spaced times (>= 3)")

    @property
    def loop_names(self) -> list[str]:
        return [self.cable_names[k - 1] for k in self.cables]

    @property
    def loop_index(self) -> np.ndarray:
        return np.asarray(self.cables, int) - 1


@dataclass
class LoopSetting:
    """The loop's continuous design variables: IFF gains g (m/s, one or per loop), the sensor's
    second-order high-pass corner (Hz, zeta = 1) and the integrator's leak corner (Hz, 0 = plain IFF)."""
    gains: np.ndarray
    highpass_hz: float = 5.0
    leak_hz: float = 0.0
    zeta: float = 1.0

    def __post_init__(self):
        self.gains = np.atleast_1d(np.asarray(self.gains, float)).ravel()
        if not np.all(np.isfinite(self.gains)) or np.any(self.gains < 0):
            raise CodesignError(f"gains must be finite and >= 0 m/s (got {self.gains.tolist()})")
        if not (math.isfinite(self.highpass_hz) and self.highpass_hz > 0):
            raise CodesignError(f"high-pass corner must be positive (got {self.highpass_hz!r} Hz)")
        if not (math.isfinite(self.leak_hz) and self.leak_hz >= 0):
            raise CodesignError(f"leak corner must be >= 0 Hz (got {self.leak_hz!r})")

    def per_loop(self, n: int) -> np.ndarray:
        if self.gains.size == 1:
            return np.full(n, self.gains[0])
        if self.gains.size != n:
            raise CodesignError(f"{self.gains.size} gains for {n} loops (give one, or one per loop)")
        return self.gains

    def controller(self, n: int, normaliser: float):
        """(Ak, Bk, Ck, Sk, Sd): x_k' = Ak x_k + Bk y, stroke u = Ck x_k, sensor output (the high-passed
        tension) Sk x_k + Sd y. Per loop: the high-pass s^2 / (s^2 + a1 s + a0) in controllable form
        (states z, z' = [[0, 1], [-a0, -a1]] z + [0, 1] y), then the integrator: plain IFF is
        (g / k) s / (s^2 + a1 s + a0) = (g / k) z_2 (two states: the high-pass's double zero cancels the
        integrator), the leaky one x' = -w_l x + (g / k) y_hp (three states)."""
        w = 2 * np.pi * self.highpass_hz
        a1, a0 = 2 * self.zeta * w, w * w
        g = self.per_loop(n) / float(normaliser)
        leak = 2 * np.pi * self.leak_hz
        m = 2 if leak == 0 else 3
        Ak, Bk = np.zeros((m * n, m * n)), np.zeros((m * n, n))
        Ck, Sk, Sd = np.zeros((n, m * n)), np.zeros((n, m * n)), np.eye(n)
        for i in range(n):
            s = m * i
            Ak[s, s + 1] = 1.0
            Ak[s + 1, s], Ak[s + 1, s + 1] = -a0, -a1
            Bk[s + 1, i] = 1.0
            Sk[i, s], Sk[i, s + 1] = -a0, -a1
            if leak == 0:
                Ck[i, s + 1] = g[i]
            else:
                Ak[s + 2, s], Ak[s + 2, s + 1], Ak[s + 2, s + 2] = -g[i] * a0, -g[i] * a1, -leak
                Bk[s + 2, i] = g[i]
                Ck[i, s + 2] = 1.0
        return Ak, Bk, Ck, Sk, Sd

    def as_dict(self) -> dict:
        return {"gains_m_per_s": self.gains.tolist(), "highpass_hz": float(self.highpass_hz),
                "leak_hz": float(self.leak_hz), "highpass_zeta": float(self.zeta)}


# --------------------------------------------------------------------------------------------------
# The closed loop and what is read off it
# --------------------------------------------------------------------------------------------------

@dataclass
class ClosedLoop:
    """x_cl' = A x_cl + B w; z, pose, strokes, sensor output and every tension as C_* x_cl + D_* w."""
    A: np.ndarray
    B: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    Cpose: np.ndarray
    Cu: np.ndarray
    Cs: np.ndarray
    Ds: np.ndarray
    Ct: np.ndarray
    Dt: np.ndarray


def close(p: OperatingPlant, K) -> ClosedLoop:
    """The loop u = Ck x_k, x_k' = Ak x_k + Bk y (no feedthrough) around plant ``p``."""
    lp = p.loop
    Ak, Bk, Ck, Sk, Sd = K
    nx, nk = lp.A.shape[0], Ak.shape[0]
    Yx, Yk, Yw = lp.Cy, lp.Dyu @ Ck, lp.Dyw             # y = Yx x + Yk x_k + Yw w
    A = np.block([[lp.A, lp.Bu @ Ck], [Bk @ Yx, Ak + Bk @ Yk]])
    B = np.vstack([lp.Bw, Bk @ Yw])
    Cz = np.hstack([lp.Cz, lp.Dzu @ Ck])
    Cpose = np.hstack([p.Cp, np.zeros((p.Cp.shape[0], nk))])
    Cu = np.hstack([np.zeros((Ck.shape[0], nx)), Ck])
    Cs = np.hstack([Sd @ Yx, Sk + Sd @ Yk])
    Ct = np.hstack([p.Ct, p.Dtu @ Ck])
    return ClosedLoop(A, B, Cz, lp.Dzw, Cpose, Cu, Cs, Sd @ Yw, Ct, p.Dtw)


def open_loop(p: OperatingPlant) -> ClosedLoop:
    lp = p.loop
    nu = lp.Bu.shape[1]
    return ClosedLoop(lp.A, lp.Bw, lp.Cz, lp.Dzw, p.Cp, np.zeros((nu, lp.A.shape[0])), lp.Cy, lp.Dyw, p.Ct, p.Dtw)


class _one_thread:
    """BLAS on one thread (70-state loops: threads only add overhead), entered once per search."""
    depth = 0

    def __enter__(self):
        _one_thread.depth += 1
        if _one_thread.depth == 1:
            self._limit = threadpool_limits(1, user_api="blas")
            self._limit.__enter__()

    def __exit__(self, *exc):
        _one_thread.depth -= 1
        if _one_thread.depth == 0:
            self._limit.__exit__(*exc)


def _stable(A) -> tuple[bool, float]:
    ev = np.linalg.eigvals(A)
    mr = float(np.max(ev.real))
    return mr < -1e-10 * float(np.max(np.abs(ev))), mr


def _pulse_input(data: DesignData, w_names, dt: float):
    """(times from the pulse's start, inputs (samples, w)) of the design pulse."""
    pu = data.pulse
    tau = np.arange(0.0, pu.window_end - pu.start + 0.5 * dt, dt)
    d = np.asarray(pu.direction, float)
    d = d / np.linalg.norm(d)
    W = np.zeros((len(tau), len(w_names)))
    on = tau < pu.duration - 1e-12
    for k, axis in enumerate(("Fx", "Fy", "Fz")):
        name = f"w1_{axis}"
        if name in w_names:
            W[on, w_names.index(name)] = pu.amplitude * d[k]
    return tau, W


def simulate(A, B, W, dt: float) -> np.ndarray:
    """States (samples, n) of x' = A x + B w from rest, w held over each step (exact: zero-order hold)."""
    n = A.shape[0]
    M = scipy.linalg.expm(np.block([[A, B], [np.zeros((B.shape[1], n + B.shape[1]))]]) * dt)
    Phi, Gam = M[:n, :n], M[:n, n:]
    X = np.zeros((len(W), n))
    for k in range(1, len(W)):
        X[k] = Phi @ X[k - 1] + Gam @ W[k - 1]
    return X


def controller_response(K, y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(strokes, sensor outputs, stroke rates), (samples, loops), of the controller alone fed the tensions
    y (samples, loops) from its steady state for y[0] (a sensor powered long before the motion starts)."""
    Ak, Bk, Ck, Sk, Sd = K
    x0 = np.linalg.solve(Ak, -Bk @ y[0])             # the high-pass settled: its output is 0 at y[0]
    X = simulate(Ak, Bk, y - y[0], dt) + x0          # linear: the response to y - y[0] from x0's steady state
    return X @ Ck.T, X @ Sk.T + y @ Sd.T, (X @ Ak.T + y @ Bk.T) @ Ck.T


def _mean_power(cl: ClosedLoop, X: np.ndarray, loop: np.ndarray) -> float:
    """Stationary mean of sum_i f_i du_i/dt under white noise (covariance X): f the loop tensions'
    fluctuation, du/dt = C_u (A x + B w); C_u B = 0 (the law has no feedthrough and no tension answers
    the disturbance without delay), so it is sum diag(C_f X A^T C_u^T)."""
    if np.any(np.abs(cl.Cu @ cl.B) > 0):
        return math.nan
    return float(np.trace(cl.Ct[loop] @ X @ (cl.Cu @ cl.A).T))


@dataclass
class Prediction:
    """What :func:`predict` reads off one design (module docstring). Margins: > 0 met, < 0 violated,
    each normalised by its limit (the tensions by 100 N)."""
    objective: str
    hinf_dB: float
    min_damping: float
    stable: bool
    max_real: float
    stroke_peak_m: dict                # {"pulse", "noise", "motion"}: the largest stroke of each case
    sensor_peak_N: dict
    tension_min_N: dict                # {"pulse", "noise", "motion"}
    tension_max_N: dict
    table20: dict | None = None        # {"pulse": {axis: {signal: %}}, "noise": ...}
    energy_J: dict = field(default_factory=dict)   # the IFF's energy in the pulse and the noise run (> 0 out)
    margins: dict = field(default_factory=dict)
    per_operating_point: list = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return self.stable and all(v >= 0 for v in self.margins.values())

    @property
    def cost(self) -> float:
        if not self.stable:
            return math.inf
        if self.objective == "table20":
            return -table20_mean(self.table20)
        return self.hinf_dB if self.objective == "hinf" else -self.min_damping

    @property
    def binding(self) -> list[str]:
        """The constraints violated, or (if none) the tightest ones (margin below 0.05)."""
        bad = [k for k, v in self.margins.items() if v < 0]
        return bad or [k for k, v in sorted(self.margins.items(), key=lambda kv: kv[1]) if v < 0.05]

    def as_dict(self) -> dict:
        return {"objective": self.objective, "hinf_dB": self.hinf_dB, "min_damping": self.min_damping,
                "stable": self.stable, "max_real_part_rad_s": self.max_real, "feasible": self.feasible,
                "stroke_peak_um": {k: 1e6 * v for k, v in self.stroke_peak_m.items()},
                "sensor_peak_N": self.sensor_peak_N, "tension_min_N": self.tension_min_N,
                "tension_max_N": self.tension_max_N, "iff_energy_J": self.energy_J, "margins": self.margins,
                "binding": self.binding,
                "table20_linear_percent": self.table20, "per_operating_point": self.per_operating_point}


def _damping(A, max_hz: float) -> float:
    ev = np.linalg.eigvals(A)
    osc = ev[(np.abs(ev.imag) > 1e-6 * np.abs(ev)) & (np.abs(ev) <= 2 * np.pi * max_hz)]
    return float(np.min(-osc.real / np.abs(osc))) if osc.size else 1.0


def _covariance(cl: ClosedLoop, W: np.ndarray) -> np.ndarray:
    return scipy.linalg.solve_continuous_lyapunov(cl.A, -cl.B @ W @ cl.B.T)


def _rms(C, D, X, W) -> np.ndarray:
    """sqrt(diag(C X C^T)); a feedthrough of white noise has no finite RMS (inf)."""
    out = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", C, X, C), 0.0))
    return np.where(np.any(D @ np.sqrt(W) != 0, axis=1), np.inf, out)


def _table20(data: DesignData, closed: tuple, opened: tuple, X_cl, X_ol, dt: float) -> dict:
    """Eq. 8.5 on the linear runs: the pulse from ``closed``/``opened`` (pose and velocity time series
    after the falling edge), the noise from the stationary covariances at the first operating point."""
    out = {"pulse": {a: {} for a in AXES}, "noise": {a: {} for a in AXES}}
    pose_c, vel_c = closed
    pose_o, vel_o = opened
    tau = np.arange(len(pose_c)) * dt
    after = tau >= data.pulse.duration - 1e-12
    series = {"u": (pose_o[:, 0:3], pose_c[:, 0:3]), "phi": (pose_o[:, 3:6], pose_c[:, 3:6]),
              "u_dot": (vel_o[:, 0:3], vel_c[:, 0:3]), "phi_dot": (vel_o[:, 3:6], vel_c[:, 3:6])}
    for w, (o, c) in series.items():
        so = np.trapezoid(o[after] ** 2, tau[after], axis=0)
        sc = np.trapezoid(c[after] ** 2, tau[after], axis=0)
        for i, a in enumerate(AXES):
            out["pulse"][a][w] = float(100.0 * (so[i] - sc[i]) / so[i])
    p = data.plants[0]
    rows = {"u": (p.Cp[0:3], slice(0, 3), "pose"), "phi": (p.Cp[3:6], slice(3, 6), "pose"),
            "u_dot": (None, slice(0, 3), "z"), "phi_dot": (None, slice(3, 6), "z")}
    for w, (_, sl, kind) in rows.items():
        vo, vc = X_ol[kind][sl], X_cl[kind][sl]
        for i, a in enumerate(AXES):
            out["noise"][a][w] = float(100.0 * (vo[i] - vc[i]) / vo[i])
    return out


def predict(data: DesignData, setting: LoopSetting, limits: Limits = Limits(), objective: str = "hinf",
            damping_hz: float = 100.0, dt: float = 1e-3, table20: bool | None = None, full: bool = True
            ) -> Prediction:
    """Close the loop ``setting`` on ``data`` and read off the objective and the constraints (module
    docstring). ``dt``: the time step of the pulse simulation (zero-order hold, exact for held inputs;
    the tensions are read at these samples, as the runs log theirs every 1 ms). ``full`` False: the
    H-infinity norm only where it is the objective (a search's inner evaluations)."""
    if objective not in OBJECTIVES:
        raise CodesignError(f"objective must be one of {OBJECTIVES} (got {objective!r})")
    table20 = objective == "table20" if table20 is None else table20
    n = len(data.cables)
    K = setting.controller(n, data.normaliser)
    w_names = data.plants[0].loop.w
    Wn = np.diag([next((v for k, v in data.noise.items() if str(nm).startswith(k)), 0.0) for nm in w_names])
    nan = float("nan")
    need_hinf = full or objective == "hinf"
    with _one_thread():
        closed = [close(p, K) for p in data.plants]
        stab = [_stable(c.A) for c in closed]
        big = replace(setting, gains=setting.gains * limits.gain_margin)
        stab_m = [_stable(close(p, big.controller(n, data.normaliser)).A) for p in data.plants]
        stable = all(s for s, _ in stab) and all(s for s, _ in stab_m)
        max_real = max(m for _, m in stab)
        if not stable:
            inf = {"pulse": nan, "noise": nan, "motion": nan}
            return Prediction(objective, math.inf, 0.0, False, max_real, dict(inf), dict(inf), dict(inf), dict(inf),
                              margins={"stability": -1.0})
        per_op, peaks, damp = [], [], []
        noise_u, noise_s, noise_t, cov = np.zeros(n), np.zeros(n), np.zeros(len(data.cable_names)), None
        noise_power = math.inf
        for p, cl in zip(data.plants, closed):
            pk = _peak(FrequencyResponse(cl.A, cl.B, cl.Cz, cl.Dz), 3)[0] if need_hinf else nan
            dm = _damping(cl.A, damping_hz)
            X = _covariance(cl, Wn)
            su, ss, st = _rms(cl.Cu, np.zeros((n, len(w_names))), X, Wn), _rms(cl.Cs, cl.Ds, X, Wn), \
                _rms(cl.Ct, cl.Dt, X, Wn)
            noise_u, noise_s, noise_t = np.maximum(noise_u, su), np.maximum(noise_s, ss), np.maximum(noise_t, st)
            noise_power = min(noise_power, _mean_power(cl, X, data.loop_index))
            if cov is None:
                cov = {"pose": np.diag(cl.Cpose @ X @ cl.Cpose.T), "z": np.diag(cl.Cz @ X @ cl.Cz.T)}
            peaks.append(pk)
            damp.append(dm)
            per_op.append({"time_s": p.time_s, "hinf_dB": db(pk) if need_hinf else None, "min_damping": dm,
                           "rms_stroke_um": (1e6 * su).tolist(), "rms_tension_N": st.tolist()})
        # the pulse on the first operating point (the motion starts there with the pulse)
        cl0 = closed[0]
        tau, Wp = _pulse_input(data, w_names, dt)
        Xp = simulate(cl0.A, cl0.B, Wp, dt)
        u_pulse = Xp @ cl0.Cu.T
        s_pulse = Xp @ cl0.Cs.T + Wp @ cl0.Ds.T
        t_pulse = Xp @ cl0.Ct.T + Wp @ cl0.Dt.T
        # the motion: the controller's answer to the loop cables' nominal tensions
        mt = np.asarray(data.motion_times, float)
        step = float(mt[1] - mt[0])
        u_mot, s_mot, du_mot = controller_response(K, data.motion_tensions[:, data.loop_index], step)
        if not data.motion_in_loop:
            u_mot, du_mot = np.zeros_like(u_mot), np.zeros_like(du_mot)
        T_mot = data.motion_tensions
        # the pulse on top of the motion, on the pulse's grid
        grid = data.pulse.start + tau
        on_grid = lambda Y: np.column_stack([np.interp(grid, mt, Y[:, j]) for j in range(Y.shape[1])])  # noqa: E731
        u_sum = on_grid(u_mot) + u_pulse
        s_sum = on_grid(s_mot) + s_pulse
        T_sum = on_grid(T_mot) + t_pulse
        # the IFF's energy (eq. 8.6, > 0 taken out): the pulse run, and the noise run (the motion's part
        # plus the stationary mean power over the run)
        du_sum = on_grid(du_mot) + (Xp @ cl0.A.T + Wp @ cl0.B.T) @ cl0.Cu.T
        e_pulse = float(np.sum(np.trapezoid(T_sum[:, data.loop_index] * du_sum, grid, axis=0)))
        e_motion = float(np.sum(np.trapezoid(T_mot[:, data.loop_index] * du_mot, mt, axis=0)))
        e_noise = e_motion + noise_power * float(mt[-1] - mt[0])
    k = limits.sigmas
    stroke = {"motion": float(np.max(np.abs(u_mot))), "pulse": float(np.max(np.abs(u_sum))),
              "noise": float(np.max(np.abs(u_mot)) + k * np.max(noise_u))}
    sensor = {"motion": float(np.max(np.abs(s_mot))), "pulse": float(np.max(np.abs(s_sum))),
              "noise": float(np.max(np.abs(s_mot)) + k * np.max(noise_s))}
    tmin = {"motion": float(T_mot.min()), "pulse": float(T_sum.min()),
            "noise": float(np.min(T_mot - k * noise_t[None, :]))}
    tmax = {"motion": float(T_mot.max()), "pulse": float(T_sum.max()),
            "noise": float(np.max(T_mot + k * noise_t[None, :]))}
    margins = {"energy_pulse": e_pulse / 0.01, "energy_noise": e_noise / 0.01}
    for case in ("pulse", "noise"):
        margins[f"stroke_{case}"] = 1.0 - stroke[case] / limits.stroke_m
        margins[f"sensor_{case}"] = 1.0 - sensor[case] / limits.sensor_N
        margins[f"floor_{case}"] = (tmin[case] - limits.floor_N) / 100.0
        margins[f"working_load_{case}"] = (limits.working_load_N - tmax[case]) / 100.0
    pred = Prediction(objective, db(max(peaks)) if need_hinf else nan, float(min(damp)), True, max_real, stroke,
                      sensor, tmin, tmax, margins=margins, per_operating_point=per_op,
                      energy_J={"pulse": e_pulse, "noise": e_noise, "motion": e_motion})
    if table20:
        ol = open_loop(data.plants[0])
        Xo = simulate(ol.A, ol.B, Wp, dt)
        Xn = _covariance(ol, Wn)
        cov_ol = {"pose": np.diag(ol.Cpose @ Xn @ ol.Cpose.T), "z": np.diag(ol.Cz @ Xn @ ol.Cz.T)}
        pred.table20 = _table20(data, (Xp @ cl0.Cpose.T, Xp @ cl0.Cz.T + Wp @ cl0.Dz.T),
                                (Xo @ ol.Cpose.T, Xo @ ol.Cz.T + Wp @ ol.Dz.T), cov, cov_ol, dt)
        pred.margins["table20_positive"] = table20_min(pred.table20) / 100.0
    return pred


def table20_entries(t20: dict) -> np.ndarray:
    return np.array([t20[d][a][w] for d in ("pulse", "noise") for a in AXES for w in SIGNALS])


def table20_mean(t20: dict | None) -> float:
    """The mean of a Table 20's 24 entries (%): the pulse half and the noise half weigh the same."""
    return float(np.mean(table20_entries(t20))) if t20 else float("nan")


def table20_min(t20: dict | None) -> float:
    return float(np.min(table20_entries(t20))) if t20 else float("nan")


def open_loop_prediction(data: DesignData, limits: Limits = Limits(), dt: float = 5e-4) -> dict:
    """The structure without the loop (the strokes held at mid): H-infinity norm, damping, the smallest
    and largest tensions under the pulse and the noise, as :func:`predict` reads them."""
    w_names = data.plants[0].loop.w
    Wn = np.diag([next((v for k, v in data.noise.items() if str(nm).startswith(k)), 0.0) for nm in w_names])
    peaks, damp, noise_t = [], [], np.zeros(len(data.cable_names))
    for p in data.plants:
        ol = open_loop(p)
        peaks.append(_peak(FrequencyResponse(ol.A, ol.B, ol.Cz, ol.Dz), 3)[0])
        damp.append(_damping(ol.A, 100.0))
        noise_t = np.maximum(noise_t, _rms(ol.Ct, ol.Dt, _covariance(ol, Wn), Wn))
    ol = open_loop(data.plants[0])
    tau, Wp = _pulse_input(data, w_names, dt)
    Xp = simulate(ol.A, ol.B, Wp, dt)
    mt = data.motion_times
    grid = data.pulse.start + tau
    T = np.column_stack([np.interp(grid, mt, data.motion_tensions[:, j]) for j in range(len(data.cable_names))])
    T = T + Xp @ ol.Ct.T + Wp @ ol.Dt.T
    k = limits.sigmas
    return {"hinf_dB": db(max(peaks)), "min_damping": float(min(damp)),
            "tension_min_N": {"pulse": float(T.min()), "noise": float(np.min(data.motion_tensions - k * noise_t))},
            "tension_max_N": {"pulse": float(T.max()), "noise": float(np.max(data.motion_tensions + k * noise_t))},
            "rms_tension_N": noise_t.tolist()}


# --------------------------------------------------------------------------------------------------
# The loop's settings on fixed plants
# --------------------------------------------------------------------------------------------------

# The search box, log10 of: the gains (m/s), the high-pass corner (Hz), the leak corner (Hz)
GAIN_BOUNDS = (-1.0, 5.0)
HIGHPASS_BOUNDS = (0.0, math.log10(40.0))
LEAK_BOUNDS = (-2.0, math.log10(50.0))
# Tension margins are soft by default: the loop cannot hold a cable the disturbance's static load
# slackens (the search reports how far they are missed; tradeoff() sweeps them as constraints)
SOFT = ("floor_pulse", "floor_noise", "working_load_pulse", "working_load_noise")
METHODS = ("nelder-mead", "nlopt")


@dataclass
class LoopResult:
    """The best loop setting found for one design's plants, its prediction and how it was found."""
    setting: LoopSetting | None
    prediction: Prediction | None
    feasible: bool                     # every hard margin met
    method: str
    evaluations: int
    cpu_s: float
    starts: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"setting": None if self.setting is None else self.setting.as_dict(),
                "prediction": None if self.prediction is None else self.prediction.as_dict(),
                "feasible": self.feasible, "method": self.method, "evaluations": self.evaluations,
                "cpu_s": self.cpu_s, "starts": self.starts}


class _Objective:
    """x (log10 gains, log10 high-pass, [log10 leak]) -> (cost, hard violation), counting evaluations."""

    def __init__(self, data, limits, objective, n_gains, leak, soft, fixed=None):
        self.data, self.limits, self.objective = data, limits, objective
        self.n_gains, self.leak, self.soft = n_gains, leak, tuple(soft)
        self.fixed = fixed or {}
        self.n = 0
        self.cache = {}

    def setting(self, x) -> LoopSetting:
        x = np.asarray(x, float)
        g = 10.0 ** x[:self.n_gains]
        hp = self.fixed.get("highpass_hz", 10.0 ** x[self.n_gains])
        lk = self.fixed.get("leak_hz", 10.0 ** x[self.n_gains + 1] if self.leak else 0.0)
        return LoopSetting(g, hp, lk)

    def __call__(self, x) -> tuple[float, float, Prediction]:
        key = tuple(np.round(np.asarray(x, float), 12))
        if key not in self.cache:
            self.n += 1
            p = predict(self.data, self.setting(x), self.limits, self.objective, full=False)
            violation = sum(max(0.0, -v) for k, v in p.margins.items() if k not in self.soft)
            self.cache[key] = (p.cost, violation, p)
        return self.cache[key]

    def penalised(self, x) -> float:
        """Feasibility first: a violating point costs 1e3 + its violation, a feasible one its cost."""
        c, v, _ = self(x)
        if not np.isfinite(c):
            return 1e6
        return 1e3 + v if v > 0 else c


def _box(n_gains, leak, fixed):
    lo = [GAIN_BOUNDS[0]] * n_gains
    hi = [GAIN_BOUNDS[1]] * n_gains
    if "highpass_hz" not in fixed:
        lo.append(HIGHPASS_BOUNDS[0])
        hi.append(HIGHPASS_BOUNDS[1])
    if leak and "leak_hz" not in fixed:
        lo.append(LEAK_BOUNDS[0])
        hi.append(LEAK_BOUNDS[1])
    return np.array(lo), np.array(hi)


def _x_of(setting: LoopSetting, n_gains, leak, fixed) -> np.ndarray:
    g = setting.gains if setting.gains.size == n_gains else np.full(n_gains, setting.gains.mean())
    x = list(np.log10(np.maximum(g, 1e-12)))
    if "highpass_hz" not in fixed:
        x.append(math.log10(setting.highpass_hz))
    if leak and "leak_hz" not in fixed:
        x.append(math.log10(max(setting.leak_hz, 10 ** LEAK_BOUNDS[0])))
    return np.array(x)


def grid_starts(n_gains: int, leak: bool, fixed: dict, points: int = 5) -> list[np.ndarray]:
    """A coarse grid over the box (gains equal), the searches' starts."""
    lo, hi = _box(1, leak, fixed)
    axes = [np.linspace(lo[0] + 1.0, hi[0] - 0.5, points)]
    axes += [np.linspace(a + 0.15 * (b - a), b - 0.15 * (b - a), 3) for a, b in zip(lo[1:], hi[1:])]
    out = []
    for pt in np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T:
        out.append(np.r_[np.full(n_gains, pt[0]), pt[1:]])
    return out


def tune_loop(data: DesignData, limits: Limits = Limits(), objective: str = "table20", per_loop: bool = False,
              method: str = "nelder-mead", leak: bool = True, soft=SOFT, fixed: dict | None = None,
              grid_points: int = 5, polish: int = 2, max_evaluations: int = 300, start: LoopSetting | None = None
              ) -> LoopResult:
    """The loop setting (gains, high-pass, leak) that minimises ``objective`` on ``data`` with every hard
    margin (all but ``soft``) met: a coarse grid (``grid_points`` gains x 3 x 3 corners), then ``polish``
    local searches from its best points (or from ``start``): Nelder-Mead on the penalised cost
    (feasibility first) or NLopt's COBYLA through Drake's MathematicalProgram (the hard margins as
    constraints). ``fixed``: {"highpass_hz": .., "leak_hz": ..} held instead of searched; ``leak``
    False: plain IFF; ``per_loop``: one gain per loop (started from the single-gain optimum)."""
    limits.check()
    if method not in METHODS:
        raise CodesignError(f"method must be one of {METHODS} (got {method!r})")
    with _one_thread():
        return _tune_loop(data, limits, objective, per_loop, method, leak, soft, dict(fixed or {}), grid_points,
                          polish, max_evaluations, start)


def _tune_loop(data, limits, objective, per_loop, method, leak, soft, fixed, grid_points, polish, max_evaluations,
               start) -> LoopResult:
    t0 = time.process_time()
    n = len(data.cables)
    if per_loop:
        single = _tune_loop(data, limits, objective, False, method, leak, soft, fixed, grid_points, polish,
                            max_evaluations, start)
        if single.setting is None:
            return single
        start, pre = single.setting, single.evaluations
    else:
        pre = 0
    n_gains = n if per_loop else 1
    f = _Objective(data, limits, objective, n_gains, leak, soft, fixed)
    lo, hi = _box(n_gains, leak, fixed)
    if start is not None:
        starts = [_x_of(start, n_gains, leak, fixed)]
    else:
        grid = grid_starts(1, leak, fixed, grid_points)
        ranked = sorted(grid, key=f.penalised)
        starts = ranked[:max(polish, 1)]
    info = []
    best = None
    for s in starts:
        s = np.clip(s, lo, hi)
        if polish == 0 and start is None:         # the grid's best point as it is
            x = s
        elif method == "nelder-mead":
            r = minimize(lambda x: f.penalised(np.clip(x, lo, hi)), s, method="Nelder-Mead",
                         options={"xatol": 1e-3, "fatol": 1e-5, "maxfev": max_evaluations,
                                  "initial_simplex": np.vstack([s] + [s + 0.3 * e for e in np.eye(len(s))])})
            x = np.clip(r.x, lo, hi)
        else:
            x = _cobyla(f, s, lo, hi, max_evaluations)
        c, v, p = f(x)
        info.append({"start": f.setting(s).as_dict(), "found": f.setting(x).as_dict(), "cost": c,
                     "violation": v})
        if best is None or (v, c if v == 0 else 0) < (best[1], best[0] if best[1] == 0 else 0):
            best = (c, v, p, x)
    c, v, p, x = best
    p = predict(data, f.setting(x), limits, objective)          # with the H-infinity norm
    return LoopResult(f.setting(x), p, v == 0 and np.isfinite(c), method, f.n + pre, time.process_time() - t0, info)


def _cobyla(f: _Objective, x0, lo, hi, max_evaluations) -> np.ndarray:
    """NLopt COBYLA (derivative-free, takes constraints) on Drake's MathematicalProgram: the objective's
    cost subject to every hard margin >= 0 and the box."""

    def values(v):
        return np.array([a.value() if isinstance(a, AutoDiffXd) else float(a) for a in v])

    def wrap(val, v):   # NloptSolver calls with AutoDiffXd; COBYLA ignores the gradient
        return AutoDiffXd(val, np.zeros(len(v))) if isinstance(v[0], AutoDiffXd) else val

    names = None

    def hard(v):
        nonlocal names
        _, _, p = f(np.clip(values(v), lo, hi))
        if names is None:
            names = [k for k in sorted(p.margins) if k not in f.soft and k != "stability"]
        m = [p.margins.get(k, -1.0) if p.stable else -1.0 for k in names]
        return np.array([wrap(float(x), v) for x in m])

    def cost(v):
        c, _, p = f(np.clip(values(v), lo, hi))
        return wrap(float(c) if np.isfinite(c) else 1e6, v)

    hard(x0)             # fixes the constraint names
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(len(x0), "x")
    prog.AddBoundingBoxConstraint(lo, hi, x)
    prog.AddCost(cost, vars=x)
    prog.AddConstraint(hard, lb=np.zeros(len(names)), ub=np.full(len(names), np.inf), vars=x)
    solver = NloptSolver()
    opts = SolverOptions()
    opts.SetOption(solver.id(), NloptSolver.AlgorithmName(), "LN_COBYLA")
    opts.SetOption(solver.id(), NloptSolver.MaxEvalName(), int(max_evaluations))
    opts.SetOption(solver.id(), NloptSolver.XRelativeToleranceName(), 1e-4)
    r = solver.Solve(prog, np.asarray(x0, float), opts)
    return np.clip(np.asarray(r.GetSolution(x), float), lo, hi)


# --------------------------------------------------------------------------------------------------
# Placements: outer searches with the loop tuned inside
# --------------------------------------------------------------------------------------------------

def rank(result: LoopResult, soft=SOFT) -> tuple:
    """Order of tuned designs: feasible before infeasible, then by cost (feasible) or by the sum of
    the hard margins' violations (infeasible)."""
    p = result.prediction
    if p is None or not p.stable:
        return (2, math.inf)
    if result.feasible:
        return (0, p.cost)
    return (1, sum(max(0.0, -v) for k, v in p.margins.items() if k not in soft))


@dataclass
class PlacementSearch:
    """The rounds of an outer search: each evaluated placement (1-based cables) with its tuned loop."""
    method: str
    status: str                        # why it stopped
    best: tuple                        # (cables, LoopResult)
    rounds: list = field(default_factory=list)     # [{"cables", "rank", "accepted"}]
    evaluated: dict = field(default_factory=dict)  # tuple(cables) -> LoopResult
    cpu_s: float = 0.0

    def as_dict(self) -> dict:
        return {"method": self.method, "status": self.status, "best_cables": list(self.best[0]),
                "best": self.best[1].as_dict(), "rounds": self.rounds, "placements_evaluated": len(self.evaluated),
                "cpu_s": self.cpu_s}


class _Memo:
    def __init__(self, evaluate):
        self.evaluate, self.seen = evaluate, {}

    def __call__(self, cables) -> LoopResult:
        key = tuple(sorted(int(k) for k in cables))
        if key not in self.seen:
            self.seen[key] = self.evaluate(list(key))
        return self.seen[key]


def alternating_search(evaluate, propose, start, max_rounds: int = 8) -> PlacementSearch:
    """Placement and tuning in turn. ``evaluate(cables)`` tunes the loop on the structure with its stacks
    on ``cables`` (a :class:`LoopResult`); ``propose(cables)`` places by a criterion on that same
    structure (e.g. the exact MILP of DEGC on its modes). The proposal is accepted only if its tuned
    design ranks better (:func:`rank`); the search stops at the first proposal that does not (the
    current placement is then a fixed point of "propose, accept if better") or that was evaluated
    before (a cycle of the criterion). Every accepted step strictly improves the rank over a finite set
    of placements, so it stops within C(N, n) rounds; what it reaches is that fixed point, not a proven
    optimum over placements."""
    t0 = time.process_time()
    ev = _Memo(evaluate)
    cur = tuple(sorted(int(k) for k in start))
    cur_r = ev(cur)
    rounds = [{"cables": list(cur), "rank": list(rank(cur_r)), "accepted": True}]
    status = f"not converged in {max_rounds} rounds"
    for _ in range(max_rounds):
        nxt = tuple(sorted(int(k) for k in propose(list(cur))))
        if nxt == cur:
            status = "fixed point: the criterion chooses the placement its stacks are on"
            break
        if nxt in ev.seen:
            rounds.append({"cables": list(nxt), "rank": list(rank(ev.seen[nxt])), "accepted": False})
            status = "cycle: the criterion proposes a placement already evaluated"
            break
        r = ev(nxt)
        better = rank(r) < rank(cur_r)
        rounds.append({"cables": list(nxt), "rank": list(rank(r)), "accepted": bool(better)})
        if not better:
            status = "no improvement: the tuned proposal ranks below the current placement"
            break
        cur, cur_r = nxt, r
    return PlacementSearch("alternating", status, (list(cur), cur_r), rounds, ev.seen, time.process_time() - t0)


def swap_search(evaluate, start, pool, max_rounds: int = 6, evaluate_many=None) -> PlacementSearch:
    """Best-improvement local search over placements: every swap of one loop cable for one cable of
    ``pool`` (1-based) is tuned (``evaluate``), the best is taken if it ranks better, until no swap does:
    a placement no single swap improves (a 1-swap local optimum of the tuned rank). ``evaluate_many``:
    evaluates a list of placements at once (e.g. a sweep over processes), for each round's swaps."""
    t0 = time.process_time()
    ev = _Memo(evaluate)
    cur = tuple(sorted(int(k) for k in start))
    cur_r = ev(cur)
    rounds = [{"cables": list(cur), "rank": list(rank(cur_r)), "accepted": True}]
    status = f"not converged in {max_rounds} rounds"
    pool = sorted({int(k) for k in pool} | set(cur))
    for _ in range(max_rounds):
        best = None
        cands = [tuple(sorted([k for k in cur if k != out] + [into])) for out in cur for into in pool if into not in cur]
        todo = [c for c in dict.fromkeys(cands) if c not in ev.seen]
        if evaluate_many is not None and todo:
            ev.seen.update(zip(todo, evaluate_many([list(c) for c in todo])))
        for cand in cands:
            r = ev(cand)
            if best is None or rank(r) < rank(best[1]):
                best = (cand, r)
        if best is None or not rank(best[1]) < rank(cur_r):
            status = "1-swap local optimum: no single swap ranks better"
            break
        cur, cur_r = best
        rounds.append({"cables": list(cur), "rank": list(rank(cur_r)), "accepted": True})
    return PlacementSearch("swap", status, (list(cur), cur_r), rounds, ev.seen, time.process_time() - t0)


def exhaustive_search(evaluate, pool, n: int) -> PlacementSearch:
    """Every placement of ``n`` cables of ``pool``, tuned: the optimum of the tuned rank over them (the
    check of the other searches on a small instance)."""
    t0 = time.process_time()
    ev = _Memo(evaluate)
    best = None
    for cand in itertools.combinations(sorted({int(k) for k in pool}), n):
        r = ev(cand)
        if best is None or rank(r) < rank(best[1]):
            best = (list(cand), r)
    return PlacementSearch("exhaustive", f"all {len(ev.seen)} placements", best,
                           [{"cables": list(k), "rank": list(rank(v)), "accepted": list(k) == best[0]}
                            for k, v in ev.seen.items()], ev.seen, time.process_time() - t0)
