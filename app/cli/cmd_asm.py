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
    from sdfc.compiler import pipeline

    irb, tm, timings = prepare(args, with_source_map=True)
    symbol = check_kernel(args, irb.plan)
    asm = pipeline.assembly(irb, tm, timings)
    with timings.stage("write"):
        rows = irb.comments.replace("; ", "# ")
        sys.stdout.write(rows + (function_asm(asm, symbol) if symbol else asm))
        sys.stdout.flush()
    if args.timings:
        from sdfc.cli.timings import print_timings

        print_timings(timings)
    return 0
