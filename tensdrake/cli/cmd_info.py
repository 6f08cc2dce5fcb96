"""tensdrake info STRUCTURE / tensdrake list."""

from __future__ import annotations

from collections import Counter

from .. import catalog
from ..model import WORLD
from .common import add_command, emit, load_structure


def register(sub):
    add_command(sub, "info", "counts of nodes, struts, cables, platforms, joints and degrees of freedom", run_info)
    add_command(sub, "list", "the catalog: each structure's names, what it is, its parameters", run_list,
                structure=False)


def run_info(args):
    m = load_structure(args.structure)
    counts = m.counts()
    free = [j.child for j in m.joints if j.kind == "free"]
    welded = [j.child for j in m.joints if j.kind == "weld" and j.parent == WORLD]
    data = {"structure": m.name, **counts,
            # the mechanical joints that `joints` counts, by kind (loops: the loop-closing ball joints)
            "joints_by_kind": dict(Counter(j.kind for j in m.mechanical_joints if j not in m.loops)),
            "loop_joints": len(m.loops),
            "free_bodies": free, "welded_to_world": welded,
            "actuation": dict(Counter(c.actuation for c in m.cables)),
            "gravity_m_s2": list(m.gravity), "description": m.description}
    emit(args, data, _info_text)


def _kinds(counter: dict) -> str:
    return ", ".join(f"{n} {k}" for k, n in counter.items())


def _info_text(d) -> str:
    rows = [("nodes", d["nodes"], ""), ("struts", d["struts"], ""),
            ("cables", d["cables"], _kinds(d["actuation"])),
            ("platforms", d["platforms"], ""),
            ("joints", d["joints"], _kinds(d["joints_by_kind"])
             + (f" + {d['loop_joints']} loop-closing ball" if d["loop_joints"] else ""))]
    if d["welded_to_world"]:
        rows.append(("welded", len(d["welded_to_world"]), ", ".join(d["welded_to_world"]) + " (to the world)"))
    if d["free_bodies"]:
        rows.append(("free bodies", len(d["free_bodies"]), "6 coordinates each, held by cables only: "
                     + _short(d["free_bodies"])))
    dof = "" if d["dof"] == d["coordinates"] else \
        f"{d['coordinates']} coordinates less 3 per loop-closing joint"
    rows.append(("dof", d["dof"], dof))
    g = d["gravity_m_s2"]
    lines = [f"{d['structure']}: {d['description']}"]
    lines += [f"  {k:12s} {v:4d}   {detail}".rstrip() for k, v, detail in rows]
    lines.append(f"  {'gravity':12s} {'':4s}   {'off' if not any(g) else '[' + ', '.join(f'{x:g}' for x in g) + '] m/s^2'}")
    return "\n".join(lines)


def _short(names: list[str], keep: int = 6) -> str:
    return ", ".join(names[:keep]) + (f", ... ({len(names) - keep} more)" if len(names) > keep else "")


def run_list(args):
    data = {"structures": catalog.names(), "entries": catalog.entries()}
    emit(args, data, _list_text)


def _list_text(d) -> str:
    lines = ["Catalog structures: give a name as STRUCTURE to any command (or a YAML file path); "
             "parameters as NAME:key=value,..."]
    for e in d["entries"]:
        names = e["name"] if len(e["names"]) == 1 else f"{e['names'][0]} .. {e['names'][-1]}"
        lines.append(f"  {names}")
        lines.append(f"      {e['description']}")
        for p in e["parameters"]:
            v = p["default"]
            default = "" if v is None else f" = {str(v).lower() if isinstance(v, bool) else v}"
            lines.append(f"      {p['name']}{default}: {p['meaning']}")
        lines.append(f"      e.g. tensdrake info {e['example']}")
    return "\n".join(lines)
