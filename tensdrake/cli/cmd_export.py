"""tensdrake export NAME [--out FILE]: a structure as a YAML file to copy and edit.

``template`` is the commented template shipped with the package (a 3-strut prism on ground ball joints);
any other name is a catalog structure (``manipulator``, ``tower-3``, ``planar:a=0.5``, ...) or a file,
written in the schema every command reads (``--schema``: the reference of every key, unit and default).
"""

from __future__ import annotations

import sys

from .common import CLIError, add_output, load_structure

TEMPLATE = "template"


def register(sub):
    p = sub.add_parser("export", help="a structure as YAML to copy and edit: 'template' (commented, a 3-strut prism), "
                                      "a catalog name or a file; --schema: every key, unit and default",
                       description="Print a structure as YAML (or write it with --out): 'template' is the commented "
                                   "template shipped with tensdrake; a catalog name (see `tensdrake list`) gives that "
                                   "structure in the file format every command reads")
    p.add_argument("structure", metavar="NAME", nargs="?", default=None,
                   help=f"'{TEMPLATE}', a catalog name (with parameters as name:key=value,...) or a YAML file")
    p.add_argument("--schema", action="store_true",
                   help="print the structure file's reference instead (Markdown: every key, type, unit, default)")
    add_output(p, "--out", directory=False, suffixes=(".yaml", ".yml", ".md"), metavar="FILE",
               help="write to FILE instead of printing")
    p.set_defaults(func=run)


def text_of(name: str) -> str:
    """The YAML text of ``name``: the template, or a structure with a header saying where it came from."""
    from ..io import dump_yaml
    from ..schema import template_text
    if name == TEMPLATE:
        return template_text()
    model = load_structure(name)
    head = (f"# {model.name}, exported by `tensdrake export {name}`"
            + (f": {model.description}" if model.description else "") + "\n"
            "# Every key, unit and default: `tensdrake export --schema` (docs/structure_schema.md).\n")
    return head + dump_yaml(model)


def run(args):
    from ..io import atomic_write
    from ..schema import markdown
    if args.schema and args.structure:
        raise CLIError("give a NAME or --schema, not both")
    if not args.schema and not args.structure:
        raise CLIError(f"give a NAME to export ('{TEMPLATE}', a catalog name or a file), or --schema")
    text = markdown() + "\n" if args.schema else text_of(args.structure)
    if args.out:
        with atomic_write(args.out) as f:
            f.write(text)
        print(f"tensdrake export: wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
