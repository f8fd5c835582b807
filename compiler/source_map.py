"""Which scene object each kernel instruction computes, carried to the assembly.

Code generation names the value that ends each object's distance with the object's
label (``sphere3@scene.sdf:12``; ``id.`` / ``n.`` prefixes in the identify step and the
normal kernel), and each case of the normal kernel's switch is a block ``obj.<label>``.
That is enough to read the IR, but machine code keeps no value names. ``annotate``
gives every instruction a debug location in a synthetic file whose line k is the k-th
label (the last line is "kernel": loop control, loads, stores); LLVM carries debug
locations through optimization and instruction selection and prints them as ``.loc``
directives, which ``comment_assembly`` turns into ``# sphere3@scene.sdf:12`` comments.

An instruction belongs to an object when it is the labelled value, lies in the object's
``obj.`` block, or every user of it in its block belongs to that object (the arithmetic
that leads up to the distance); the compare and select that fold a distance into the
running minimum, which use the labelled value directly, belong to it too.

Guarantees: only metadata is added, and LLVM generates the same instructions with or
without debug locations, so annotated assembly is the code that runs.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Dict, List, Optional

from llvmlite import ir

FILE_NAME = "sdfc-objects"
KERNEL = "kernel"
_PREFIXES = ("id.", "n.", "obj.")
_DEDUP = re.compile(r"\.\d+$")


@dataclass
class SourceMap:
    labels: List[str]  # labels[k - 1] is line k; the last one is KERNEL

    def label_of_line(self, line: int) -> Optional[str]:
        return self.labels[line - 1] if 1 <= line <= len(self.labels) else None


def _label_index(name: str, index: Dict[str, int]) -> Optional[int]:
    if not name:
        return None
    for cand in (name, *(name[len(p):] for p in _PREFIXES if name.startswith(p))):
        while True:
            if cand in index:
                return index[cand]
            stripped = _DEDUP.sub("", cand)
            if stripped == cand:
                break
            cand = stripped
    return None


def _owners(block: ir.Block, index: Dict[str, int]) -> Dict[int, int]:
    """id(instruction) -> label index, for the instructions of one block that have one."""
    instrs = list(block.instructions)
    in_block = {id(i) for i in instrs}
    users: Dict[int, List[ir.Instruction]] = {}
    for ins in instrs:
        for op in getattr(ins, "operands", ()):
            if id(op) in in_block:
                users.setdefault(id(op), []).append(ins)
    owner: Dict[int, int] = {}
    roots = set()
    whole = _label_index(block.name, index) if block.name.startswith("obj.") else None
    for ins in reversed(instrs):
        k = _label_index(ins.name, index)
        if k is not None:
            owner[id(ins)] = k
            roots.add(id(ins))
            continue
        us = users.get(id(ins))
        if us and not isinstance(ins, ir.PhiInstr):
            ks = {owner.get(id(u)) for u in us}
            if len(ks) == 1 and None not in ks:
                owner[id(ins)] = ks.pop()
    for ins in instrs:
        if id(ins) in owner:
            continue
        for op in getattr(ins, "operands", ()):
            if id(op) in roots:
                owner[id(ins)] = owner[id(op)]
                break
        else:
            if whole is not None:
                owner[id(ins)] = whole
    return owner


def annotate(module: ir.Module, labels: List[str]) -> SourceMap:
    """Attach the debug locations; ``labels``: the objects' IR names (objects.ir_name)."""
    labels = list(dict.fromkeys(labels)) + [KERNEL]
    index = {lab: k + 1 for k, lab in enumerate(labels[:-1])}
    kernel_line = len(labels)

    difile = module.add_debug_info("DIFile", {"filename": FILE_NAME, "directory": ""})
    cu = module.add_debug_info("DICompileUnit", {
        "language": ir.DIToken("DW_LANG_C99"), "file": difile, "producer": "sdfc",
        "isOptimized": True, "runtimeVersion": 0, "emissionKind": ir.DIToken("LineTablesOnly"),
    }, is_distinct=True)
    module.add_named_metadata("llvm.dbg.cu", cu)
    module.add_named_metadata("llvm.module.flags", module.add_metadata([ir.IntType(32)(2), "Debug Info Version", ir.IntType(32)(3)]))
    module.add_named_metadata("llvm.module.flags", module.add_metadata([ir.IntType(32)(7), "Dwarf Version", ir.IntType(32)(5)]))
    sub_ty = module.add_debug_info("DISubroutineType", {"types": module.add_metadata([])})

    for fn in module.functions:
        if fn.is_declaration:
            continue
        sp = module.add_debug_info("DISubprogram", {
            "name": fn.name, "file": difile, "line": kernel_line, "type": sub_ty, "scopeLine": kernel_line,
            "spFlags": ir.DIToken("DISPFlagDefinition | DISPFlagOptimized"), "unit": cu,
        }, is_distinct=True)
        fn.set_metadata("dbg", sp)
        locs: Dict[int, object] = {}
        for block in fn.blocks:
            owner = _owners(block, index)
            for ins in block.instructions:
                line = owner.get(id(ins), kernel_line)
                if line not in locs:
                    locs[line] = module.add_debug_info("DILocation", {"line": line, "column": 0, "scope": sp})
                ins.set_metadata("dbg", locs[line])
    return SourceMap(labels)


_LOC = re.compile(r"^\s*\.loc\s+\d+\s+(\d+)\s+\d+")
_SKIP = re.compile(r"^\s*(\.file\s|\.Ltmp\d+:|\.Lfunc_begin\d+:|\.cfi_)")
_FUNC = re.compile(r"^([A-Za-z_][\w.$]*):")


def comment_assembly(asm: str, smap: SourceMap) -> str:
    """``.loc`` directives -> ``# label`` comments where the object changes; drops the
    debug sections, ``.file``/``.cfi_`` directives and debug-only labels."""
    out = []
    current = None
    in_debug = False
    for line in asm.splitlines():
        stripped = line.strip()
        if stripped.startswith(".section"):
            in_debug = ".debug_" in stripped
            if in_debug:
                continue
        if in_debug:
            continue
        if _FUNC.match(line):
            current = None
        m = _LOC.match(line)
        if m:
            label = smap.label_of_line(int(m.group(1)))
            if label is not None and label != current:
                out.append(f"\t# {label}" if label != KERNEL else "\t# (kernel)")
                current = label
            continue
        if _SKIP.match(line):
            continue
        out.append(line)
    return "\n".join(out) + "\n"
