"""Cable tensions and rest lengths that make a model follow a motion: inverse dynamics on the Drake plant.

With Drake's generalised velocities v (angular velocities for free joints) the equations of motion are
M v_dot + c(q, v) - tau_g = tau_cables = -J_v^T t, J_v = dL/dq N(q), q_dot = N(q) v. Given (q, v, v_dot)
the tensions t solve J_v^T t = -tau_id, with tau_id = M v_dot + c - tau_g from CalcInverseDynamics.
For the ch. 8 manipulator J_v is square and full rank (no self-stress): the tensions are unique. A
redundant structure gets the minimum-norm (bilateral) tensions here; a tension-bounded choice is the
job of a controller. This is the core of computed-torque control and of moving operating points.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import DiagramBuilder

from tensdrake import cable_law
from tensdrake.allocation import Allocation, allocate
from tensdrake.model import ModelError, Tensegrity
from tensdrake.statics import null_space

from .plant import build_plant


class InverseDynamics:
    """A continuous plant of ``model`` (no cables, no visuals) and the formulas above, in model order.

    Args:
        model: the structure.
    """

    def __init__(self, model: Tensegrity):
        b = DiagramBuilder()
        self.model_plant = mp = build_plant(b, model, 0.0, visuals=False)
        self._diagram = b.Build()
        self._ctx = self._diagram.CreateDefaultContext()
        self.plant, self.context = mp.plant, mp.plant.GetMyMutableContextFromRoot(self._ctx)
        self.model = model

    def velocities(self, q, q_dot, q_ddot, h: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
        """(v, v_dot) from coordinate rates: v = N^-1 q_dot, v_dot = N^-1 q_ddot + d(N^-1)/dt q_dot, the
        last by a central difference along q_dot (O(h^2) ~ 1e-10 relative).

        Args:
            q: the coordinates, model order.
            q_dot: their rates.
            q_ddot: their second derivatives.
            h: the difference's step (x q_dot).

        Returns:
            ``(v, v_dot)``, model order.
        """
        q, q_dot, q_ddot = (np.asarray(x, float) for x in (q, q_dot, q_ddot))
        mp = self.model_plant

        def to_v(qq, rate):
            mp.set_positions(self.context, qq)
            return mp.v_from_plant(self.plant.MapQDotToVelocity(self.context, mp.q_to_plant(rate)))

        v_dot = to_v(q, q_ddot) + (to_v(q + h * q_dot, q_dot) - to_v(q - h * q_dot, q_dot)) / (2 * h)
        return to_v(q, q_dot), v_dot

    def velocity_jacobian(self, q) -> np.ndarray:
        """J_v = dL/dq N(q): cable length rates per unit generalised velocity (n_cables x nv).

        Args:
            q: the coordinates, model order.

        Returns:
            J_v.
        """
        mp = self.model_plant
        mp.set_positions(self.context, np.asarray(q, float))
        nv = self.plant.num_velocities()
        N = np.array([mp.q_from_plant(self.plant.MapVelocityToQDot(self.context, mp.v_to_plant(e)))
                      for e in np.eye(nv)]).T
        return mp.kinematics.cable_jacobian(q) @ N

    def _coordinate_map(self, q) -> np.ndarray:
        mp = self.model_plant
        mp.set_positions(self.context, np.asarray(q, float))
        return np.array([mp.q_from_plant(self.plant.MapVelocityToQDot(self.context, mp.v_to_plant(e)))
                         for e in np.eye(self.plant.num_velocities())]).T

    def _still_force(self, q, tau: np.ndarray) -> np.ndarray:
        """``tau`` without its part along the directions that move no node (a ball-jointed strut spinning
        about its own axis: no cable acts there, so the gyroscopic torque of the motion on that spin,
        ~1e-7 of the load for a 1 cm strut, is left to the spin, which the strut then does)."""
        if getattr(self, "_no_still", False):
            return tau
        Z = null_space(self.model_plant.kinematics.node_jacobian(np.asarray(q, float)) @ self._coordinate_map(q))
        if Z.shape[1] == 0:
            self._no_still = True            # a joint tree without such directions has them nowhere
            return tau
        return tau - Z @ (Z.T @ tau)

    def generalised_force(self, q, v, v_dot) -> np.ndarray:
        """tau_id = M v_dot + c(q, v) - tau_g (model order): the generalised force the cables must supply,
        with the opposite sign (tau_cables = -J_v^T t = tau_id).

        Args:
            q: the coordinates, model order.
            v: Drake's generalised velocities, model order.
            v_dot: their time derivatives.

        Returns:
            tau_id, model order (N, N m).
        """
        mp = self.model_plant
        mp.set_positions(self.context, np.asarray(q, float))
        self.plant.SetVelocities(self.context, mp.v_to_plant(np.asarray(v, float)))
        forces = MultibodyForces(self.plant)
        self.plant.CalcForceElementsContribution(self.context, forces)   # gravity (and joint damping)
        return mp.v_from_plant(self.plant.CalcInverseDynamics(self.context, mp.v_to_plant(np.asarray(v_dot, float)),
                                                              forces))

    def allocation(self, q, v, v_dot, t_min: float = 0.0, t_max: float = np.inf,
                   bilateral: bool = True) -> Allocation:
        """The one tension solve (:func:`tensdrake.allocation.allocate`) for J_v^T t = -tau_id:
        minimum-norm tensions with bilateral cables, else the least tensions within [t_min, t_max].

        Args:
            q: the coordinates, model order.
            v: Drake's generalised velocities, model order.
            v_dot: their time derivatives.
            t_min: N, the least tension (tension-only).
            t_max: N, the largest tension.
            bilateral: cables may push.

        Returns:
            The :class:`tensdrake.allocation.Allocation`.
        """
        return allocate(self.velocity_jacobian(q).T, -self._still_force(q, self.generalised_force(q, v, v_dot)),
                        t_min=t_min, t_max=t_max, bilateral=bilateral)

    def tensions(self, q, v, v_dot, t_min: float | None = None) -> np.ndarray:
        """Cable tensions (N, cable order) that produce the accelerations v_dot at (q, v): minimum-norm
        (cables may push), or with ``t_min`` the least tension-only ones with every cable >= t_min.

        Args:
            q: the coordinates, model order.
            v: Drake's generalised velocities, model order.
            v_dot: their time derivatives.
            t_min: N, or None (minimum-norm, cables may push).

        Returns:
            The tensions, N, cable order.

        Raises:
            ModelError: no tensions (or none within the bound) produce the motion.
        """
        al = self.allocation(q, v, v_dot, t_min=t_min or 0.0, bilateral=t_min is None)
        if not al.held:
            raise ModelError(f"{self.model.name}: no cable tensions produce this motion "
                             f"(generalised force residual {al.residual:.3g})")
        if t_min is not None and not al.feasible:
            raise ModelError(f"{self.model.name}: no tension-only cable tensions >= {t_min} N produce this "
                             f"motion" + (f": the best minimum is {al.best_min_tension:.4g} N, limited by cables "
                                          f"{al.limiting_cables}" if al.best_min_tension is not None else
                                          f" (the tensions are unique and cables "
                                          f"{[i + 1 for i in np.flatnonzero(al.tensions < t_min)]} fall below it)"))
        return al.tensions

    def rest_lengths(self, q, v, v_dot) -> tuple[np.ndarray, np.ndarray]:
        """(rest lengths, tensions): the rest lengths (zero stroke) whose total tensions, damping included,
        are the inverse-dynamics tensions at (q, v, v_dot).

        Args:
            q: the coordinates, model order.
            v: Drake's generalised velocities, model order.
            v_dot: their time derivatives.

        Returns:
            ``(rest_lengths, tensions)``: m and N, cable order.

        Raises:
            ModelError: no tensions produce the motion, or the rest-length solve does not converge.
        """
        t = self.tensions(q, v, v_dot)
        kin = self.model_plant.kinematics
        L, L_dot = kin.cable_lengths(q), self.velocity_jacobian(q) @ np.asarray(v, float)
        k_s, b_s, l_a00, c_a = cable_law.cable_parameters(self.model)
        try:
            L0 = cable_law.rest_length_for_moving_tension(t, L, L_dot, k_s, b_s, l_a00, c_a)
        except ValueError as e:
            raise ModelError(f"{self.model.name}: {e}") from None
        return L0, t
