"""Computed-torque control (CTC) of a cable-driven tensegrity, thesis ch. 8.1 (Table 14 gains).

At each sample the law takes the reference (q_d, v_d, a_d) and the measured state (q, v) and

1. commands the accelerations  v_dot* = a_d + Kp e + Kd (v_d - v) + Ki int(e) dt,  e = N(q)^-1 (q_d - q)
   (the coordinate error mapped to velocity space: for a free joint's rpy angles N^-1 turns rpy rates
   into angular velocity; Table 14: Kp = 300, Ki = Kd = 0);
2. finds the generalised force the cables must supply, tau_id = M v_dot* + c(q, v) - tau_g (Drake's
   inverse dynamics on the plant, gravity and joint damping included);
3. allocates the tensions with THE tension solve (:mod:`tensdrake.allocation`): the driven
   cables d supply what the others (u, at their fixed rest lengths and current strokes, force law at the
   measured state) do not, J_d^T t_d = -tau_id - J_u^T t_u; least squares / minimum norm with bilateral
   cables, the least tensions within [t_min, t_max] with tension-only ones;
4. inverts the force law exactly for the driven cables' rest lengths, damping included
   (:func:`tensdrake.cable_law.rest_length_for_moving_tension`; not eq. 9.31, 26 % off for a piezo stack),
   at the cable lengths and rates of the reference (``invert_at="reference"``, default; the undriven
   cables' tensions of step 3 too, strokes zero) or of the measured state (``"measured"``, with the
   measured strokes). At the reference, the cables' own stiffness and damping act on the deviation
   from it (a stiff length servo under the computed tensions); at the measured state the law cancels
   them and leaves only Kp (undamped with Kd = 0), which a sampled controller cannot do for modes
   above its Nyquist frequency (measured: unstable at 1 kHz).

One sample is Drake's inverse dynamics (three calls) between compiled steps (:mod:`tensdrake.ctc_kernels`,
preallocated buffers): the commanded acceleration with the coordinate maps N(q), the prediction, and one
call for the rest: J_v (cable length rates per generalised velocity), the cable lengths and rates from
the joint-tree kinematics the cable system compiles (:mod:`tensdrake.tree_kernels`: ~6 us for 18 cables
where Drake's point Jacobians took ~150 us; a test holds them equal to 1e-13) with the undriven cables'
force law, the tension solve (:func:`tensdrake.allocation_kernels.tension_solve`, what
:func:`~tensdrake.allocation.allocate` runs) and the rest-length inversion (cable_law's, bit for bit).
Tests hold the compiled law equal to the law written with Drake's maps, numpy's SVD and scipy's NNLS.
``benchmarks/bench_ctc.py`` times a sample.

``sample_period`` 0: the law is evaluated whenever the rest lengths are (a continuous controller, one
Python call per plant step). ``sample_period`` > 0, a discrete update at that period, with ``hold``:

``value``  the rest lengths are held between samples (zero-order hold). Measured: a stiff cable
           (k ~ 6e5 N/m) moving at up to 0.5 m/s changes its tension by ~300 N within a 1 ms hold, and
           the platform leaves the reference by centimetres (docs/guide/station.md).
``rate``   the spool speed is held instead: at each sample the law is evaluated at the state predicted
           one period ahead (constant commanded acceleration) against the reference there, and the rate
           that brings the current rest lengths to that value over the period is held; a discrete
           integrator at the plant's step (a C++ ``AffineSystem`` the station adds, input
           ``rest_lengths`` here) turns it into a ramp. Samples sit half a plant step after the plant's,
           so the ramp's ten increments per 1 ms period line up exactly.

Either way the held value is the discrete state, read by a state output port: no Python in the step
loop between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import LeafSystem

from tensdrake import cable_law, ctc_kernels
from tensdrake.allocation import METHODS, RANK_RTOL
from tensdrake.errors import ControllerSettingError
from tensdrake.systems.cables import joint_tree
from tensdrake.tree_kernels import CableWorkspace, _cable_kernel_py, cable_jacobian, cable_kernel

HOLDS = ("value", "rate")
INVERT_AT = ("reference", "measured")
LOOP_STROKES = ("ignored", "compensated")


@dataclass(frozen=True)
class CtcGains:
    """The computed-torque law's gains (thesis Table 14: kp 300).

    Args:
        kp: 1/s^2, commanded acceleration per m or rad of error.
        ki: 1/s^3, per m s or rad s of integrated error (a sampled law only).
        kd: 1/s, per m/s or rad/s of velocity error.

    Raises:
        ControllerSettingError: a gain negative or not finite.
    """
    kp: float = 300.0
    ki: float = 0.0
    kd: float = 0.0

    def __post_init__(self):
        for name in ("kp", "ki", "kd"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ControllerSettingError(f"CTC gain {name} = {v!r}: must be finite and >= 0")


class CableJacobian:
    """Cable lengths, length rates and J_v = dL/dv of a plant (plant velocity order) from its state
    vector: the joint-tree kinematics the cable system runs (:func:`tensdrake.tree_kernels.cable_kernel`
    and :func:`~tensdrake.tree_kernels.cable_jacobian`, compiled), one call each. The arrays returned are
    this object's buffers, overwritten by its next call.

    Args:
        plant: the MultibodyPlant.
        attachments: the cable ends (:class:`tensdrake.systems.cables.CableAttachments`).
        params: per-cable (k_s, b_s, l_a00, c_a) (:func:`tensdrake.cable_law.cable_parameters`).
        rest_lengths: the rest lengths the ``tensions`` buffer's force law uses, m (None: 1 m each).
        bilateral: cables may push.
    """

    def __init__(self, plant, attachments, params, rest_lengths=None, bilateral: bool = True):
        self.plant, self.att = plant, attachments
        n, self.nq, nv = attachments.num_cables, plant.num_positions(), plant.num_velocities()
        # the kernel's tensions (``tensions``): the force law at these rest lengths and the strokes given
        rest = np.ones(n) if rest_lengths is None else np.asarray(rest_lengths, float)
        self.tree = joint_tree(plant)
        self.ws = CableWorkspace(self.tree, attachments.body_a, attachments.p_a, attachments.body_b,
                                 attachments.p_b, params, rest, bilateral)
        self.J = np.zeros((n, nv))
        self.tensions = self.ws.out[nv:nv + n]
        self.L, self.L_dot = self.ws.out[nv + n:nv + 2 * n], self.ws.out[nv + 2 * n:]
        self._kernel = cable_kernel if cable_kernel is not None else _cable_kernel_py

    def at(self, x, strokes=None, stroke_rates=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(L, L_dot, J_v) at plant state x = [q, v]; ``tensions`` then holds the force law there, with
        these strokes and stroke rates (if given; else the last ones, initially zero).

        Args:
            x: the plant state [q, v], plant order.
            strokes: every cable's stroke, m (None: the last ones).
            stroke_rates: their rates, m/s (with ``strokes``).

        Returns:
            ``(L, L_dot, J_v)``: m, m/s, and (n_cables, nv); this object's buffers.
        """
        if strokes is not None:
            self.ws.commands[:, 1], self.ws.commands[:, 2] = strokes, stroke_rates
        self._kernel(np.ascontiguousarray(x, dtype=float), self.ws.ints, self.ws.reals)
        cable_jacobian(self.ws.ints, self.ws.reals, self.J)
        return self.L, self.L_dot, self.J

    def __call__(self, context, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(L, L_dot, J_v) at a plant context's positions and the velocities v."""
        return self.at(np.concatenate([self.plant.GetPositions(context), v]))


class SampleStatus(NamedTuple):
    """What one evaluation of the law reports about its tension solve (:func:`tensdrake.allocation.allocate`'s
    flags): the driven tensions, the method, ``held`` (the required force lies in their span),
    ``feasible`` (held and within the tension bounds) and the residual (N or N m)."""
    tensions: np.ndarray
    method: str
    held: bool
    feasible: bool
    residual: float


class ComputedTorqueController(LeafSystem):
    """Inputs ``state`` (the plant's), ``q_desired``, ``v_desired``, ``a_desired`` (model order, Drake
    velocities), optional ``strokes`` / ``stroke_rates`` (all cables; zero if unconnected). Outputs
    ``rest_lengths`` (every cable: the driven ones commanded, the others at ``rest_lengths``) and
    ``status`` = [samples whose allocation missed its bounds or the required force, largest generalised
    force residual (N or N m)].

    Args:
        plant: the MultibodyPlant it drives.
        attachments: the cable ends (:class:`tensdrake.systems.cables.CableAttachments`).
        params: per-cable (k_s, b_s, l_a00, c_a) (:func:`tensdrake.cable_law.cable_parameters`).
        rest_lengths: the rest lengths of every cable at the start, m (the undriven ones keep theirs).
        q_index: the plant position index of each model coordinate.
        v_index: the plant velocity index of each model velocity.
        driven: the driven cables, 1-based.
        gains: the law's :class:`CtcGains`.
        sample_period: s between the law's samples (0: continuous).
        bilateral: cables may push.
        t_min: N, the least tension of the allocation (tension-only cables).
        t_max: N, the largest tension (inf: none).
        hold: between samples, ``value`` (rest lengths held) or ``rate`` (spool speed held).
        plant_step: s, the plant's step (``rate`` holds on its grid).
        reference: the reference's source (needed by ``rate``), or None.
        invert_at: the force law inverted at the ``reference``'s cable lengths or the ``measured`` ones.
        prescribed_velocities: plant velocity indices moved by other means (a driven base), left out of
            the allocation.
        loop_strokes: the vibration loop's strokes ``ignored`` at the reference or ``compensated``.

    Raises:
        ControllerSettingError: a setting out of range, or one the others make impossible.
    """

    def __init__(self, plant, attachments, params, rest_lengths, q_index, v_index, driven, gains=CtcGains(),
                 sample_period: float = 1e-3, bilateral: bool = True, t_min: float = 0.0,
                 t_max: float = math.inf, hold: str = "value", plant_step: float = 0.0, reference=None,
                 invert_at: str = "reference", prescribed_velocities=(), loop_strokes: str = "ignored"):
        LeafSystem.__init__(self)
        n = attachments.num_cables
        driven = sorted(set(int(k) for k in driven))
        if not driven or driven[0] < 1 or driven[-1] > n:
            raise ControllerSettingError(f"CTC cables {driven}: need at least one cable number in 1..{n}")
        if not (math.isfinite(sample_period) and sample_period >= 0):
            raise ControllerSettingError(f"CTC sample period {sample_period!r} s: must be >= 0 (0 = continuous)")
        if not (math.isfinite(t_min) and t_min >= 0) or not t_max > t_min:
            raise ControllerSettingError(f"CTC tension bounds [{t_min}, {t_max}] N: need 0 <= t_min < t_max")
        if invert_at not in INVERT_AT:
            raise ControllerSettingError(f"CTC invert_at {invert_at!r}: use one of {INVERT_AT}")
        if loop_strokes not in LOOP_STROKES:
            raise ControllerSettingError(f"CTC loop_strokes {loop_strokes!r}: use one of {LOOP_STROKES}")
        if hold not in HOLDS:
            raise ControllerSettingError(f"CTC hold {hold!r}: use one of {HOLDS}")
        if hold == "rate" and (sample_period <= 0 or reference is None):
            raise ControllerSettingError("CTC hold 'rate' needs a sample period > 0 and the reference")
        if hold == "rate" and plant_step > 0 and abs(sample_period / plant_step - round(sample_period / plant_step)) > 1e-9:
            raise ControllerSettingError(f"CTC hold 'rate': the sample period {sample_period:g} s must be a "
                                         f"multiple of the plant step {plant_step:g} s")
        if not isinstance(gains, CtcGains):
            raise ControllerSettingError("CTC gains: give a CtcGains(kp, ki, kd)")
        rl = np.asarray(rest_lengths, float)
        if rl.shape != (n,) or not np.all(np.isfinite(rl) & (rl > 0)):
            raise ControllerSettingError(f"CTC rest lengths: need {n} finite positive values")
        self.plant, self.gains, self.period = plant, gains, float(sample_period)
        self.hold, self.plant_step, self.reference = hold, float(plant_step), reference
        self.invert_at = invert_at
        self.loop_strokes = loop_strokes
        # rows of the allocation: every generalised velocity but those moved by other means (a driven base)
        self.rows = np.setdiff1d(np.arange(plant.num_velocities()), np.asarray(prescribed_velocities, int))
        if len(self.rows) == plant.num_velocities():
            self.rows = None                                                 # every row: no selection
        self.bilateral, self.t_min, self.t_max = bool(bilateral), float(t_min), float(t_max)
        self.params = tuple(np.asarray(p, float) for p in params)          # k_s, b_s, l_a00, c_a
        self.rest0 = rl.copy()
        self.d = np.array(driven, dtype=int) - 1
        self.u = np.setdiff1d(np.arange(n), self.d)
        self.q_index, self.v_index = np.asarray(q_index, int), np.asarray(v_index, int)
        # kinematics and the undriven cables' law at the measured state and at the reference (own buffers)
        self.jac = CableJacobian(plant, attachments, self.params, rl, bilateral)
        self._ref_jac = CableJacobian(plant, attachments, self.params, rl, bilateral)
        self._params_d = tuple(np.ascontiguousarray(p[self.d]) for p in self.params)
        self._ctx = plant.CreateDefaultContext()
        self._forces = MultibodyForces(plant)
        nq, nv = plant.num_positions(), plant.num_velocities()
        self.nq, self.nv, self.n = nq, nv, n
        tree = self.jac.tree
        try:
            ctc_kernels.check_joints(tree.kind)
        except ValueError as e:
            raise ControllerSettingError(str(e)) from None
        self._joints = (tree.kind, tree.q_start, tree.v_start)
        # the compiled law's buffers, reused by every sample (the law writes, its caller copies)
        nd = len(self.d)
        self._xr, self._zeros = np.zeros(nq + nv), np.zeros(n)
        self._x_next, self._sq, self._sv = np.zeros(nq + nv), np.zeros(nq), np.zeros(nv)
        self._vdot, self._vdot0, self._integral, self._integral0 = (np.zeros(nv) for _ in range(4))
        self._rl_out, self._t_d, self._scratch = np.zeros(n), np.zeros(nd), np.zeros(nd)
        self._N = np.zeros((nd, nd))
        self._aux_out = np.zeros(nv + 2)
        rows = self.rows if self.rows is not None else np.arange(nv)
        self._rows = np.ascontiguousarray(rows, dtype=np.int64)
        self._qi, self._vi = (np.ascontiguousarray(i, dtype=np.int64) for i in (self.q_index, self.v_index))
        self._di, self._ui = (np.ascontiguousarray(i, dtype=np.int64) for i in (self.d, self.u))

        self._state = self.DeclareVectorInputPort("state", nq + nv)
        self._qd = self.DeclareVectorInputPort("q_desired", nq)
        self._vd = self.DeclareVectorInputPort("v_desired", nv)
        self._ad = self.DeclareVectorInputPort("a_desired", nv)
        self._strokes = self.DeclareVectorInputPort("strokes", n)
        self._rates = self.DeclareVectorInputPort("stroke_rates", n)
        if self.period > 0 and hold == "rate":
            self._held = self.DeclareVectorInputPort("rest_lengths", n)
            self._rl = self.DeclareDiscreteState(n)
            self._aux = self.DeclareDiscreteState(nv + 2)
            self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.5 * self.plant_step, self._update_rate)
            self.DeclareStateOutputPort("rest_length_rates", self._rl)
            self.DeclareVectorOutputPort("status", 2, self._calc_status, {self.xd_ticket()})
        elif self.period > 0:
            self._rl = self.DeclareDiscreteState(rl)
            self._aux = self.DeclareDiscreteState(nv + 2)           # [integral of e, misses, residual]
            self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
            self.DeclareStateOutputPort("rest_lengths", self._rl)
            self.DeclareVectorOutputPort("status", 2, self._calc_status, {self.xd_ticket()})
        else:
            if gains.ki:
                raise ControllerSettingError("CTC Ki > 0 needs a sample period > 0 (the integral is a "
                                             "discrete state)")
            self.DeclareVectorOutputPort("rest_lengths", n, self._calc_rest_lengths)
            self.DeclareVectorOutputPort("status", 2, lambda c, o: o.SetFromVector([0.0, 0.0]))

    # -- the law ----------------------------------------------------------------------------------
    def _optional(self, port, context) -> np.ndarray:
        return port.Eval(context) if port.HasValue(context) else np.zeros(self.n)

    def commanded_acceleration(self, x, q_d, v_d, a_d, integral, out=None) -> tuple[np.ndarray, np.ndarray]:
        """(v_dot*, new integral) at plant state x (plant order), reference in model order
        (:func:`tensdrake.ctc_kernels.commanded_acceleration`); the arrays are ``out`` = (v_dot, integral)
        buffers if given, else this object's, overwritten by its next call.

        Args:
            x: the plant state [q, v], plant order.
            q_d: the reference coordinates, model order.
            v_d: the reference velocities, model order (Drake's).
            a_d: the reference accelerations, model order.
            integral: the integrated error so far.
            out: ``(v_dot, integral)`` buffers, or None.

        Returns:
            ``(v_dot*, integral)``: the commanded accelerations (plant velocity order) and the new integral.
        """
        vdot, new_integral = out if out is not None else (self._vdot, self._integral)
        g = self.gains
        ctc_kernels.commanded_acceleration(*self._joints, np.ascontiguousarray(x, dtype=float), self._qi, self._vi,
                                           np.ascontiguousarray(q_d, dtype=float), np.ascontiguousarray(v_d, dtype=float),
                                           np.ascontiguousarray(a_d, dtype=float), float(g.kp), float(g.kd),
                                           float(g.ki), np.ascontiguousarray(integral, dtype=float), self.period,
                                           self._sq, self._sv, vdot, new_integral)
        return vdot, new_integral

    def law(self, x, q_d, v_d, a_d, strokes, stroke_rates, integral):
        """(rest lengths of every cable, new integral, :class:`SampleStatus`) at plant state x (plant order)
        and the reference (model order).

        Args:
            x: the plant state [q, v], plant order.
            q_d: the reference coordinates, model order.
            v_d: the reference velocities, model order (Drake's).
            a_d: the reference accelerations, model order.
            strokes: every cable's stroke, m.
            stroke_rates: their rates, m/s.
            integral: the integrated error so far.

        Returns:
            ``(rest_lengths, integral, status)``: every cable's rest length (m), the new integral and the
            :class:`SampleStatus`.
        """
        x = np.ascontiguousarray(x, dtype=float)
        vdot, new_integral = self.commanded_acceleration(x, q_d, v_d, a_d, integral)
        rl, status = self._rest_lengths_at(x, vdot, q_d, v_d, strokes, stroke_rates)
        return rl.copy(), new_integral.copy(), status

    def _uses_strokes(self) -> bool:
        return self.invert_at == "measured" or self.loop_strokes == "compensated"

    def _rest_lengths_at(self, x, vdot, q_d, v_d, strokes, stroke_rates) -> tuple[np.ndarray, SampleStatus]:
        """Steps 2-4 at plant state x for the commanded acceleration vdot: Drake's inverse dynamics, then
        the compiled kinematics, tension solve and force-law inversion
        (:func:`tensdrake.ctc_kernels.rest_lengths`). The rest lengths are this object's buffer."""
        ctx, plant = self._ctx, self.plant
        plant.SetPositionsAndVelocities(ctx, x)
        plant.CalcForceElementsContribution(ctx, self._forces)
        tau = plant.CalcInverseDynamics(ctx, vdot, self._forces)
        at_reference = self.invert_at == "reference"
        xr = self._xr
        if at_reference:
            # the nominal: cable lengths and rates of the reference (strokes zero unless compensated)
            xr[self.q_index], xr[self.nq + self.v_index] = q_d, v_d
        if self._uses_strokes():
            strokes = np.ascontiguousarray(strokes, dtype=float)
            stroke_rates = np.ascontiguousarray(stroke_rates, dtype=float)
            ws = (self._ref_jac if at_reference else self.jac).ws
            ws.commands[:, 1], ws.commands[:, 2] = strokes, stroke_rates
        else:
            strokes = stroke_rates = self._zeros
        m, r = self.jac.ws, self._ref_jac.ws
        k_s, b_s, l_a00, c_a = self._params_d
        code, residual, held, feasible, converged = ctc_kernels.rest_lengths(
            x, xr, tau, at_reference, m.ints, m.reals, m.out, r.ints, r.reals, r.out, self.jac.J, self._di, self._ui,
            self._rows, self.rest0, k_s, b_s, l_a00, c_a, strokes, stroke_rates, self.t_min, self.t_max,
            self.bilateral, RANK_RTOL, self._rl_out, self._t_d, self._N, self._scratch)
        if not converged:
            # the law's own inversion raises, naming the cable
            o = (r if at_reference else m).out
            n, nv, d = self.n, self.nv, self.d
            cable_law.rest_length_for_moving_tension(self._t_d, o[nv + n:nv + 2 * n][d], o[nv + 2 * n:][d], k_s, b_s,
                                                     l_a00, c_a, strokes[d], stroke_rates[d])
        return self._rl_out, SampleStatus(self._t_d, METHODS[code], bool(held), bool(feasible), float(residual))

    def _evaluate(self, context, integral):
        return self.law(self._state.Eval(context), self._qd.Eval(context), self._vd.Eval(context),
                        self._ad.Eval(context), self._optional(self._strokes, context),
                        self._optional(self._rates, context), integral)

    def _store(self, discrete_state, held_value, integral, status, aux) -> None:
        discrete_state.set_value(self._rl, held_value)
        miss = 0.0 if (status.held if self.bilateral else status.feasible) else 1.0
        out = self._aux_out
        out[:self.nv] = integral
        out[self.nv], out[self.nv + 1] = aux[self.nv] + miss, max(aux[self.nv + 1], status.residual)
        discrete_state.set_value(self._aux, out)

    def _update(self, context, discrete_state):
        aux = context.get_discrete_state(self._aux).get_value()
        rl, integral, status = self._evaluate(context, aux[:self.nv])
        self._store(discrete_state, rl, integral, status, aux)

    def _update_rate(self, context, discrete_state):
        """The held spool rate: the law one period ahead (h = period + half a plant step, when the plant
        first uses the ramp's end value) at the state predicted under the commanded acceleration, against
        the reference there. The reference is read from ``reference`` (t -> (q_d, v_d, a_d)) at both times."""
        aux = context.get_discrete_state(self._aux).get_value()
        x = np.ascontiguousarray(self._state.Eval(context))
        t = context.get_time()
        h = self.period + 0.5 * self.plant_step
        q_d, v_d, a_d = self.reference(t)
        vdot0, _ = self.commanded_acceleration(x, q_d, v_d, a_d, aux[:self.nv], out=(self._vdot0, self._integral0))
        ctc_kernels.predict(*self._joints, x, vdot0, h, self._sv, self._x_next)
        q_d, v_d, a_d = self.reference(t + h)
        vdot, integral = self.commanded_acceleration(self._x_next, q_d, v_d, a_d, aux[:self.nv])
        strokes = rates = None
        if self._uses_strokes():
            strokes, rates = self._optional(self._strokes, context), self._optional(self._rates, context)
        rl, status = self._rest_lengths_at(self._x_next, vdot, q_d, v_d, strokes, rates)
        self._store(discrete_state, (rl - self._held.Eval(context)) / self.period, integral, status, aux)

    def _calc_status(self, context, output):
        aux = context.get_discrete_state(self._aux).get_value()
        output.SetFromVector(aux[self.nv:])

    def _calc_rest_lengths(self, context, output):
        output.SetFromVector(self._evaluate(context, np.zeros(self.nv))[0])

    def set_initial_rest_lengths(self, context, rest_lengths) -> None:
        """Start a sampled controller from these rest lengths (e.g. the law at the initial state).

        Args:
            context: the controller's context.
            rest_lengths: every cable's rest length, m.
        """
        if self.period > 0:
            context.get_mutable_discrete_state(self._rl).SetFromVector(np.asarray(rest_lengths, float))

    def initial_rest_lengths(self, x, q_d, v_d, a_d) -> np.ndarray:
        """The law at a state and reference, strokes zero (the first sample's hold value).

        Args:
            x: the plant state [q, v], plant order.
            q_d: the reference coordinates, model order.
            v_d: the reference velocities, model order (Drake's).
            a_d: the reference accelerations, model order.

        Returns:
            Every cable's rest length, m.
        """
        z = np.zeros(self.n)
        return self.law(np.asarray(x, float), q_d, v_d, a_d, z, z, np.zeros(self.nv))[0]


def replay_rest_lengths(ctc: ComputedTorqueController, reference_at, times) -> np.ndarray:
    """The thesis's replay mode: the CTC law evaluated on the reference itself (q = q_d, v = v_d, so the
    feedback terms vanish and v_dot* = a_d) at ``times``; (len(times), n_cables) rest lengths to apply open
    loop. ``reference_at``: t -> (q_d, v_d, a_d), model order, Drake's velocities.

    Args:
        ctc: the controller.
        reference_at: t (s) -> (q_d, v_d, a_d).
        times: the sample times, s.

    Returns:
        The rest lengths, (len(times), n_cables), m.
    """
    out = []
    z = np.zeros(ctc.n)
    for t in np.asarray(times, float):
        qd, vd, ad = reference_at(float(t))
        x = np.empty(ctc.nq + ctc.nv)
        x[ctc.q_index], x[ctc.nq + ctc.v_index] = qd, vd
        # Drake's v for a free joint is the angular velocity: the plant maps q_dot <-> v; v_d is already v
        out.append(ctc.law(x, qd, vd, ad, z, z, np.zeros(ctc.nv))[0])
    return np.array(out)
