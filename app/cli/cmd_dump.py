"""sdfc dump: print the evaluated scene model, exactly what the compiler receives."""
from __future__ import annotations

HELP = "print the evaluated scene: camera, settings, materials, lights, objects and transforms"


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help=".sdf script or the paper's .json scene")
    p.add_argument("--exact", action="store_true", help="print floats exactly (repr) instead of 6 digits")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a render setting")
    from sdfc.cli.options import add_include_option

    add_include_option(p)


def run(args) -> int:
    from sdfc.cli.cmd_check import overrides
    from sdfc.language import load
    from sdfc.language.describe import describe_scene

    scene = load(args.scene, include_path=args.include_path, **overrides(args.set))
    print(describe_scene(scene, exact=args.exact), end="")
    return 0
