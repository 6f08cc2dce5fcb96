"""tensdrake info STRUCTURE / tensdrake list."""

from __future__ import annotations

from collections import Counter

from .. import catalog
from .common import add_command, emit, load_structure


def register(sub):
    add_command(sub, "info", "counts of nodes, struts, cables, platforms, joints and degrees of freedom", run_info)
    add_command(sub, "list", "names of the catalog structures", run_list, structure=False)


def run_info(args):
    m = load_structure(args.structure)
    data = {"structure": m.name, **m.counts(),
            "joints_by_kind": dict(Counter(j.kind for j in m.joints)),
            "actuation": dict(Counter(c.actuation for c in m.cables)),
            "gravity_m_s2": list(m.gravity), "description": m.description}
    emit(args, data, lambda d: "\n".join(
        [f"{d['structure']}: {d['description']}"] +
        [f"  {k:10s} {d[k]}" for k in ("nodes", "struts", "cables", "platforms", "joints", "dof")] +
        [f"  joint kinds {d['joints_by_kind']}", f"  actuation  {d['actuation']}"]))


def run_list(args):
    data = {"structures": catalog.names()}
    emit(args, data, lambda d: "\n".join(d["structures"]))
