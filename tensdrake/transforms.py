"""Model-to-model transforms: the structure with its piezo stacks on other cables (home tensions kept),
the structure with its base free (a body welded to the world on a free joint, for base excitation)."""

from __future__ import annotations

from dataclasses import replace

from .cable_law import rest_length_for_tension
from .kinematics import Kinematics
from .model import WORLD, ModelError, Tensegrity


def with_piezo_cables(model: Tensegrity, numbers) -> Tensegrity:
    """``model`` with its piezo stacks moved to the cables ``numbers`` (1-based): the cables that lose a
    stack become spool cables. A prestressed model (every cable gives ``prestress`` and ``rest_length``)
    keeps every home tension: each new rest length is eq. 9.30 (``cable_law.rest_length_for_tension``)
    at the home length with the cable's (new) stack. A model without rest lengths (held by inverse
    statics, such as the thesis's manipulator) only moves the stacks. The piezo stacks must all be
    alike (the one stack that is moved).

    Args:
        model: the structure.
        numbers: the cables that get the stacks, 1-based.

    Returns:
        The changed structure.

    Raises:
        ModelError: bad numbers, stacks of more than one kind, or cables without a home tension.
    """
    n = len(model.cables)
    chosen = sorted({int(k) for k in numbers})
    if not chosen or any(not 1 <= k <= n for k in chosen):
        raise ModelError(f"{model.name}: piezo cables must be cable numbers in 1..{n} (got {list(numbers)})")
    stacks = {c.piezo for c in model.cables if c.actuation == "piezo"}
    if len(stacks) != 1:
        raise ModelError(f"{model.name}: moving the piezo stacks needs one kind of stack (found {len(stacks)})")
    stack = stacks.pop()
    held_by_statics = all(c.rest_length is None for c in model.cables)
    missing = [c.name for c in model.cables if c.prestress is None or c.rest_length is None]
    if missing and not held_by_statics:
        raise ModelError(f"{model.name}: cables {missing} have no home tension (prestress): cannot keep it")
    kin = Kinematics(model)
    L = kin.cable_lengths(kin.q0)
    cables = []
    for i, c in enumerate(model.cables):
        piezo = stack if i + 1 in chosen else None
        actuation = "piezo" if piezo else ("spool" if c.actuation == "piezo" else c.actuation)
        la, ca = (piezo.rest_length, 1.0 / piezo.stiffness) if piezo else (0.0, 0.0)
        L0 = None if held_by_statics else float(rest_length_for_tension(c.prestress, L[i], c.specific_stiffness,
                                                                         la, ca))
        cables.append(replace(c, actuation=actuation, piezo=piezo, rest_length=L0))
    return replace(model, cables=tuple(cables))


def movable_base(model: Tensegrity) -> tuple[Tensegrity, list[str]]:
    """A copy where every body welded to the world hangs on a free joint instead (for base excitation).

    A model with no such weld is returned as is.

    Args:
        model: the structure.

    Returns:
        ``(model, freed)``: the copy and the names of the freed joints.
    """
    freed = [j.name for j in model.joints if j.kind == "weld" and j.parent == WORLD]
    joints = tuple(replace(j, kind="free", node=None) if j.name in freed else j for j in model.joints)
    return replace(model, joints=joints), freed
