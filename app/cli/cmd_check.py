"""sdfc check: parse and check scene files without compiling; the front end's linter."""
from __future__ import annotations

import sys

HELP = "check .sdf scripts (or paper .json scenes): print 'FILE: ok' and warnings, or the errors"


def add_arguments(p):
    p.add_argument("files", nargs="+", metavar="FILE", help=".sdf or .json scene files")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="check with a render setting overridden, as render would")
    from sdfc.cli.options import add_include_option

    add_include_option(p)


def overrides(items) -> dict:
    from sdfc.language.errors import SdfcError

    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise SdfcError(f"--set expects NAME=VALUE, got '{item}'")
        out[name.strip()] = value
    return out


def run(args) -> int:
    from sdfc.language import load
    from sdfc.language.errors import SdfcError

    changes = overrides(args.set)
    failed = 0
    for path in args.files:
        try:
            scene = load(path, include_path=args.include_path, **changes)
        except SdfcError as err:
            print(str(err), file=sys.stderr)
            failed += 1
            continue
        print(f"{path}: ok")
        for warning in scene.warnings:
            print(warning, file=sys.stderr)
    return 1 if failed else 0
