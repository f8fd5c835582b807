"""sdfc ir: the LLVM IR of a scene's kernels, as generated (raw) or as optimized (opt).

One function per kernel (sdfc_march, sdfc_shadow, sdfc_normal); the value that ends
each object's distance is named by the object's label, e.g. ``%"sphere3@scene.sdf:12"``,
and the normal kernel's switch has one block per object, ``obj.<label>``. With object
tables (``--tables``, on for big scenes) those objects are rows of constant tables,
walked by internal functions the kernels call (``--kernel`` prints them with their
kernel), and a comment block at the top names the object of every row. The plan is
the one ``sdfc render`` would compile with the same options.
"""
from __future__ import annotations

import sys
import time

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
    """Load, plan and build the IR; returns (IrBuild, target machine, timings)."""
    from sdfc.compiler import build, jit

    t0 = time.perf_counter()
    scene = load_scene(args)
    t1 = time.perf_counter()
    for w in scene.warnings:
        print(w, file=sys.stderr)
    plan = build.resolve_plan(
        build.plan_for(scene, specialize=not args.no_specialize, **plan_overrides(args)), runnable=False)
    t2 = time.perf_counter()
    tm = jit.target_machine(plan.target)
    irb = build.build_ir(scene, plan, tm=tm, with_source_map=with_source_map)
    return irb, tm, {"parse": t1 - t0, "plan": t2 - t1, "ir": irb.seconds}


def check_kernel(args, plan) -> str:
    """The symbol ``--kernel`` names, or '' for all; an error when the scene has none."""
    from sdfc.compiler import codegen
    from sdfc.language.errors import SdfcError

    if not args.kernel:
        return ""
    symbol = f"sdfc_{args.kernel}"
    have = codegen.kernel_symbols(plan)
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
    """``symbol``'s text and that of every function it reaches, in ``funcs`` order;
    ``pattern`` finds the names a function's text refers to."""
    import re

    want, todo = set(), [symbol]
    while todo:
        name = todo.pop()
        if name in want or name not in funcs:
            continue
        want.add(name)
        todo += re.findall(pattern, funcs[name])
    return "".join(text for name, text in funcs.items() if name in want)


def function_text(ir_text: str, symbol: str) -> str:
    """The kernel ``symbol`` and the internal functions it calls (an object table's
    walk, compiler/tables.py), in module order."""
    return reachable(_functions(ir_text), symbol, r'call [^@]*@"?([\w.]+)"?\(')


def table_comments(raw_ir: str) -> str:
    """The leading comment block naming each table row's object (empty without tables)."""
    lines = []
    for line in raw_ir.splitlines():
        if not line.startswith(";"):
            break
        lines.append(line)
    return "".join(f"{line}\n" for line in lines if "table" in line)


def run(args) -> int:
    from sdfc.compiler import jit

    irb, tm, timings = prepare(args)
    symbol = check_kernel(args, irb.plan)
    text = irb.text
    if args.stage == "opt":
        t0 = time.perf_counter()
        mod = jit.parse_and_verify(text, tm)
        t1 = time.perf_counter()
        jit.optimize(mod, tm)
        text = table_comments(irb.text) + str(mod)
        timings.update(verify=t1 - t0, optimize=time.perf_counter() - t1)
    t0 = time.perf_counter()
    sys.stdout.write(table_comments(irb.text) + function_text(text, symbol) if symbol else text)
    sys.stdout.flush()
    timings["write"] = time.perf_counter() - t0
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings(timings)
    return 0
