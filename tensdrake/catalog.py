"""The thesis structures, built from the reference files read off the thesis and its author's files.

``load(name_or_path)`` accepts a catalog name or a path to a user's YAML file; both give a validated
:class:`~tensdrake.model.Tensegrity`. Values that the thesis does not state are named *assumed* in
the builders' docstrings and in each model's ``description``.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Callable

import numpy as np

from .io import load_yaml
from .model import Cable, Joint, ModelError, Node, Piezo, Platform, Strut, Tensegrity


def _generators():
    # generators pulls form-finding and statics (scipy.optimize, numba: about a second), which listing or
    # loading a thesis structure, and `tensdrake --help`, do not need
    from . import generators  # noqa: PLC0415 - heavy: loaded when a generated family is asked for
    return generators


def _prestress():
    from . import prestress  # noqa: PLC0415 - heavy (statics, scipy.optimize): loaded for the prestressed manipulator
    return prestress


@lru_cache(maxsize=None)
def reference(name: str) -> dict:
    """One of the reference files: the data read off the thesis and its author's files, with provenance.

    Args:
        name: ``manipulator_type1``, ``s3_simplex`` or ``tower_type2``.

    Returns:
        The file's JSON content.
    """
    path = resources.files("tensdrake") / "data" / "reference" / f"{name}.json"
    return json.loads(path.read_text())


# --------------------------------------------------------------------------------------------------
# Appendix A: the planar example
# --------------------------------------------------------------------------------------------------

def planar(a: float = 1.0, cable_contraction: float | None = None, strut_stiffness: float = 1.0e4,
           cable_stiffness: float = 1.0e3, strut_specific_mass: float = 0.5,
           cable_specific_mass: float = 0.01, cable_damping: float = 1.0) -> Tensegrity:
    """Appendix A (Figure 67, Table 21): one strut (element 1, nodes 2-4) and two cables (2: 1-4, 3: 3-4).

    The strut is pinned at node 2 (revolute about z) and is rigid in the multibody model, an elastic
    bar in the FEM. The thesis leaves the strut unprestressed (eq. 9.7 has no strut geometric term); so
    does this.

    Args:
        a: the characteristic length, m.
        cable_contraction: the initial cable contraction Delta l_0^c in [0, sqrt(2) a), m, that
            prestresses both cables (default: 1 % of the cable length).
        strut_stiffness: the strut's specific stiffness k_s^b in the FEM, N.
        cable_stiffness: the cables' specific stiffness k_s^c, N.
        strut_specific_mass: the strut's mass per length, kg/m.
        cable_specific_mass: the cables' mass per length, kg/m (FEM only).
        cable_damping: the cables' specific damping b_s, N s.

    Returns:
        The structure (1 DOF).

    Raises:
        ModelError: a parameter out of its range.
    """
    if not a > 0:
        raise ModelError(f"planar: characteristic length a must be positive (got {a})")
    lc = math.sqrt(2.0) * a
    dl = 0.01 * lc if cable_contraction is None else float(cable_contraction)
    if not 0.0 <= dl < lc:
        raise ModelError(f"planar: cable contraction must lie in [0, sqrt(2) a) = [0, {lc:.6g}) (got {dl})")
    nodes = (Node("1", (-a, 0.0, 0.0)), Node("2", (0.0, 0.0, 0.0)), Node("3", (a, 0.0, 0.0)),
             Node("4", (0.0, a, 0.0)))
    struts = (Strut("e1", ("2", "4"), diameter=0.01 * a, mass=strut_specific_mass * a,
                    axial_stiffness=strut_stiffness),)
    cables = tuple(Cable(f"e{k}", (n, "4"), specific_stiffness=cable_stiffness, specific_damping=cable_damping,
                         rest_length=lc - dl, specific_mass=cable_specific_mass, group="cable")
                   for k, n in ((2, "1"), (3, "3")))
    joints = (Joint("pin2", "revolute", child="e1", parent="world", node="2", axes=((0.0, 0.0, 1.0),)),)
    return Tensegrity("planar", nodes, struts, cables, joints=joints, gravity=(0.0, 0.0, 0.0), planar=True,
                      description=f"Appendix A planar tensegrity, a = {a} m, cable contraction {dl:.6g} m")


# --------------------------------------------------------------------------------------------------
# Chapter 6: the S3 simplex
# --------------------------------------------------------------------------------------------------

S3_STRUT_DIAMETER = 0.01      # assumed (not stated for ch. 6); same as the ch. 8 struts
S3_DENSITY = 2700.0           # assumed, as ch. 8
S3_CABLE_DAMPING = 10.0       # assumed, N s (as the ch. 7 tower)


def s3_simplex(strut_force: float = 100.0) -> Tensegrity:
    """Chapter 6 S3 simplex in the thesis base frame (X along node 11 -> 21, z = 0 the base plane).

    Constraints (ch. 6): node 11 spherical at a fixed point, node 21 on the X line, node 31 in the
    base plane. Cable specific stiffness is the value derived from the author's rest-length table;
    rest lengths are that table's row for the given strut compression.

    Args:
        strut_force: the struts' compression of the prestress, N: 1, 10, 100 or 1000 (the rows of the
            author's table).

    Returns:
        The structure (12 coordinates).
    """
    ref = reference("s3_simplex")
    table = ref["rest_lengths_vs_strut_force"]
    forces = table["strut_force_N"]
    if strut_force not in forces:
        raise ModelError(f"s3-simplex: strut_force must be one of {forces} N (the author's table), got {strut_force}")
    row = forces.index(strut_force)
    pos = ref["geometry_derived"]["nodes_thesis_base_frame_X_along_11_to_21"]
    nodes = tuple(Node(k, tuple(float(v) for v in pos[k])) for k in ("11", "12", "21", "22", "31", "32"))
    length = ref["geometry_derived"]["strut_length_m"]
    struts = tuple(Strut(f"S{i + 1}", tuple(s), diameter=S3_STRUT_DIAMETER, density=S3_DENSITY, length=length)
                   for i, s in enumerate(ref["struts"]))
    ks = ref["cable_specific_stiffness_N_derived"]
    cables = tuple(Cable(f"C{c['cable']}", tuple(c["nodes"]), specific_stiffness=ks,
                         specific_damping=S3_CABLE_DAMPING, rest_length=table[f"L{c['cable']:02d}"][row],
                         actuation="spool", group=c["cls"].split(" (")[0])
                   for c in ref["cables"])
    joints = (Joint("J1", "ball", child="S1", node="11"),
              Joint("J2", "ball_on_line", child="S2", node="21", axes=((1.0, 0.0, 0.0),)),
              Joint("J3", "ball_on_plane", child="S3", node="31", axes=((0.0, 0.0, 1.0),)))
    return Tensegrity("s3-simplex", nodes, struts, cables, joints=joints, gravity=(0.0, 0.0, 0.0),
                      description=f"Chapter 6 S3 simplex, prestress for {strut_force} N strut compression; "
                                  f"strut diameter, density and cable damping assumed")


# --------------------------------------------------------------------------------------------------
# Chapter 7: the 2-stage type-2 tower
# --------------------------------------------------------------------------------------------------

def tower(top_plate: bool = False) -> Tensegrity:
    """Chapter 7 tower (Figure 43): 9 nodes, 6 struts B1..B6, 15 cables C1..C15 with the thesis labels.

    Nodes 1-3 are fixed (spherical joints); struts meet pairwise in spherical joints at nodes 4-6.
    Cable rest lengths are 0.9 x the initial lengths (``contr_ratio`` 0.1). Gravity off, as the
    author's run. Struts are elastic bars (EA) in the FEM, rigid bodies in the multibody model.

    Args:
        top_plate: add the triangular top plate of the author's Simscape run (circumradius 0.1 m, 5 mm,
            2700 kg/m^3) on spherical joints at nodes 7, 8, 9. It hangs on B4's end (node 9) and closes
            two loops at nodes 7 and 8 (``loops``): the FEM and the numpy statics take the plate-less
            tower.

    Returns:
        The structure (18 DOF; 15 with the plate).
    """
    ref = reference("tower_type2")
    par = ref["parameters"]
    coords = ref["node_coords_initial"]
    nodes = tuple(Node(str(i + 1), tuple(float(v) for v in x)) for i, x in enumerate(coords))
    labels = ref["element_labels"]
    inc = ref["incidence_1based"]
    ea = par["strut_E_Pa"] * par["strut_area_m2"]
    struts, cables = [], []
    group_of = {k: g for g, ks in ref["cable_groups"].items() for k in ks}
    for lab, (i, j), length in zip(labels, inc, ref["element_lengths_initial"]):
        name = lab.split("(")[0]
        if name.startswith("B"):
            struts.append(Strut(name, (str(i), str(j)), diameter=par["strut_diameter_m"],
                                density=par["strut_density"], axial_stiffness=ea))
        else:
            k = int(name[1:])
            cables.append(Cable(name, (str(i), str(j)), specific_stiffness=par["cable_specific_stiffness_N"],
                                specific_damping=par["cable_specific_damping"],
                                rest_length=(1.0 - par["contr_ratio"]) * length,
                                specific_mass=par["cable_specific_mass_kg_per_m"], group=group_of[k]))
    # Lower struts hang on the fixed nodes; each upper strut on the lower strut that shares its node.
    joints = []
    end_of = {}
    for s in struts:
        if set(s.nodes) & {"1", "2", "3"}:
            base = next(n for n in s.nodes if n in ("1", "2", "3"))
            joints.append(Joint(f"J{s.name}", "ball", child=s.name, node=base))
            end_of[next(n for n in s.nodes if n != base)] = s.name
    for s in struts:
        if not set(s.nodes) & {"1", "2", "3"}:
            shared = next(n for n in s.nodes if n in end_of)
            joints.append(Joint(f"J{s.name}", "ball", child=s.name, parent=end_of[shared], node=shared))
    platforms, loops = (), ()
    description = "Chapter 7 2-stage type-2 tower, initial geometry; rest lengths 0.9 x length"
    if top_plate:
        top = ("7", "8", "9")
        centre = np.mean([coords[int(n) - 1] for n in top], axis=0)
        platforms = (Platform("plate", "triangle", width=2.0 * par["r_top"], thickness=par["t_top"],
                              density=par["strut_density"], position=tuple(float(v) for v in centre),
                              attachments=top),)
        carrier = {n: s.name for s in struts for n in s.nodes if n in top}
        joints.append(Joint("Jplate", "ball", child="plate", parent=carrier["9"], node="9"))
        loops = tuple(Joint(f"Lplate{n}", "ball", child="plate", parent=carrier[n], node=n) for n in ("7", "8"))
        description += "; top plate on spherical joints at nodes 7-9 (two closed loops)"
    return Tensegrity("tower-plate" if top_plate else "tower", nodes, tuple(struts), tuple(cables),
                      platforms=platforms, joints=tuple(joints), loops=loops,
                      gravity=tuple(float(g) for g in par["simscape_sim"]["gravity"]), description=description)


# --------------------------------------------------------------------------------------------------
# Chapter 8: the 2-stage type-1 manipulator
# --------------------------------------------------------------------------------------------------

THESIS_STRUCTURE = "manipulator"   # the structure of chapter 8's tables: their figures are printed beside its own
PIEZO_STROKE_HALF_RANGE = 60e-6  # assumed: 120 um nominal stroke, biased at mid-range (+-60 um)


def manipulator() -> Tensegrity:
    """Chapter 8 manipulator at its home pose: 6 struts, 2 hexagonal platforms, 6 universal joints,
    18 cables numbered as the reference file (7-12 piezo, the others spool).

    The lower platform is welded to the world; the upper one is free (6 DOF). Struts 1-3 hang on the
    lower platform by their G end, struts 4-6 on the upper platform by their H end; joint frames are
    Rz(Fi_k) in the platform frame, angles +-30 deg at home. Rest lengths are left unset: they are
    commanded, or found by inverse statics (``tensdrake.statics.rest_lengths_for_pose``).

    Returns:
        The structure (18 DOF).
    """
    ref = reference("manipulator_type1")
    md = ref["model_data"]
    home = ref["home_nodes_world_m"]
    names = [f"{c}{k}" for k in range(1, 7) for c in "GH"]
    nodes = tuple(Node(n, tuple(float(v) for v in home[n])) for n in names)
    struts = tuple(Strut(f"S{k}", (f"G{k}", f"H{k}"), diameter=md["d_r"], density=md["Ro_r"], length=md["l_r"])
                   for k in range(1, 7))
    lower = Platform("lower", "hexagon", width=md["W_lb"], thickness=md["t_lb"], density=md["Ro_lb"],
                     position=(0.0, 0.0, 0.0), attachments=("G1", "G2", "G3"))
    z_up = float(np.mean([home[f"H{k}"][2] for k in (4, 5, 6)])) + md["h_ub"]
    upper = Platform("upper", "hexagon", width=md["W_ub"], thickness=md["t_ub"], density=md["Ro_ub"],
                     position=(0.0, 0.0, z_up), attachments=("H4", "H5", "H6"))
    fi = [f * math.pi for f in md["Fi_b_z_over_pi"]]
    joints = [Joint("base", "weld", child="lower"), Joint("top", "free", child="upper")]
    for k in range(1, 7):
        parent, node = ("lower", f"G{k}") if k <= 3 else ("upper", f"H{k}")
        joints.append(Joint(f"U{k}", "universal", child=f"S{k}", parent=parent, node=node,
                            frame_rpy=(0.0, 0.0, fi[k - 1])))
    piezo = Piezo(stiffness=md["ka_N_per_m"], rest_length=md["la00_m"],
                  stroke_min=-PIEZO_STROKE_HALF_RANGE, stroke_max=PIEZO_STROKE_HALF_RANGE)
    cables = []
    for c in ref["cables"]:
        k = c["cable"]
        ends = (c["end_K"].split("(")[0], c["end_L"].split("(")[0])
        is_piezo = 7 <= k <= 12
        cables.append(Cable(f"C{k}", ends, specific_stiffness=md["ksc_N"], specific_damping=md["bsc_Ns"],
                            actuation="piezo" if is_piezo else "spool", piezo=piezo if is_piezo else None,
                            group="mid (IFF)" if is_piezo else "CTC"))
    return Tensegrity("manipulator", nodes, struts, tuple(cables), platforms=(lower, upper), joints=tuple(joints),
                      gravity=tuple(float(g) for g in md["g"]),
                      description="Chapter 8 2-stage type-1 manipulator at home; piezo stroke range assumed +-60 um")


# --------------------------------------------------------------------------------------------------
# Chapter 8, prestressable: the design study of tensdrake.prestress
# --------------------------------------------------------------------------------------------------

# Found by benchmarks/prestress_joint_design.py (docs/guide/prestressed.md): the stage pose
# (StagePose vector: base struts' universal-joint angles x, y; top struts' x, y (rad); top yaw (rad);
# top frame height (m)) and the added spool cables, for every tension >= 100 N along the ch. 8 motion in
# joint space (tensdrake.diagrams.trajectory_loads, "joints"): the tension-only CTC tracks to ~0.05 mm, which moves
# a stiff cable's tension by tens of N, so a 10 N floor leaves cables slack (docs/guide/prestressed.md).
PRESTRESSED_POSE = (0.8722851808454923, 0.2819247208317519, -0.8483405597344399,
                    0.0012580265795790078, -0.0081920505027369, 0.4771648324729105)
PRESTRESSED_CABLES: tuple[tuple[str, str], ...] = (("G1", "G5"), ("H3", "G4"), ("G4", "H5"), ("H4", "G6"),
                                                   ("G5", "H6"))
# The earlier design (benchmarks/prestress_design.py) for the thesis's cable-length command from its own
# home ("lengths"): that command passes a fold of the length map there (t = 0.566 s), and the joint-space
# motion from this pose needs pushing cables near the peak whatever is added. Kept for the record and the
# tests of that finding.
LENGTH_COMMAND_POSE = (0.7976126368617436, 0.15933742868359907, -0.8523383353924132, 0.03442966555182937,
                       -1.5501599618035988, 0.40769826389097796)
LENGTH_COMMAND_CABLES: tuple[tuple[str, str], ...] = (("G2", "H4"), ("H2", "G6"), ("H2", "H6"), ("G4", "H5"),
                                                      ("G5", "H6"))
PRESTRESSED_T_MIN = 100.0  # N: the design floor; the home prestress keeps every cable at least this taut


def manipulator_prestressed(t_min: float = PRESTRESSED_T_MIN) -> Tensegrity:
    """The chapter-8 manipulator made prestressable: the same bodies and joints at another home pose
    (:data:`PRESTRESSED_POSE`), the 18 thesis cables plus spool cables A1.. (:data:`PRESTRESSED_CABLES`,
    the spool cables' k_s and b_s), and every cable's prestress the least that holds home against gravity
    with every tension >= ``t_min`` (100 N, the design's floor; the rest lengths follow). Its ch. 8 motion
    is the thesis's motion in joint space from this home (``tensdrake.diagrams.trajectory_loads``,
    ``"joints"``). Another ``t_min`` is another prestress level of the same cables (e.g.
    ``manipulator-prestressed:t_min=200``).

    Args:
        t_min: The home prestress floor, N: every cable's tension at home is the least >= it.

    Returns:
        The structure, its rest lengths set to its home prestress.
    """
    ps = _prestress()
    base = manipulator()
    pose = ps.StagePose.from_vector(PRESTRESSED_POSE)
    moved = ps.model_at_pose(base, pose.q(base), name="manipulator-prestressed")
    return ps.prestressed_model(
        moved, PRESTRESSED_CABLES, t_min,
        description=f"Chapter 8 manipulator made prestressable: home pose moved "
                    f"{ps.node_displacement(base, pose.q(base)) * 1e3:.0f} mm RMS (same bodies and joints), "
                    f"{len(PRESTRESSED_CABLES)} added spool cables, home prestress >= {t_min:g} N; "
                    f"piezo stroke range assumed +-60 um")


# --------------------------------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------------------------------

BUILDERS: dict[str, Callable[[], Tensegrity]] = {
    "planar": planar,
    "s3-simplex": s3_simplex,
    "tower": tower,
    "tower-plate": lambda: tower(top_plate=True),
    "manipulator": manipulator,
    "manipulator-prestressed": manipulator_prestressed,
}

# What `tensdrake list` says about each entry and its parameters (the builders' docstrings say more).
SUMMARIES = {
    "planar": "Appendix A planar example: one strut pinned at a node, two prestressed cables (1 DOF)",
    "s3-simplex": "Chapter 6 S3 simplex: 3 struts, 12 cables, base nodes on a point, a line and a plane "
                  "(12 coordinates)",
    "tower": "Chapter 7 2-stage type-2 tower: 6 struts on ball joints, 15 cables, nodes 1-3 fixed (18 DOF)",
    "tower-plate": "the chapter 7 tower with the author's top plate on nodes 7-9: two closed loops (15 DOF)",
    "manipulator": "Chapter 8 2-stage type-1 manipulator at home: 6 struts on universal joints, 2 hexagonal "
                   "platforms (lower welded, upper free), 18 cables, 6 of them with piezo stacks (18 DOF)",
    "manipulator-prestressed": "the chapter 8 manipulator at another home pose with added spool cables: "
                               "prestressable, every cable >= 100 N along the ch. 8 motion (tensdrake prestress)",
}
PARAMETERS = {
    "planar": {"a": "characteristic length, m (> 0)",
               "cable_contraction": "initial contraction of both cables, m, in [0, sqrt(2) a) (default: 1 % of "
                                    "the cable length)",
               "strut_stiffness": "strut axial stiffness in the FEM, N",
               "cable_stiffness": "cable specific stiffness k_s, N",
               "strut_specific_mass": "strut mass per length, kg/m", "cable_specific_mass": "kg/m (FEM only)",
               "cable_damping": "cable specific damping b_s, N s"},
    "s3-simplex": {"strut_force": "strut compression of the prestress, N: 1, 10, 100 or 1000 (the author's "
                                  "rest-length table)"},
    "tower": {"top_plate": "true adds the author's top plate (the same as tower-plate)"},
    "manipulator-prestressed": {"t_min": "the home prestress floor, N: every cable at least this taut (100, the "
                                         "design's; a higher floor is a higher prestress level)"},
}
EXAMPLES = {"planar": "planar:a=0.5,cable_contraction=0.01", "s3-simplex": "s3-simplex:strut_force=1000",
            "tower": "tower"}

# Generated families for scaling studies: "<family>-<n>" (n stages), see tensdrake.generators.
FAMILY_PATTERN = re.compile(r"^(?P<family>tower|manipulator)-(?P<n>\d+)(:(?P<params>.*))?$")
# what a family takes after the colon: tower-2:struts=4,piezo=vertical
FAMILY_PARAMETERS = {
    "struts": ("struts_per_stage", int, "struts per stage, an integer >= 3 (default 3: 3-prisms)"),
    "piezo": ("piezo", str, "cables with a piezo stack: a group (vertical, top, bottom, saddle, diagonal; "
                            "'vertical 1' for one stage), cable names or numbers/ranges, joined by '+' (default none)"),
    "prestress": ("prestress", float, "the self-stress's largest strut compression, N (default 100)"),
    "radius": ("radius", float, "ring radius, m (default 0.25)"),
    "stage_height": ("stage_height", float, "m (default 0.5)"),
}


def _family_parameters(family: str, text: str) -> dict:
    out = {}
    for item in filter(None, (t.strip() for t in (text or "").split(","))):
        k, eq, v = (x.strip() for x in item.partition("="))
        if not eq or k not in FAMILY_PARAMETERS:
            raise ModelError(f"{family}-N: parameter {item!r} not understood; it takes {', '.join(FAMILY_PARAMETERS)} "
                             f"(as {family}-2:struts=4,piezo=vertical; see tensdrake list)")
        key, kind, _ = FAMILY_PARAMETERS[k]
        try:
            out[key] = kind(v) if kind is not str else v
        except ValueError:
            raise ModelError(f"{family}-N: parameter {k} must be {'an integer' if kind is int else 'a number'}, "
                             f"got {v!r}") from None
    return out


def _builder_parameters(name: str) -> dict[str, inspect.Parameter]:
    return dict(inspect.signature(BUILDERS[name]).parameters)


def _parameters(name: str, text: str) -> dict[str, float | bool]:
    """Parse ``key=value,...`` for a builder, naming unknown keys and values of the wrong kind."""
    allowed = _builder_parameters(name)
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        k, eq, v = (x.strip() for x in item.partition("="))
        if not eq or k not in allowed:
            raise ModelError(f"{name}: parameter {item!r} not understood; {name} takes "
                             f"{', '.join(allowed) or 'no parameters'} (as {name}:key=value,...; see tensdrake list)")
        if isinstance(allowed[k].default, bool):
            if v.lower() not in ("true", "false", "1", "0"):
                raise ModelError(f"{name}: parameter {k} is true or false, got {v!r}")
            out[k] = v.lower() in ("true", "1")
            continue
        try:
            out[k] = float(v)
        except ValueError:
            raise ModelError(f"{name}: parameter {k} must be a number, got {v!r}") from None
    return out


def entries() -> list[dict]:
    """What the catalog holds, as ``tensdrake list`` prints it.

    Returns:
        One dict per entry: ``name``, ``names`` (every one works as STRUCTURE), ``description``,
        ``parameters`` (each ``name``, ``default``, ``meaning``), ``example``; a generated family also
        ``stages``.
    """
    out = []
    for name in BUILDERS:
        params = [{"name": k, "default": p.default, "meaning": PARAMETERS.get(name, {}).get(k, "")}
                  for k, p in _builder_parameters(name).items()]
        out.append({"name": name, "names": [name], "description": SUMMARIES[name], "parameters": params,
                    "example": EXAMPLES.get(name, name)})
    for fam, (lo, hi) in _generators().FAMILY_STAGES.items():
        out.append({"name": f"{fam}-N", "names": [f"{fam}-{n}" for n in range(lo, hi + 1)], "stages": [lo, hi],
                    "description": _generators().FAMILY_SUMMARIES[fam],
                    "parameters": [{"name": k, "default": None, "meaning": meaning}
                                   for k, (_, _, meaning) in FAMILY_PARAMETERS.items()],
                    "example": f"{fam}-{lo + 1}:struts=4,piezo=vertical"})
    return out


def names() -> list[str]:
    """Every name that works as a structure (parameters aside).

    Returns:
        The names, catalog entries first, then each generated family's.
    """
    return [n for e in entries() for n in e["names"]]


def _names_in_short() -> str:
    return ", ".join([*BUILDERS, *(f"{f}-{lo}..{hi}" for f, (lo, hi) in _generators().FAMILY_STAGES.items())])


def load(name_or_path: str | os.PathLike) -> Tensegrity:
    """A structure by catalog name or from a YAML file.

    Args:
        name_or_path: a catalog name (``tensdrake list``), with parameters as ``name:key=value,...``
            (e.g. ``planar:a=0.5,cable_contraction=0.01``, ``s3-simplex:strut_force=1000``), a
            generated family's ``tower-N`` / ``manipulator-N`` (N stages), or the path of a tensegrity
            YAML file.

    Returns:
        The validated structure.

    Raises:
        ModelError: an unknown name or parameter, a value of the wrong kind, a file that does not
            exist or breaks the schema.
    """
    key = str(name_or_path)
    if key in BUILDERS:
        return BUILDERS[key]()
    name, sep, params = key.partition(":")
    if sep and name in BUILDERS and not key.lower().endswith((".yaml", ".yml")):
        return BUILDERS[name](**_parameters(name, params))
    m = FAMILY_PATTERN.match(key)
    if m:
        return _generators().family(m["family"], int(m["n"]), **_family_parameters(m["family"], m["params"]))
    p = Path(key)
    if p.suffix.lower() in (".yaml", ".yml") or p.exists():
        if not p.exists():
            raise ModelError(f"{p}: no such file")
        return load_yaml(p)
    raise ModelError(f"unknown structure {key!r}: use one of {_names_in_short()} (see tensdrake list) "
                     f"or a YAML file path")
