"""sdfc ir: the LLVM IR of a scene's kernels, as generated (raw) or as optimized (opt).

One function per kernel (sdfc_march, sdfc_shadow, sdfc_normal); in the ray and scalar
layouts sdfc_march and sdfc_shadow are calls of one body, ``sdfc_march.any``, with
their kind (``--kernel`` prints the call, then the body). The value that ends
each object's distance is named by the object's label, e.g. ``%"sphere3@scene.sdf:12"``,
and the normal kernel's switch has one block per object, ``obj.<label>``. With object
tables (``--tables``, on for big scenes) those objects are rows of constant tables,
walked by internal functions the kernels call (``--kernel`` prints them with their
kernel), and a comment block at the top names the object of every row. The plan is
the one ``sdfc render`` would compile with the same options.
"""
from __future__ import annotations

import sys

from sdfc.cli.options import add_scene_options, load_scene, plan_overrides

HELP = "print the LLVM IR of a scene's kernels"

KERNELS = ("march", "shadow", "normal")


def add_kernel_options(p) -> None:
    add_scene_options(p)
    p.add_argument("--kernel", choices=KERNELS, help="print only this kernel (default: all)")
    p.add_argument("--timings", action="store_true", help="print the time of every stage (to stderr)")


def add_arguments(p):
    add_kernel_options(p)
    p.add_argument("--stage", choices=("raw", "opt"), default="opt",
                   help="raw: as code generation emits it; opt: after the optimizer (default)")


def prepare(args, *, with_source_map: bool = False):
    """Load, plan and build the IR; returns (IrBuild, target machine, pipeline.Timings)."""
    from sdfc.compiler import jit, pipeline

    timings = pipeline.Timings()
    with timings.stage("parse"):
        scene = load_scene(args)
    for w in scene.warnings:
        print(w, file=sys.stderr)
    with timings.stage("plan"):
        plan = pipeline.resolve_plan(
            pipeline.plan_for(scene, specialize=not args.no_specialize, **plan_overrides(args)), runnable=False)
    tm = jit.target_machine(plan.target)
    irb = pipeline.build_ir(scene, plan, tm=tm, with_source_map=with_source_map)
    timings["ir"] = irb.seconds
    return irb, tm, timings


def check_kernel(args, plan) -> str:
    """The symbol ``--kernel`` names, or '' for all; an error when the scene has none."""
    from sdfc.compiler import codegen
    from sdfc.language.errors import SdfcError

    if not args.kernel:
        return ""
    symbol = f"sdfc_{args.kernel}"
    have = codegen.kernel_symbols(plan)  # the plan's effects say whether a shadow kernel exists
    if symbol not in have:
        why = " (no light casts shadows)" if args.kernel == "shadow" else ""
        names = ", ".join(s[len("sdfc_"):] for s in have)
        raise SdfcError(f"this scene has no {args.kernel} kernel{why}; it has: {names}")
    return symbol


def _functions(ir_text: str) -> dict:
    """name -> text of every function defined in the module."""
    import re

    out, name, body = {}, None, []
    for line in ir_text.splitlines():
        if line.startswith("define"):
            m = re.search(r'@"?([\w.]+)"?\(', line)
            name, body = (m.group(1) if m else None), []
        if name is not None:
            body.append(line)
            if line == "}":
                out[name] = "\n".join(body) + "\n"
                name = None
    return out


def reachable(funcs: dict, symbol: str, pattern: str) -> str:
    """``symbol``'s text first, then that of every function it reaches, in ``funcs``
    order (a kernel that is an entry of a body it shares, compiler/march.py, reads as
    the call and then the body); ``pattern`` finds the names a function's text refers to."""
    import re

    want, todo = set(), [symbol]
    while todo:
        name = todo.pop()
        if name in want or name not in funcs:
            continue
        want.add(name)
        todo += re.findall(pattern, funcs[name])
    if symbol not in want:
        return ""
    return funcs[symbol] + "".join(text for name, text in funcs.items() if name in want and name != symbol)


def function_text(ir_text: str, symbol: str) -> str:
    """The kernel ``symbol`` and the internal functions it calls (an object table's
    walk, compiler/tables.py), in module order."""
    return reachable(_functions(ir_text), symbol, r'call [^@]*@"?([\w.]+)"?\(')


def run(args) -> int:
    from sdfc.compiler import pipeline

    irb, tm, timings = prepare(args)
    symbol = check_kernel(args, irb.plan)
    text = irb.text
    if args.stage == "opt":
        text = str(pipeline.optimize(irb.text, tm, timings))
    with timings.stage("write"):
        sys.stdout.write(irb.comments + (function_text(text, symbol) if symbol else text))
        sys.stdout.flush()
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings(timings)
    return 0
