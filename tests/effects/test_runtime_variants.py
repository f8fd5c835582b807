"""The runtime's shading variants hold only their effects' code (read from gcc's
assembly of shade.c, built with setup.py's flags): pow's constants only where
SDFC_FX_SPECULAR is set, a loop around the march call only where SDFC_FX_REFLECT is,
a call of frame->soft_shadow only where SDFC_FX_SOFT is (frame->shadow where hard
shadows are), a call of frame->occlusion only where SDFC_FX_AO is."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from sdfc.runtime import abi

RUNTIME = Path(__file__).resolve().parents[2] / "runtime"
LOG2_E = 0x3FB8AA3B  # 1.44269504f: log2_pos's ln -> log2 factor, used by pow_unit only
#: The masks with a variant: soft shadows only with shadows, occlusion only with ambient.
CONSISTENT = [m for m in range(abi.FX_ALL + 1)
              if not (m & abi.FX_SOFT and not m & abi.FX_SHADOWS) and not (m & abi.FX_AO and not m & abi.FX_AMBIENT)]


def build_flags() -> list:
    """The flags the shipped library is built with (runtime/cflags.py, read by setup.py)."""
    from sdfc.runtime import cflags

    return [f for f in (*cflags.CFLAGS, *cflags.WARNINGS) if f != "-pthread"]


def functions(lines) -> dict:
    """name -> assembly lines of every function of the file."""
    funcs, current = {}, None
    for line in lines:
        m = re.match(r"([A-Za-z_][\w.]*):$", line)
        if m and not line.startswith("."):
            current = funcs.setdefault(m.group(1), [])
        elif current is not None and re.match(r"\s*\.size\s", line):
            current = None
        elif current is not None:
            current.append(line)
    return funcs


def reachable(funcs, name) -> list:
    """The lines of ``name`` and of every function it calls directly, transitively (the
    per-batch stages a tile variant calls: shade.c compiles each once per combination of
    the bits it reads)."""
    seen, todo, out = set(), [name], []
    while todo:
        f = todo.pop()
        if f in seen or f not in funcs:
            continue
        seen.add(f)
        out.extend(funcs[f])
        todo.extend(re.findall(r"\s(?:call|jmp)\s+([A-Za-z_][\w.]*)", "\n".join(funcs[f])))
    return out


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
    """{mask: [assembly lines of trace_tile_fx<mask> and the stages it calls]}, the
    constant pool, and {mask: trace_tile_fx<mask>'s own lines}."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("needs gcc")
    out = tmp_path_factory.mktemp("asm") / "shade.s"
    subprocess.run([gcc, *build_flags(), "-fPIC", f"-I{RUNTIME}", "-S", str(RUNTIME / "shade.c"),
                    "-o", str(out)], check=True)
    lines = out.read_text().splitlines()
    funcs = functions(lines)
    masks = sorted(int(m.group(1)) for name in funcs for m in [re.fullmatch(r"trace_tile_fx(\d+)", name)] if m)
    assert masks == CONSISTENT, masks
    closure = {mask: reachable(funcs, f"trace_tile_fx{mask}") for mask in masks}
    own = {mask: funcs[f"trace_tile_fx{mask}"] for mask in masks}
    return closure, constant_pool(lines), own


def constant_pool(lines) -> dict:
    """.LC label -> the 32-bit words it holds (.set aliases resolved)."""
    pool, alias, label = {}, {}, None
    for line in lines:
        m = re.match(r"(\.LC\d+):$", line)
        if m:
            label = m.group(1)
            pool[label] = []
            continue
        m = re.match(r"\s*\.set\s+(\.LC\d+),\s*(\.LC\d+)", line)
        if m:
            alias[m.group(1)] = m.group(2)
            continue
        m = re.match(r"\s*\.long\s+(-?\d+)", line)
        if m and label:
            pool[label].append(int(m.group(1)) & 0xFFFFFFFF)
        elif not line.startswith("\t.") or line.strip().startswith((".text", ".section")):
            label = None
    for a, b in alias.items():
        pool[a] = pool.get(b, [])
    return pool


def constants_used(body, pool) -> set:
    words = set()
    for label in set(re.findall(r"\.LC\d+", "\n".join(body))):
        words.update(pool.get(label, []))
    return words


def blocks_of(body):
    """Basic blocks of one function's assembly: (lines, successor block indices)."""
    starts = [0]
    for i, line in enumerate(body):
        if re.match(r"\.L\w+:", line) and i not in starts:
            starts.append(i)
        if re.match(r"\s*(j\w*|ret)\b", line) and i + 1 < len(body):
            starts.append(i + 1)
    starts = sorted(set(starts))
    spans = list(zip(starts, starts[1:] + [len(body)]))
    label_block = {}
    for k, (a, b) in enumerate(spans):
        m = re.match(r"(\.L\w+):", body[a])
        if m:
            label_block[m.group(1)] = k
    blocks = []
    for k, (a, b) in enumerate(spans):
        lines = body[a:b]
        code = [l for l in lines if l.strip() and not l.strip().startswith((".", "#"))]
        last = code[-1].split() if code else []
        succ = []
        op = last[0] if last else ""
        assert op != "jmp" or not last[1].startswith("*"), "indirect jump: CFG unknown"
        if op.startswith("j") and last[1] in label_block:  # else a tail call: leaves
            succ.append(label_block[last[1]])
        if op not in ("jmp", "ret") and k + 1 < len(spans):
            succ.append(k + 1)
        blocks.append((lines, succ))
    return blocks


def calls_frame(body, field: str) -> bool:
    """Whether the function calls through frame->``field`` (an indirect call at its offset)."""
    call = re.compile(r"\s*call\s+\*" + str(getattr(abi.Frame, field).offset) + r"\(%\w+\)")
    return any(call.match(line) for line in body)


def march_in_a_loop(body) -> bool:
    """Whether the block calling frame->march lies on a cycle of the function's CFG."""
    call = re.compile(r"\s*call\s+\*" + str(abi.Frame.march.offset) + r"\(%\w+\)")
    blocks = blocks_of(body)
    calling = [k for k, (lines, _) in enumerate(blocks) if any(call.match(l) for l in lines)]
    assert calling, "no call of frame->march found"
    for start in calling:
        seen, todo = set(), list(blocks[start][1])
        while todo:
            k = todo.pop()
            if k == start:
                return True
            if k not in seen:
                seen.add(k)
                todo.extend(blocks[k][1])
    return False


def test_pow_is_compiled_only_into_specular_variants(variants):
    funcs, pool, _ = variants
    for mask, body in funcs.items():
        has_pow = LOG2_E in constants_used(body, pool)
        assert has_pow == bool(mask & abi.FX_SPECULAR), mask


def test_only_reflecting_variants_loop_over_bounces(variants):
    _, _, funcs = variants
    for mask, body in funcs.items():
        assert march_in_a_loop(body) == bool(mask & abi.FX_REFLECT), mask


def test_there_is_one_variant_per_consistent_mask():
    assert len(CONSISTENT) == 36


def test_soft_shadow_kernel_is_called_only_by_soft_variants(variants):
    funcs, _, _ = variants
    for mask, body in funcs.items():
        assert calls_frame(body, "soft_shadow") == bool(mask & abi.FX_SOFT), mask
        hard = bool(mask & abi.FX_SHADOWS) and not mask & abi.FX_SOFT
        assert calls_frame(body, "shadow") == hard, mask


def test_occlusion_kernel_is_called_only_by_ao_variants(variants):
    funcs, _, _ = variants
    for mask, body in funcs.items():
        assert calls_frame(body, "occlusion") == bool(mask & abi.FX_AO), mask


def test_the_variants_share_their_stages(variants):
    """What makes shade.c cheap to compile: no tile variant inlines a light's shading
    (pow's constants sit in the stages, not in any variant's own code)."""
    _, pool, own = variants
    assert not any(LOG2_E in constants_used(body, pool) for body in own.values())
