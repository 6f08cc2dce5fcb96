"""Static equilibrium of the Drake model: coordinates q where gravity and cable forces balance.

The residual is the plant's generalised force at v = 0,

    r(q) = M(q) vdot(q, v = 0) = tau_gravity(q) + tau_cables(q)     (joint damping and Coriolis vanish),

evaluated through the very diagram that simulates (plant + cable system), so the equilibrium found is
the simulation's. The Jacobian dr/dq comes from the AutoDiffXd copy of the diagram (exact), and the
solve is Levenberg-Marquardt (MINPACK through scipy): a prestress-only mechanism or a strut spinning
about its own axis makes dr/dq singular, which a plain Newton step would not survive.

A solve that does not reach the tolerance raises :class:`EquilibriumError`; a non-converged state is
never returned.
"""

from __future__ import annotations

from dataclasses import dataclass, replace, replace as _replace

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from scipy.optimize import least_squares

from tensdrake.kinematics import Kinematics
from tensdrake.model import ModelError, Tensegrity
from tensdrake.prestress import model_at_pose
from tensdrake.statics import rest_lengths_for_pose

from .plant import ModelDiagram, build_diagram

# Converged when max |r| <= RTOL x force scale (largest cable tension or weight, times the structure's
# size): round-off in r is ~1e-15 of that scale, and a millionth of it is far below anything physical.
RTOL = 1e-9


class EquilibriumError(ModelError):
    """No static equilibrium was found (the message says how close the solve got)."""


@dataclass
class EquilibriumResult:
    """A static equilibrium (:func:`solve_equilibrium`).

    Args:
        q: the coordinates at equilibrium, model order.
        residual: the largest generalised force at q, N or N m.
        relative_residual: residual / force_scale.
        converged: below the solve's tolerance.
        tensions: the cable tensions, N, cable order.
        lengths: the cable lengths, m, cable order.
        iterations: the solver's function evaluations.
        force_scale: the size of a generalised force (:func:`force_scale`), N m.
    """
    q: np.ndarray              # model-order coordinates at equilibrium
    residual: float            # max |generalised force| at q (N or N m)
    relative_residual: float   # residual / force scale
    converged: bool
    tensions: np.ndarray       # N, cable order
    lengths: np.ndarray        # m, cable order
    iterations: int
    force_scale: float


class StaticResidual:
    """r(q) and dr/dq of a plant + cables diagram, in model coordinate order (at rest, v = 0).

    Args:
        md: a continuous :class:`tensdrake.diagrams.plant.ModelDiagram`.
    """

    def __init__(self, md: ModelDiagram):
        self.md = md
        self.mp = md.model_plant
        self.ctx = md.diagram.CreateDefaultContext()
        self.plant_ctx = md.plant.GetMyContextFromRoot(self.ctx)
        self.cables_ctx = md.cables.GetMyContextFromRoot(self.ctx)
        self._ad = None

    def _ad_setup(self):
        if self._ad is None:
            diagram = self.md.diagram.ToAutoDiffXd()
            ctx = diagram.CreateDefaultContext()
            ctx.SetTimeStateAndParametersFrom(self.ctx)  # same fixed inputs/parameters
            plant = diagram.GetSubsystemByName(self.md.plant.get_name())
            self._ad = (diagram, ctx, plant, plant.GetMyContextFromRoot(ctx))
        return self._ad

    def _set_state(self, q) -> None:
        mp = self.mp
        mp.plant.SetPositions(self.plant_ctx, mp.q_to_plant(np.asarray(q, float)))
        mp.plant.SetVelocities(self.plant_ctx, np.zeros(mp.plant.num_velocities()))

    def value(self, q) -> np.ndarray:
        """The unbalanced generalised force M v_dot at q, at rest.

        Args:
            q: the coordinates, model order.

        Returns:
            r, model velocity order (N, N m).
        """
        mp = self.mp
        self._set_state(q)
        xdot = self.md.diagram.EvalTimeDerivatives(self.ctx).CopyToVector()
        nq = mp.plant.num_positions()
        tau = mp.plant.CalcMassMatrix(self.plant_ctx) @ xdot[nq:nq + mp.plant.num_velocities()]
        return mp.v_from_plant(tau)

    def jacobian(self, q) -> np.ndarray:
        """dr/dq by Drake's autodiff.

        Args:
            q: the coordinates, model order.

        Returns:
            The Jacobian, (nv, nq).
        """
        diagram, ctx, plant, pctx = self._ad_setup()
        mp = self.mp
        nq = plant.num_positions()
        q_ad = InitializeAutoDiff(np.asarray(q, float)).ravel()   # derivatives w.r.t. model-order q
        q_plant = np.empty(nq, dtype=object)
        q_plant[mp.q_index] = q_ad
        plant.SetPositions(pctx, q_plant)
        plant.SetVelocities(pctx, np.array([AutoDiffXd(0.0)] * plant.num_velocities()))
        xdot = diagram.EvalTimeDerivatives(ctx).CopyToVector()
        M = plant.CalcMassMatrix(pctx)
        tau = M @ xdot[nq:nq + plant.num_velocities()]
        J = ExtractGradient(mp.v_from_plant(tau))
        return np.asarray(J, float).reshape(len(tau), len(q_ad))

    def tensions_lengths(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The cables' tensions and lengths at q, at rest.

        Args:
            q: the coordinates, model order.

        Returns:
            ``(tensions, lengths)``: N and m, cable order.
        """
        self._set_state(q)
        t = self.md.cables.GetOutputPort("tensions").Eval(self.cables_ctx)
        L = self.md.cables.GetOutputPort("lengths").Eval(self.cables_ctx)
        return np.array(t, float), np.array(L, float)


def force_scale(model: Tensegrity, tensions, kinematics: Kinematics | None = None) -> float:
    """Largest tension or weight (N) times the structure's size (m): the size of a generalised force.
    ``kinematics``: the model's, if already built.

    Args:
        model: the structure.
        tensions: the cable tensions, N.
        kinematics: the model's :class:`~tensdrake.kinematics.Kinematics`, or None.

    Returns:
        The scale, N m.
    """
    x = model.positions()
    size = float(np.linalg.norm(x.max(axis=0) - x.min(axis=0))) or 1.0
    kin = Kinematics(model) if kinematics is None else kinematics
    weight = float(np.sum(kin.body_mass) * np.linalg.norm(model.gravity))
    return max(float(np.max(np.abs(tensions), initial=0.0)), weight, 1e-12) * size


def solve_equilibrium(model: Tensegrity, rest_lengths=None, q_guess=None, bilateral: bool = False,
                      rtol: float = RTOL, max_evaluations: int = 400, diagram: ModelDiagram | None = None
                      ) -> EquilibriumResult:
    """Coordinates q (model order) where gravity and the cables balance, starting from ``q_guess``
    (default: the model configuration). ``rest_lengths`` (cable order) default to the model's.
    ``diagram``: a continuous plant + cables diagram of ``model`` to reuse; it carries its own rest lengths
    and cable option, so ``rest_lengths`` and ``bilateral`` are then not used.

    Args:
        model: the structure.
        rest_lengths: the cables' rest lengths, m (None: the model's).
        q_guess: the start, model order (None: the model configuration).
        bilateral: cables may push.
        rtol: the tolerance on the residual, relative to the force scale.
        max_evaluations: the most residual evaluations.
        diagram: a continuous plant + cables diagram of ``model`` to reuse, or None.

    Returns:
        The :class:`EquilibriumResult`.

    Raises:
        ModelError: a bad ``q_guess``.
        EquilibriumError: the residual does not fall below ``rtol`` x the force scale.
    """
    md = diagram or build_diagram(model, time_step=0.0, bilateral=bilateral, rest_lengths=rest_lengths,
                                  visuals=False)
    bilateral = md.bilateral
    res = StaticResidual(md)
    kin = md.model_plant.kinematics
    q0 = kin.q0 if q_guess is None else np.asarray(q_guess, float).ravel()
    if q0.shape != (model.dof,):
        raise ModelError(f"{model.name}: q_guess has {q0.size} coordinates, the model has {model.dof}")
    if not np.all(np.isfinite(q0)):
        raise ModelError(f"{model.name}: q_guess must be finite")
    t_start, _ = res.tensions_lengths(q0)
    scale0 = force_scale(model, t_start, kin)

    def lm(residual: StaticResidual, q) -> tuple[np.ndarray, int]:
        if np.max(np.abs(residual.value(q)), initial=0.0) == 0.0:
            return np.asarray(q, float), 0
        sol = least_squares(residual.value, q, jac=residual.jacobian, method="lm", xtol=1e-15, ftol=1e-15,
                            gtol=1e-15, max_nfev=max_evaluations)
        return sol.x, int(sol.nfev)

    def converged(q) -> bool:
        return float(np.max(np.abs(res.value(q)), initial=0.0)) <= rtol * scale0

    sol_q, nfev = lm(res, q0)
    if not bilateral and not converged(sol_q):
        # Tension-only cables make r(q) kinked where a cable goes slack, and LM can stall on a kink with
        # cables slack that are taut at the solution (the S3 simplex with cable 5 shortened 20 mm: from
        # 17 of 40 starts within 1e-6 of home). Which starts stall depends on round-off, i.e. on the
        # machine and library versions. The bilateral problem is smooth: solve it, then restart the
        # tension-only solve from its answer (converged from all 40 starts).
        bl = StaticResidual(build_diagram(model, time_step=0.0, bilateral=True, rest_lengths=md.rest_lengths,
                                          visuals=False))
        q_b, n_b = lm(bl, q0)
        q_t, n_t = lm(res, q_b)
        nfev += n_b + n_t
        if converged(q_t) or (np.max(np.abs(res.value(q_t))) < np.max(np.abs(res.value(sol_q)))):
            sol_q = q_t
    r = res.value(sol_q)
    t, L = res.tensions_lengths(sol_q)
    scale = force_scale(model, np.concatenate([t, t_start]), kin)
    resid = float(np.max(np.abs(r), initial=0.0))
    rel = resid / scale
    if not rel <= rtol:
        raise EquilibriumError(
            f"{model.name}: no static equilibrium found: the generalised force is still {resid:.3g} "
            f"(relative {rel:.2g} > {rtol:g}) after {nfev} evaluations"
            + ("; every cable is slack" if np.all(t == 0) and len(t) else "")
            + (" (tension-only cables; bilateral=True lets them push)" if not bilateral else ""))
    return EquilibriumResult(np.array(sol_q), resid, rel, True, t, L, nfev, scale)


# --------------------------------------------------------------------------------------------------
# Which rest lengths hold a model where it starts
# --------------------------------------------------------------------------------------------------

@dataclass
class HomeRestLengths:
    """The cables that hold a model at its model configuration (its "home"), for a passive run or modes.

    Not to be confused with :class:`tensdrake.diagrams.vibration_plants.OperatingPoint`, a state on the reference
    trajectory (pose, velocity, rest lengths, tensions) at which the chapter-8 plants are linearised.

    Args:
        rest_lengths: m, cable order (None: the model's own).
        bilateral: the cable law they hold the home with.
        source: ``model`` or ``inverse statics at the model configuration``.
        note: what a summary should say about it (may be empty).
    """
    rest_lengths: np.ndarray | None   # None: the model's own
    bilateral: bool
    source: str                       # "model" or "inverse statics at the model configuration"
    note: str = ""


def home_rest_lengths(model: Tensegrity, bilateral: bool = False, kinematics: Kinematics | None = None) -> HomeRestLengths:
    """Rest lengths and cable option for a passive run or a linearisation at the model configuration.

    A model with rest lengths uses them. One without (the chapter-8 manipulator: its rest lengths are
    commanded) is held at its model configuration (home) by the rest lengths of inverse statics:
    tension-only if that holds the pose (and ``bilateral`` is False), else bilateral cables as in the
    thesis (at the manipulator's home the gravity-balancing tensions are unique and some compressive,
    so tension-only cables cannot hold it). ``note`` says which, for the summaries. ``kinematics``: the
    model's, when the caller has built it already.

    Args:
        model: the structure.
        bilateral: cables may push (else tension-only is tried first).
        kinematics: the model's :class:`~tensdrake.kinematics.Kinematics`, or None (built here).

    Returns:
        The :class:`HomeRestLengths`.
    """
    missing = [c.name for c in model.cables if c.rest_length is None]
    if not missing:
        return HomeRestLengths(None, bool(bilateral), "model")
    source = "inverse statics at the model configuration"
    lacks = (f"{model.name} has no rest lengths in its data" if len(missing) == len(model.cables)
             else f"{model.name} gives no rest length for cables {', '.join(missing)}")
    why = ""
    if not bilateral:
        try:
            L0, _ = rest_lengths_for_pose(kinematics or model, bilateral=False)
            return HomeRestLengths(np.asarray(L0, float), False, source,
                                   f"{lacks}: the model configuration is held by tension-only rest lengths "
                                   f"from inverse statics")
        except ModelError:
            why = "; tension-only cables cannot hold it"
    L0, res = rest_lengths_for_pose(kinematics or model, bilateral=True)
    pushing = res.compressive_cables
    note = (f"{lacks}: the model configuration (home) is held by rest lengths from inverse statics with "
            f"bilateral cables" + (f" (cables {', '.join(map(str, pushing))} push)" if pushing else "") + why)
    return HomeRestLengths(np.asarray(L0, float), True, source, note)


# The former names (before the trajectory's OperatingPoint of tensdrake.diagrams.vibration_plants existed beside
# them); kept so that older callers still import. New code: home_rest_lengths / HomeRestLengths.
operating_point = home_rest_lengths
OperatingPoint = HomeRestLengths


# --------------------------------------------------------------------------------------------------
# Settling a hand-written structure
# --------------------------------------------------------------------------------------------------

@dataclass
class Settled:
    """A structure moved to where its own rest lengths hold it (:func:`settle`).

    Args:
        model: the settled structure (nodes and platforms at the equilibrium, rest lengths kept).
        equilibrium: the equilibrium found.
        displacement: the largest node displacement from the given positions, m.
        tolerance: the relative residual the solve reached at most.
        slack_cables: tension-only cables slack at the equilibrium, 1-based.
    """
    model: Tensegrity              # nodes and platforms at the equilibrium, rest lengths kept (prestress dropped)
    equilibrium: EquilibriumResult
    displacement: float            # m, the largest node displacement from the given positions
    tolerance: float               # the relative residual the solve reached at most (RTOL)
    slack_cables: list[int]        # 1-based, tension-only cables slack at the equilibrium


def settle(model: Tensegrity, bilateral: bool = False, rtol: float = RTOL) -> Settled:
    """Where ``model`` comes to rest under gravity with its own rest lengths (or prestress): the static
    equilibrium of :func:`solve_equilibrium` (every generalised force below ``rtol`` x the force scale,
    the largest tension or weight times the structure's size), found from the given positions, and the
    model moved there rigidly body by body (``tensdrake.prestress.model_at_pose``), each cable keeping
    its rest length (written as the tension it pulls there, its prestress, when it is taut). A
    hand-written structure is an equilibrium only to the digits its coordinates were written with; the settled one is one to the solve's tolerance.

    Args:
        model: the structure (every cable with a rest length or a prestress).
        bilateral: cables may push.
        rtol: the solve's tolerance, relative to the force scale.

    Returns:
        The :class:`Settled`.

    Raises:
        ModelError: a cable without rest length.
        EquilibriumError: no equilibrium found.
    """
    missing = [c.name for c in model.cables if c.rest_length is None]
    if missing:
        raise ModelError(f"{model.name}: cables {', '.join(missing)} have neither a rest length nor a prestress: "
                         f"settling keeps each cable's rest length (give them, or find them by inverse statics "
                         f"with `tensdrake statics`)")
    eq = solve_equilibrium(model, bilateral=bilateral, rtol=rtol)
    moved = model_at_pose(model, eq.q)
    # a taut cable keeps its rest length as the tension it pulls at the settled pose (the same number, to
    # round-off: the rest length follows from it by the force law); a slack one its rest length
    moved = _replace(moved, cables=tuple(
        _replace(c, prestress=float(t), rest_length=None) if t > 0 else _replace(c, rest_length=old.rest_length)
        for c, old, t in zip(moved.cables, model.cables, eq.tensions)))
    moved = Tensegrity.from_dict(moved.to_dict())
    shift = float(np.max(np.linalg.norm(Kinematics(model).node_positions(eq.q) - model.positions(), axis=1)))
    note = f"settled under gravity ({shift * 1e3:.3g} mm from the given positions)"
    moved = replace(moved, description=f"{model.description}; {note}" if model.description else note)
    slack = [] if bilateral else [i + 1 for i, t in enumerate(eq.tensions) if t <= 0.0]
    return Settled(moved, eq, shift, rtol, slack)
