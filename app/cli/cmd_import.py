"""sdfc import: convert the paper's JSON scene format into an idiomatic .sdf script.

The script is parsed back and compared with the loaded scene before anything is
written, so a conversion that would change the scene is an error, not a silent
difference. The output is written atomically and never over the input.
"""
from __future__ import annotations

import os
import sys

HELP = "convert a paper .json scene into an .sdf script (-o FILE, default: standard output)"


def add_arguments(p):
    p.add_argument("input", metavar="SCENE.json", help="the paper's JSON scene")
    p.add_argument("-o", "--output", metavar="OUT.sdf", help="where to write the script (default: stdout)")
    p.add_argument("--force", action="store_true", help="replace a read-only output file")


def run(args) -> int:
    from sdfc.language import load, parse_string, scene_difference, to_sdf
    from sdfc.language.errors import SdfcError

    if args.output and os.path.exists(args.output) and os.path.samefile(args.output, args.input):
        raise SdfcError(f"refusing to overwrite the input '{args.input}'; choose another -o")
    if args.output:
        from sdfc.language import files

        files.check_target(args.output, args.force)  # before any work
    scene = load(args.input)
    text = to_sdf(scene, comment=f"Converted from {os.path.basename(args.input)} by sdfc import.")
    back = parse_string(text, args.output or "<import>")
    diff = scene_difference(scene, back)
    if diff:
        raise SdfcError(f"internal error: the converted script evaluates to a different scene ({diff})")
    if args.output:
        from sdfc.language import files

        files.write_text(args.output, text, force=args.force)
    else:
        sys.stdout.write(text)
    return 0
