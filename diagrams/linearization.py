"""Drake linearisation of plant + cables, and the chapter-8 plants P_a1 / P_a2 (thesis Table 15).

One diagram is linearised for every purpose: the continuous plant, the cable system (the one force
law), a wrench on one body and that body's spatial velocity. It has ONE vector input
``[wrench (6), strokes (n_a), stroke_rates (n_a)]`` and ONE vector output ``[body velocity (6),
tensions (n_y)]``, so Drake's ``Linearize`` (at an equilibrium) and ``FirstOrderTaylorApproximation``
(anywhere) apply directly; the result is reordered to the model's coordinate order [q; v].

Base excitation (w2) is a *prescribed* motion of the base platform. The base's weld is replaced by a
free joint, the diagram is linearised with the base as a body, and the base rows of the force balance
are then dropped: with M the mass matrix and A_v the acceleration rows of the linearisation, M A_v
gives the generalised-force rows, which stay exact when the base motion is imposed (the unknown
constraint force acts on the base rows only). The base motion reaches the structure through its
position, velocity and acceleration, produced by the thesis's second-order input filter
(tau = 1 ms) from the excitation signal. Piezo stroke rates come from the thesis's derivative filter
c s / (s + c), c = 1e4 rad/s ("linderiv"), since the cable damping acts on dL/dt - d delta/dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.systems.framework import DiagramBuilder, InputPortIndex, OutputPortIndex
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, FirstOrderTaylorApproximation, Linearize, MatrixGain, Multiplexer

# the base filter's tau (1 ms) and the stroke-rate derivative's c (1e4 rad/s) are defined once, there
from tensdrake.control.filters import BASE_FILTER_TAU, STROKE_RATE_C as STROKE_RATE_FILTER_C  # noqa: F401
from tensdrake.diagrams.plant import add_cables, build_plant
from tensdrake.model import ModelError, Tensegrity
from tensdrake.systems.disturbances import BASE_NAMES, WRENCH_NAMES  # noqa: F401  (the thesis's w1, w2)
from tensdrake.systems.platform_io import BodyVelocity, BodyWrench


@dataclass
class Linearization:
    """x_dot = f0 + A (x - x0) + B (u - u0) and y = y0 + C (x - x0) + D (u - u0), x = [q; v] in model order
    (u0 = 0: no wrench, zero strokes). f0 = 0 at an equilibrium.

    Args:
        A: the state matrix, model order [q; v].
        B: the input matrix (inputs ``input_names``).
        C: the output matrix (outputs ``output_names``).
        D: the feedthrough.
        x0: the operating point [q0; v0], model order.
        f0: x_dot at the operating point (0 at an equilibrium), model order.
        mass_matrix: M(q0), model velocity order.
        q_names: the coordinates' names.
        v_names: the velocities' names.
        input_names: the body wrench (N, N m), strokes ``delta_<cable>`` (m) and their rates (m/s).
        output_names: the body's spatial velocity (m/s, rad/s) and tensions ``F_<cable>`` (N).
    """
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    x0: np.ndarray
    f0: np.ndarray                 # x_dot at the operating point (0 at an equilibrium), model order
    mass_matrix: np.ndarray        # M(q0), model velocity order
    q_names: list[str]
    v_names: list[str]
    input_names: list[str]
    output_names: list[str]

    def to_statespace(self, name: str = "linearization"):
        """The deviation model as a python-control StateSpace with named states, inputs and outputs.

        Args:
            name: the system's name.

        Returns:
            The ``control.StateSpace`` (state names with ``_`` for ``.``).
        """
        states = [f"q_{n}" for n in self.q_names] + self.v_names
        states = [n.replace(".", "_") for n in states]   # python-control signal names take no dots
        return control.ss(self.A, self.B, self.C, self.D, states=states,
                          inputs=self.input_names, outputs=self.output_names, name=name)


def second_order_model(lin: Linearization) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, K, C) of M dv_dot + C dv + K dtheta = 0 from a linearisation at rest, in velocity coordinates
    (dtheta with dq = N dtheta; for ball/free joints the small rotation vector). K holds the cables'
    elastic and geometric (prestress) stiffness and gravity's; these are what the FEM's modal tools
    (tensdrake.modal) take.

    Args:
        lin: a linearisation at rest.

    Returns:
        ``(M, K, C)``: kg (kg m^2), N/m (N m/rad), N s/m (N m s/rad), velocity coordinates.
    """
    nq = len(lin.q_names)
    M = lin.mass_matrix
    N = lin.A[:nq, nq:]                  # dq/dt = N v at v = 0
    K = -M @ lin.A[nq:, :nq] @ N
    C = -M @ lin.A[nq:, nq:]
    return M, K, C


class LinearizationDiagram:
    """Plant + cables + a wrench on ``body`` + ``body``'s velocity, with one input and one output port.

    ``stroke_cables`` / ``sensed_cables`` are 1-based cable numbers (default: the piezo cables) whose
    strokes are inputs and whose tensions are outputs. ``rest_lengths`` hold the cables at the pose.

    Args:
        model: the structure.
        rest_lengths: the cables' rest lengths, m, cable order (None: the model's).
        body: the body the wrench acts on and whose velocity is the output.
        bilateral: cables may push (the thesis's model, and the linear one).
        stroke_cables: 1-based cables whose strokes are inputs (None: the piezo cables).
        sensed_cables: 1-based cables whose tensions are outputs (None: the piezo cables).

    Raises:
        ModelError: a cable number out of range or an unknown body.
    """

    def __init__(self, model: Tensegrity, rest_lengths, body: str, bilateral: bool = True,
                 stroke_cables=None, sensed_cables=None):

        n = len(model.cables)
        piezo = [i + 1 for i, c in enumerate(model.cables) if c.actuation == "piezo"]
        self.stroke_cables = list(piezo if stroke_cables is None else stroke_cables)
        self.sensed_cables = list(piezo if sensed_cables is None else sensed_cables)
        for k in self.stroke_cables + self.sensed_cables:
            if not 1 <= k <= n:
                raise ModelError(f"{model.name}: cable number {k} out of range 1..{n}")
        if body not in model.bodies:
            raise ModelError(f"{model.name}: no body {body!r} (bodies: {', '.join(model.bodies)})")
        na, ny = len(self.stroke_cables), len(self.sensed_cables)
        self.model, self.body = model, body

        b = DiagramBuilder()
        mp = build_plant(b, model, 0.0, visuals=False)
        self.model_plant = mp
        plant = mp.plant
        cables = add_cables(b, mp, bilateral=bilateral, rest_lengths=rest_lengths, fast=False, forces_to_plant=False)
        wrench = b.AddSystem(BodyWrench(mp.body_indices[body]))
        forces = b.AddSystem(ExternallyAppliedSpatialForceMultiplexer(2))
        b.Connect(cables.GetOutputPort("spatial_forces"), forces.get_input_port(0))
        b.Connect(wrench.get_output_port(), forces.get_input_port(1))
        b.Connect(forces.get_output_port(), plant.get_applied_spatial_force_input_port())
        # one input: [wrench, strokes of stroke_cables, their rates] -> scatter into n-vectors
        # (without stroke cables the input is the wrench alone and the strokes are zero: Drake's
        # Demultiplexer refuses an output of size 0)
        split = b.AddSystem(Demultiplexer([6, na, na] if na else [6]))
        b.Connect(split.get_output_port(0), wrench.get_input_port())
        if na:
            S = np.zeros((n, na))
            S[np.array(self.stroke_cables, dtype=int) - 1, np.arange(na)] = 1.0
            to_strokes, to_rates = b.AddSystem(MatrixGain(S)), b.AddSystem(MatrixGain(S))
            b.Connect(split.get_output_port(1), to_strokes.get_input_port())
            b.Connect(split.get_output_port(2), to_rates.get_input_port())
            strokes, rates = to_strokes.get_output_port(), to_rates.get_output_port()
        else:
            strokes = b.AddSystem(ConstantVectorSource(np.zeros(n))).get_output_port()
            rates = b.AddSystem(ConstantVectorSource(np.zeros(n))).get_output_port()
        b.Connect(strokes, cables.GetInputPort("strokes"))
        b.Connect(rates, cables.GetInputPort("stroke_rates"))
        b.ExportInput(split.get_input_port(), "inputs")
        # one output: [body velocity, sensed tensions]
        vel = b.AddSystem(BodyVelocity(mp.body_indices[body], plant.num_bodies()))
        b.Connect(plant.get_body_spatial_velocities_output_port(), vel.get_input_port())
        if ny:
            Sy = np.zeros((ny, n))
            Sy[np.arange(ny), np.array(self.sensed_cables, dtype=int) - 1] = 1.0
            pick = b.AddSystem(MatrixGain(Sy))
            b.Connect(cables.GetOutputPort("tensions"), pick.get_input_port())
            out = b.AddSystem(Multiplexer([6, ny]))
            b.Connect(vel.get_output_port(), out.get_input_port(0))
            b.Connect(pick.get_output_port(), out.get_input_port(1))
            b.ExportOutput(out.get_output_port(), "outputs")
        else:
            b.ExportOutput(vel.get_output_port(), "outputs")
        # a constant generalised force, set per operating point to hold a freed base in place
        self._hold = b.AddSystem(ConstantVectorSource(np.zeros(plant.num_velocities())))
        b.Connect(self._hold.get_output_port(), plant.get_applied_generalized_force_input_port())
        self.diagram = b.Build()
        self.cables = cables

        names = [c.name for c in model.cables]
        self.input_names = ([f"{body}_{w}" for w in WRENCH_NAMES] + [f"delta_{names[k - 1]}" for k in self.stroke_cables]
                            + [f"delta_dot_{names[k - 1]}" for k in self.stroke_cables])
        self.output_names = ([f"{body}_v{a}" for a in "xyz"] + [f"{body}_w{a}" for a in "xyz"]
                             + [f"F_{names[k - 1]}" for k in self.sensed_cables])

    def context_at(self, q, v=None, hold=None):
        """A context at (q, v) in model order. ``hold``: model velocity indices (a freed base) on which a
        constant generalised force cancels the acceleration, so that the operating point is at rest there.

        Args:
            q: the coordinates, model order.
            v: the velocities, model order (None: at rest).
            hold: model velocity indices held at rest, or None.

        Returns:
            The diagram's context (inputs fixed at zero).
        """
        mp = self.model_plant
        ctx = self.diagram.CreateDefaultContext()
        pctx = mp.plant.GetMyMutableContextFromRoot(ctx)
        mp.set_positions(pctx, np.asarray(q, float))
        if v is not None:
            mp.plant.SetVelocities(pctx, mp.v_to_plant(np.asarray(v, float)))
        self.diagram.get_input_port(0).FixValue(ctx, np.zeros(self.diagram.get_input_port(0).size()))
        if hold is not None and len(hold):
            # The generalised force tau_b on the held coordinates b that makes their acceleration zero
            # while the others (s) move freely: M [a_s; 0] = f + [0; tau_b], with f = M a_free.
            pctx = mp.plant.GetMyContextFromRoot(ctx)
            nq = mp.plant.num_positions()
            a_free = self.diagram.EvalTimeDerivatives(ctx).CopyToVector()[nq:]   # plant velocity order
            M = mp.plant.CalcMassMatrix(pctx)
            f = M @ a_free
            b = mp.v_index[np.asarray(hold, dtype=int)]
            s_ = np.setdiff1d(np.arange(len(f)), b)
            a_s = np.linalg.solve(M[np.ix_(s_, s_)], f[s_])
            tau = np.zeros_like(f)
            tau[b] = M[np.ix_(b, s_)] @ a_s - f[b]
            self._hold.get_mutable_source_value(self._hold.GetMyMutableContextFromRoot(ctx)).set_value(tau)
        return ctx

    def linearize(self, q, v=None, hold=None) -> Linearization:
        """Linearise at positions q (model order) and velocities v (default 0: Linearize at rest;
        otherwise FirstOrderTaylorApproximation, whose constant terms are kept in ``f0``). ``hold``: see
        :meth:`context_at`.

        Args:
            q: the coordinates, model order.
            v: the velocities, model order (None: at rest).
            hold: model velocity indices held at rest, or None.

        Returns:
            The :class:`Linearization`.
        """
        mp = self.model_plant
        ctx = self.context_at(q, v, hold)
        moving = v is not None and np.any(np.asarray(v) != 0.0)
        if moving:
            sys = FirstOrderTaylorApproximation(self.diagram, ctx, InputPortIndex(0), OutputPortIndex(0))
        else:
            sys = Linearize(self.diagram, ctx, InputPortIndex(0), OutputPortIndex(0),
                            equilibrium_check_tolerance=float("inf"))  # checked by the caller
        nq = mp.plant.num_positions()
        perm = np.concatenate([mp.q_index, nq + mp.v_index])   # model order -> diagram state index
        A = np.asarray(sys.A())[np.ix_(perm, perm)]
        B = np.asarray(sys.B())[perm]
        C = np.asarray(sys.C())[:, perm]
        D = np.asarray(sys.D())
        xdot = self.diagram.EvalTimeDerivatives(ctx).CopyToVector()[perm]
        pctx = mp.plant.GetMyContextFromRoot(ctx)
        M = mp.plant.CalcMassMatrix(pctx)[np.ix_(mp.v_index, mp.v_index)]
        x0 = np.concatenate([mp.positions(pctx), mp.velocities(pctx)])
        kin = mp.kinematics
        # velocities follow the coordinates, except that ball/free joints have angular velocities
        v_names = [f"v_{n}" for n in kin.q_names]
        return Linearization(A, B, C, D, x0, xdot, M, list(kin.q_names), v_names,
                             self.input_names, self.output_names)
