"""The structure file's reference, generated from the model's dataclasses: every key, its type, unit and
default, and what it means.

Keys, types and defaults are read off :mod:`tensdrake.model` (a field added there appears here, and
``tests/test_schema.py`` fails until it is described in :data:`MEANINGS`); units come from
:data:`tensdrake.model.UNITS`. ``docs/structure_schema.md`` is this module's output:

    python -m tensdrake.schema            # print the Markdown
    python -m tensdrake.schema --update   # rewrite docs/structure_schema.md
"""

from __future__ import annotations

import sys
from dataclasses import MISSING, fields
from importlib import resources
from pathlib import Path

from . import model as m

# What each key means, per element. The first line of an element's section comes from ELEMENTS.
MEANINGS: dict[str, dict[str, str]] = {
    "Tensegrity": {
        "name": "the structure's name (reports, plots, the station's diagram)",
        "nodes": "the points the elements join, a list of node mappings",
        "struts": "rigid bars between two nodes (compression members)",
        "cables": "tension members between two nodes, numbered 1, 2, ... in the order given",
        "platforms": "rigid plates carrying nodes (attachments)",
        "joints": "how every strut and platform hangs on its parent: a tree rooted at the world",
        "loops": "ball joints that close a loop between two bodies (a plate on several strut ends)",
        "gravity": "gravity's acceleration, world frame",
        "planar": "true: a structure in the plane z = 0 (revolute and weld joints only)",
        "description": "free text, shown by `tensdrake info`",
    },
    "Node": {
        "name": "unique among the nodes; cables, struts, joints and attachments refer to it",
        "position": "world coordinates at the model configuration [x, y, z]",
    },
    "Strut": {
        "name": "unique among all elements",
        "nodes": "its two end nodes; the body axis points from the first to the second",
        "diameter": "of the solid cylinder that gives its inertia",
        "density": "mass = density x volume (give this or mass)",
        "mass": "the strut's mass (instead of density)",
        "length": "when given, must agree with the node distance to 1e-6 (a check of the coordinates)",
        "axial_stiffness": "EA, used only by the FEM (an elastic bar there); empty = rigid",
    },
    "Cable": {
        "name": "unique among all elements",
        "nodes": "its two end nodes (both fixed to the ground: a ground cable, which acts on no body)",
        "specific_stiffness": "k_s = EA: a cable of rest length L0 has stiffness k_s / L0",
        "specific_damping": "b_s: damping b_s / L0",
        "rest_length": "L0 of the whole cable (piezo stack included); or give prestress",
        "prestress": "the tension at the model configuration; the rest length follows (eq. 9.30)",
        "actuation": "passive, spool (rest length commanded by computed-torque control) or piezo (a spool "
                     "plus a piezo stack in series: the vibration loops' actuator and sensor)",
        "piezo": "the stack of a piezo cable (a mapping, see Piezo)",
        "specific_mass": "mass per length, used only by the FEM",
        "group": "a free label (reports, placement)",
    },
    "Piezo": {
        "stiffness": "k_a, the stack's axial stiffness",
        "rest_length": "l_a00, its length with the electrodes short-circuited (part of the cable's rest length)",
        "stroke_min": "lower stroke limit (a positive stroke lengthens the stack and slackens the cable)",
        "stroke_max": "upper stroke limit",
    },
    "Platform": {
        "name": "unique among all elements",
        "shape": "hexagon, triangle or disk (its inertia)",
        "width": "hexagon: across flats; triangle, disk: twice the circumradius",
        "thickness": "plate thickness",
        "density": "mass = density x plate volume",
        "position": "the plate centre, world frame, at the model configuration",
        "rpy": "the plate's orientation (roll, pitch, yaw; R = Rz Ry Rx)",
        "attachments": "nodes fixed to the plate (strut joints, cable anchors)",
    },
    "Joint": {
        "name": "unique among the joints",
        "kind": "weld (0 coordinates), ball (3: roll, pitch, yaw), universal (2), revolute (1), "
                "ball_on_line (1 + 3), ball_on_plane (2 + 3) or free (6)",
        "child": "the strut or platform that hangs on this joint",
        "parent": "the body it hangs on, or world",
        "node": "the joint point, an end of a strut child (may be left out for free and weld)",
        "frame_rpy": "the joint frame's orientation in the parent's frame (universal: its first axis is x)",
        "axes": "revolute, ball_on_line: the axis; ball_on_plane: the plane's normal (one vector)",
        "damping": "viscous damping on the joint's coordinates (N m s/rad, or N s/m for slides)",
    },
}

ELEMENTS = [
    ("Tensegrity", "The file", "A structure file is one mapping with these top-level keys."),
    ("Node", "nodes", "One mapping per node."),
    ("Strut", "struts", "One mapping per strut: a rigid body (a solid cylinder) in the multibody model."),
    ("Cable", "cables", "One mapping per cable: massless, tension-only in the multibody model (bilateral "
                        "only where a scenario says so), with the force law of appendix B."),
    ("Piezo", "cables: piezo", "The piezo stack of a cable with `actuation: piezo`."),
    ("Platform", "platforms", "One mapping per rigid plate."),
    ("Joint", "joints (and loops)", "One mapping per joint; a loop joint is a ball joint between two bodies "
                                   "(kind ball, child and parent bodies, node on both)."),
]

UNIT_OVERRIDES = {("Joint", "damping"): "N m s/rad", ("Piezo", "rest_length"): "m"}


def _classes() -> dict[str, type]:
    return {"Tensegrity": m.Tensegrity, "Node": m.Node, "Strut": m.Strut, "Cable": m.Cable, "Piezo": m.Piezo,
            "Platform": m.Platform, "Joint": m.Joint}


def _type(annotation: str) -> str:
    a = str(annotation).replace(" ", "")
    optional = "|None" in a
    a = a.replace("|None", "")
    text = {"str": "text", "float": "number", "bool": "true/false", "Vector3": "[x, y, z]",
            "tuple[str,str]": "[node, node]", "tuple[str,...]": "list of node names",
            "tuple[Vector3,...]": "list of [x, y, z]", "Piezo": "mapping (Piezo)",
            "tuple[Node,...]": "list (Node)", "tuple[Strut,...]": "list (Strut)", "tuple[Cable,...]": "list (Cable)",
            "tuple[Platform,...]": "list (Platform)", "tuple[Joint,...]": "list (Joint)"}.get(a, a)
    return text + (" or empty" if optional else "")


def _default(f) -> str:
    if f.default is MISSING and f.default_factory is MISSING:
        return "required"
    v = f.default if f.default is not MISSING else f.default_factory()
    if v is None:
        return "empty"
    if v == ():
        return "[]"
    if isinstance(v, str):
        return f"`{v}`" if v else "`\"\"`"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return "[" + ", ".join(format(x, "g") for x in v) + "]"
    return format(v, "g")


def fields_of(name: str) -> list[dict]:
    """Every key of element ``name`` (a class of :mod:`tensdrake.model`): key, type, unit, default, meaning.

    Args:
        name: the class's name (``Cable``, ``Strut``, ...).

    Returns:
        One dict per field: ``key``, ``type``, ``unit``, ``default``, ``meaning``.
    """
    cls = _classes()[name]
    out = []
    for f in fields(cls):
        unit = UNIT_OVERRIDES.get((name, f.name), m.UNITS.get(f.name, ""))
        out.append({"key": f.name, "type": _type(f.type), "unit": unit, "default": _default(f),
                    "meaning": MEANINGS[name].get(f.name, "")})
    return out


def markdown() -> str:
    """The structure file's reference (Markdown).

    Returns:
        The page's text.
    """
    lines = ["# The structure file", "",
             "<!-- generated by python -m tensdrake.schema --update from tensdrake/model.py: do not edit -->", "",
             "A tensegrity structure is a YAML file that every command takes as its STRUCTURE (`tensdrake info "
             "FILE`, `statics`, `modes`, `simulate`, ...). Units are SI; a key marked *required* must be given, "
             "the others take the default shown. The file is checked when it is loaded: an unknown key, a "
             "missing one or a value of the wrong kind is one message naming the element and the rule.", "",
             "Start from the commented template (`tensdrake export template > my.yaml`, a 3-strut prism on "
             "ground ball joints) or from a catalog structure (`tensdrake export manipulator > my.yaml`).", ""]
    for name, title, intro in ELEMENTS:
        lines += [f"## {title}", "", intro, "", "| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
        for r in fields_of(name):
            lines.append(f"| `{r['key']}` | {r['type']} | {r['unit'] or '-'} | {r['default']} | {r['meaning']} |")
        lines.append("")
    return "\n".join(lines)


def template_text() -> str:
    """The commented structure template shipped with the package (a 3-strut prism on ground ball joints).

    Returns:
        The template's YAML text.
    """
    return (resources.files("tensdrake") / "data" / "templates" / "structure.yaml").read_text()


DOC = Path(__file__).resolve().parents[1] / "docs" / "structure_schema.md"


def main(argv: list[str] | None = None) -> int:
    """Print the structure file's reference, or with ``--update`` rewrite ``docs/structure_schema.md``.

    Args:
        argv: the command-line arguments (None: ``sys.argv[1:]``).

    Returns:
        The exit status, 0.
    """
    argv = sys.argv[1:] if argv is None else argv
    text = markdown() + "\n"
    if "--update" in argv:
        DOC.parent.mkdir(parents=True, exist_ok=True)
        DOC.write_text(text)
        print(f"{DOC}: updated")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
