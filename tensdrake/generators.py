"""Generated structure families for scaling studies: ``tower-n`` and ``manipulator-n`` (n stages).

Both come from one form-found geometry (:func:`tensdrake.formfinding.prism_tower_form`): a class-1
tower of stacked p-prisms (no two struts touch) whose cables carry a self-stress. Materials follow
chapter 8: struts are 0.01 m aluminium-density bars (2700 kg/m^3), cables k_s = 179e3 N,
b_s = 17 N s. Rest lengths give the self-stress (scaled so the largest strut force is ``prestress``)
plus the minimum-norm gravity tensions when the load lies in the range of the equilibrium matrix, so
the structure is in static equilibrium at its model configuration (eq. 9.30 via cable_law).

* ``prism_tower``: base ring fixed (bottom-stage struts on ball joints to the world at their bottom
  node), every other strut on a ``free`` joint. Cables: p (6 stages - 4); for scaling studies e.g.
  (stages, p) = (1, 5): 10 cables, (1, 9): 18, (4, 5): 100, (9, 6): 300 (built in 0.02..1 s).
* ``prism_manipulator``: the chapter-8 joint pattern over n >= 2 stages: a base platform welded to
  the world, a free top platform, first-stage struts on universal joints to the base, last-stage
  struts on universal joints to the top platform, the middle stages free. The top ring cables become
  the top platform (they would join two points of one rigid body). Cables: p (6 stages - 5).
  Its cable pattern is the tower's (saddle + diagonal cables), not the 18-cable chapter-8 pattern.

Each generated structure keeps one first-order mechanism in its top stage (as a single prism has);
the self-stress stiffens it (``statics.prestress_stiffness`` > 0). Gravity does work on it, so the
gravity tensions are not in the range of the equilibrium matrix: the rest lengths then hold the
self-stress only, and under gravity the structure settles by a small sag (find it by a static solve).
The description of each model says which case applies.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .formfinding import TowerForm, prism_tower_form
from .model import Cable, Joint, ModelError, Node, Piezo, Platform, Strut, Tensegrity
from .statics import inverse_statics, rest_lengths_for_tensions

STRUT_DIAMETER = 0.01      # m, as ch. 8
DENSITY = 2700.0           # kg/m^3, as ch. 8
CABLE_STIFFNESS = 179e3    # N (specific stiffness k_s), ch. 8
CABLE_DAMPING = 17.0       # N s (specific damping b_s), ch. 8
GRAVITY = (0.0, 0.0, -9.80665)
# the piezo stack of a cable named in ``piezo``: the chapter-8 manipulator's (k_a, l_a00, +-60 um)
PIEZO = Piezo(stiffness=11.86e6, rest_length=0.061, stroke_min=-60e-6, stroke_max=60e-6)
# The sizes the catalog offers (every one is built by the tests): stages from .. to.
FAMILY_STAGES = {"tower": (1, 10), "manipulator": (2, 10)}
FAMILIES = tuple(FAMILY_STAGES)
FAMILY_SUMMARIES = {
    "tower": "generated N-stage class-1 tower of 3-prisms (form-found, ch. 8 materials): base ring on ball "
             "joints, the other struts free, held by a self-stress",
    "manipulator": "generated N-stage manipulator: the ch. 8 joint pattern on the form-found tower (base "
                   "platform welded, top platform free, end stages on universal joints)",
}


def family(name: str, n: int, **options) -> Tensegrity:
    """``family("tower", n)`` or ``family("manipulator", n)``, n stages in FAMILY_STAGES (1..10, 2..10);
    ``options`` go to :func:`prism_tower` / :func:`prism_manipulator` (``struts_per_stage``, ``piezo``,
    ``prestress``, ``radius``, ``stage_height``, ``overlap``).

    Args:
        name: ``tower`` or ``manipulator``.
        n: the number of stages.
        **options: passed to the family's builder.

    Returns:
        The structure, named ``<name>-<n>``.

    Raises:
        ModelError: an unknown family or a number of stages out of range.
    """
    if name not in FAMILIES:
        raise ModelError(f"unknown family {name!r}: use one of {', '.join(FAMILIES)}")
    lo, hi = FAMILY_STAGES[name]
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not lo <= n <= hi:
        raise ModelError(f"{name}-{n}: the number of stages must be an integer in {lo}..{hi}"
                         + (" (the first and the last stage hang on different platforms)" if lo == 2 else ""))
    if name == "tower":
        return prism_tower(int(n), name=f"tower-{n}", **options)
    return prism_manipulator(int(n), name=f"manipulator-{n}", **options)


def piezo_cables(names: list[str], groups: list[str], spec) -> set[int]:
    """0-based indices of the cables ``spec`` names: a group (``vertical`` takes every cable whose group's
    first word is that, ``vertical 1`` one stage's), cable names (``C7``), 1-based numbers or ranges
    (``7-12``), as a list or joined by ``+`` in one string; empty: none.

    Args:
        names: the cables' names, in order.
        groups: their groups, in order.
        spec: the specification (a string, a list, or None).

    Returns:
        The indices.

    Raises:
        ModelError: an item that names no cable, or a number out of range.
    """
    if spec is None or spec == "" or spec == ():
        return set()
    items = spec.split("+") if isinstance(spec, str) else list(spec)
    out = set()
    for it in items:
        text = str(it).strip()
        hits = [i for i, g in enumerate(groups) if g == text or g.split(" ")[0] == text]
        hits += [i for i, nm in enumerate(names) if nm == text]
        lo, dash, hi = text.partition("-")
        if not hits and lo.isdigit() and (not dash or hi.isdigit()):
            a, b = int(lo), int(hi) if dash else int(lo)
            if not 1 <= a <= b <= len(names):
                raise ModelError(f"piezo cables: {text!r} is outside 1..{len(names)}")
            hits = list(range(a - 1, b))
        if not hits:
            kinds = sorted({g.split(" ")[0] for g in groups})
            raise ModelError(f"piezo cables: {text!r} names no cable: give a group ({', '.join(kinds)}), cable names "
                             f"(C1 ..) or numbers/ranges (1-{len(names)}), joined by '+'")
        out.update(hits)
    return out


# --------------------------------------------------------------------------------------------------

def _names(form: TowerForm):
    p = form.p
    nodes = []
    for r in range(2 * form.stages):
        ring = ("B" if r % 2 == 0 else "T") + str(r // 2 + 1)
        nodes += [f"{ring}.{j + 1}" for j in range(p)]
    return nodes


def _build(form: TowerForm, prestress: float, keep) -> tuple[list[Node], list[Strut], list[tuple]]:
    """Nodes, struts (named S<stage>.<i>) and the kept cables as (node, node, group, stage, self-stress
    force N), the self-stress scaled so that the largest strut compression is ``prestress``."""
    names = _names(form)
    nodes = [Node(nm, tuple(float(v) for v in x)) for nm, x in zip(names, form.positions)]
    struts, cables = [], []
    forces = form.forces()
    scale = prestress / float(np.max(-forces[form.is_strut]))
    counter = {}
    for e, ((i, j), grp, k) in enumerate(zip(form.elements, form.groups, form.stage_of)):
        if grp == "strut":
            counter[k] = counter.get(k, 0) + 1
            struts.append(Strut(f"S{k + 1}.{counter[k]}", (names[i], names[j]), diameter=STRUT_DIAMETER,
                                density=DENSITY))
        elif keep(e):
            cables.append((names[i], names[j], grp, k, scale * forces[e]))
    return nodes, struts, cables


def _finish(name, nodes, struts, cable_data, platforms, joints, gravity, description, piezo=None) -> Tensegrity:

    groups = [f"{grp} {k + 1}" for (_, _, grp, k, _) in cable_data]
    stacks = piezo_cables([f"C{c + 1}" for c in range(len(cable_data))], groups, piezo)
    cables = tuple(Cable(f"C{c + 1}", (a, b), specific_stiffness=CABLE_STIFFNESS,
                         specific_damping=CABLE_DAMPING, group=groups[c],
                         actuation="piezo" if c in stacks else "passive", piezo=PIEZO if c in stacks else None)
                   for c, (a, b, grp, k, _) in enumerate(cable_data))
    if stacks:
        description += f"; piezo stacks on {', '.join(f'C{c + 1}' for c in sorted(stacks))}"
    model = Tensegrity(name, tuple(nodes), tuple(struts), cables, platforms=tuple(platforms),
                       joints=tuple(joints), gravity=tuple(gravity), description=description)
    t = np.array([c[4] for c in cable_data])
    note = "self-stress only (gravity off)"
    if any(gravity):
        g = inverse_statics(model, bilateral=True)
        if g.held and np.all(t + g.tensions > 0):
            t = t + g.tensions
            note = "self-stress plus the minimum-norm gravity tensions: in static equilibrium under gravity"
        else:
            note = ("self-stress only: gravity " + ("does work on a mechanism" if not g.held else
                                                     "would slacken a cable") + " (not balanced)")
    L0 = rest_lengths_for_tensions(model, t, model.cable_lengths())
    return replace(model.with_rest_lengths(L0), description=f"{description}; rest lengths: {note}")


def prism_tower(stages: int, struts_per_stage: int = 3, radius: float = 0.25, stage_height: float = 0.5,
                overlap: float = 0.15, prestress: float = 100.0, gravity=GRAVITY,
                name: str | None = None, piezo=None) -> Tensegrity:
    """A class-1 tower of ``stages`` stacked prisms with ``struts_per_stage`` struts each (see module).

    ``prestress`` is the largest strut compression of the self-stress (N); ``piezo`` the cables that get
    a piezo stack (:func:`piezo_cables`: e.g. ``"vertical"``, ``"vertical 1"``, ``"1-3+7"``).

    Args:
        stages: the number of prisms.
        struts_per_stage: p, the struts of each prism (>= 3).
        radius: m, the rings' radius.
        stage_height: m, the height of one prism.
        overlap: m, how far consecutive prisms overlap (stage k's bottom ring sits at k (stage_height -
            overlap)).
        prestress: N, the largest strut compression of the self-stress (> 0).
        gravity: the gravity vector, m/s^2.
        name: the structure's name (None: ``prism-tower-<stages>x<p>``).
        piezo: the cables with a piezo stack (see :func:`piezo_cables`), or None.

    Returns:
        The structure.

    Raises:
        ModelError: a bad prestress, or a form that cannot be found.
    """
    if not (np.isfinite(prestress) and prestress > 0):
        raise ModelError(f"tower prestress must be positive (got {prestress})")
    form = prism_tower_form(stages, struts_per_stage, radius, stage_height, overlap)
    nodes, struts, cables = _build(form, prestress, keep=lambda e: True)
    p = struts_per_stage
    base = {nd.name for nd in nodes[:p]}
    joints = []
    for s in struts:
        if s.nodes[0] in base:
            joints.append(Joint(f"J{s.name}", "ball", child=s.name, node=s.nodes[0]))
        else:
            joints.append(Joint(f"J{s.name}", "free", child=s.name))
    nm = name or f"prism-tower-{stages}x{p}"
    return _finish(nm, nodes, struts, cables, (), joints, gravity,
                   f"{stages}-stage class-1 tower of {p}-prisms (form-found), base ring fixed", piezo)


def prism_manipulator(stages: int, struts_per_stage: int = 3, radius: float = 0.25, stage_height: float = 0.5,
                      overlap: float = 0.15, prestress: float = 100.0, gravity=GRAVITY,
                      platform_thickness: float = 0.01, name: str | None = None, piezo=None) -> Tensegrity:
    """The chapter-8 joint pattern on the form-found tower (see module); stages >= 2. ``piezo``: the
    cables that get a piezo stack, as for :func:`prism_tower`.

    Args:
        stages: the number of prisms (>= 2).
        struts_per_stage: p, the struts of each prism (>= 3).
        radius: m, the rings' radius.
        stage_height: m, the height of one prism.
        overlap: m, how far consecutive prisms overlap (stage k's bottom ring sits at k (stage_height -
            overlap)).
        prestress: N, the largest strut compression of the self-stress (> 0).
        gravity: the gravity vector, m/s^2.
        platform_thickness: m, the two platforms' thickness.
        name: the structure's name, or None.
        piezo: the cables with a piezo stack (see :func:`piezo_cables`), or None.

    Returns:
        The structure.

    Raises:
        ModelError: fewer than 2 stages, a bad prestress, or a form that cannot be found.
    """
    if not isinstance(stages, (int, np.integer)) or stages < 2:
        raise ModelError(f"a manipulator needs >= 2 stages (got {stages!r}): the first and the last stage "
                         f"hang on different platforms")
    if not (np.isfinite(prestress) and prestress > 0):
        raise ModelError(f"manipulator prestress must be positive (got {prestress})")
    form = prism_tower_form(stages, struts_per_stage, radius, stage_height, overlap)
    last = stages - 1
    keep = lambda e: not (form.groups[e] == "top" and form.stage_of[e] == last)  # noqa: E731
    nodes, struts, cables = _build(form, prestress, keep)
    p = struts_per_stage
    base_nodes = [nd.name for nd in nodes[:p]]
    top_nodes = [nd.name for nd in nodes[-p:]]
    z_top = float(form.positions[-1, 2])
    width = 2.0 * radius  # across flats: the attachment ring lies near the plate's edge
    lower = Platform("base", "hexagon", width=width, thickness=platform_thickness, density=DENSITY,
                     position=(0.0, 0.0, -platform_thickness / 2), attachments=tuple(base_nodes))
    upper = Platform("top", "hexagon", width=width, thickness=platform_thickness, density=DENSITY,
                     position=(0.0, 0.0, z_top + platform_thickness / 2), attachments=tuple(top_nodes))
    joints = [Joint("base_weld", "weld", child="base"), Joint("top_free", "free", child="top")]
    position = {nd.name: nd.position for nd in nodes}
    strut_stage = [k for g, k in zip(form.groups, form.stage_of) if g == "strut"]   # struts in element order
    for s, k in zip(struts, strut_stage):
        if k == 0:
            parent, node = "base", s.nodes[0]
        elif k == last:
            parent, node = "top", s.nodes[1]
        else:
            joints.append(Joint(f"J{s.name}", "free", child=s.name))
            continue
        x = position[node]
        joints.append(Joint(f"U{s.name}", "universal", child=s.name, parent=parent, node=node,
                            frame_rpy=(0.0, 0.0, float(np.arctan2(x[1], x[0])))))
    nm = name or f"prism-manipulator-{stages}x{p}"
    return _finish(nm, nodes, struts, cables, (lower, upper), joints, gravity,
                   f"{stages}-stage class-1 manipulator of {p}-prisms (form-found): base welded, top free, "
                   f"end stages on universal joints", piezo)
