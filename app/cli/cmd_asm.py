"""sdfc asm: the x86 assembly of a scene's kernels, each object's code marked.

The assembly is what ``sdfc render`` runs (the JIT's target machine, the same passes);
``# sphere3@scene.sdf:12`` comments mark where the code of each scene object starts
again after instruction scheduling has interleaved it, ``# (kernel)`` the loop
control, loads and stores around them (compiler/source_map.py). With object tables,
``--kernel`` also prints the table functions the kernel calls, and a comment block at
the top names the object of every table row.
"""
from __future__ import annotations

import sys
import time

from sdfc.cli.cmd_ir import add_kernel_options, check_kernel, prepare, reachable

HELP = "print the assembly of a scene's kernels, annotated with the scene's objects"


def add_arguments(p):
    add_kernel_options(p)


def _functions(asm: str) -> dict:
    """label -> text of every function (from its label to its .Lfunc_end marker)."""
    out, name, body = {}, None, []
    for line in asm.splitlines():
        if name is None and line.endswith(":") and not line.startswith((".", " ", "\t")):
            name, body = line[:-1].strip('"'), []
        if name is not None:
            body.append(line)
            if line.startswith(".Lfunc_end"):
                out[name] = "\n".join(body) + "\n"
                name = None
    return out


def function_asm(asm: str, symbol: str) -> str:
    """The kernel ``symbol`` and the internal functions it calls (an object table's
    walk, compiler/tables.py), in file order: JIT code loads a callee's address
    (``movabsq $name``) or calls it by name."""
    return reachable(_functions(asm), symbol, r'(?:\$|call\w*\s+)"?([\w.]+)"?')


def run(args) -> int:
    from sdfc.compiler import jit, source_map

    irb, tm, timings = prepare(args, with_source_map=True)
    symbol = check_kernel(args, irb.plan)
    t0 = time.perf_counter()
    mod = jit.parse_and_verify(irb.text, tm)
    t1 = time.perf_counter()
    jit.optimize(mod, tm)
    t2 = time.perf_counter()
    asm = source_map.comment_assembly(tm.emit_assembly(mod), irb.source_map)
    timings.update(verify=t1 - t0, optimize=t2 - t1, codegen=time.perf_counter() - t2)
    t0 = time.perf_counter()
    from sdfc.cli.cmd_ir import table_comments

    rows = table_comments(irb.text).replace("; ", "# ")
    sys.stdout.write(rows + (function_asm(asm, symbol) if symbol else asm))
    sys.stdout.flush()
    timings["write"] = time.perf_counter() - t0
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings(timings)
    return 0
