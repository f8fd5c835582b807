"""Assembly checks in the manner of Halide's simd_op_check: what instructions the
kernels of a tiny scene compile to, per target, and that they point back at the script."""
from __future__ import annotations

import re

import pytest

from sdfc.compiler import pipeline, jit, source_map
from sdfc.language import load


def assembly(scene, target: str, width: int = 8, annotate: bool = True) -> str:
    plan = pipeline.resolve_plan(pipeline.plan_for(scene, target=target).with_(width=width), runnable=False)
    tm = jit.target_machine(plan.target)
    irb = pipeline.build_ir(scene, plan, tm=tm, with_source_map=annotate)
    mod = jit.parse_and_verify(irb.text, tm)
    jit.optimize(mod, tm)
    asm = tm.emit_assembly(mod)
    return source_map.comment_assembly(asm, irb.source_map) if annotate else asm


def instructions(asm: str):
    """Instruction lines only: no comments, labels or directives."""
    out = []
    for line in asm.splitlines():
        line = line.split("#", 1)[0].strip()
        if line and not line.startswith(".") and not line.endswith(":"):
            out.append(line)
    return out


def test_avx2_packed_fma_and_sqrt_on_ymm_never_zmm(scene_file):
    asm = assembly(load(scene_file), "avx2")
    assert re.search(r"\bvfmadd\d{3}ps\s+[^\n]*%ymm", asm), "no packed FMA on ymm"
    assert re.search(r"\bvsqrtps\s+[^\n]*%ymm", asm), "no packed square root on ymm"
    assert re.search(r"\bv(min|max)ps\s+[^\n]*%ymm", asm), "no packed min/max on ymm"
    assert "zmm" not in asm


def test_avx512_uses_zmm_at_width_16(scene_file):
    if not jit.host_has("avx512"):
        pytest.skip("host has no AVX-512")
    asm = assembly(load(scene_file), "avx512", width=16)
    assert re.search(r"\bvfmadd\d{3}ps\s+[^\n]*%zmm", asm)
    assert re.search(r"\bvsqrtps\s+[^\n]*%zmm", asm)


def test_every_kernel_is_one_named_function(scene_file):
    asm = assembly(load(scene_file), "avx2")
    for name in ("sdfc_march", "sdfc_shadow", "sdfc_normal"):
        assert re.search(rf"^{name}:", asm, re.M), name
        assert f".globl\t{name}" in asm


def _kernel_bodies(asm: str) -> dict:
    """Each kernel's code as ``sdfc asm --kernel`` prints it: its function and what it
    calls (sdfc_march and sdfc_shadow may be entries of one body, compiler/march.py)."""
    from sdfc.cli.cmd_asm import function_asm

    names = re.findall(r"^(sdfc_\w+):", asm, flags=re.M)
    return {name: function_asm(asm, name) for name in names}


def test_comments_name_the_objects(scene_file, labels):
    bodies = _kernel_bodies(assembly(load(scene_file), "avx2"))
    assert set(bodies) == {"sdfc_march", "sdfc_shadow", "sdfc_normal"}
    for label in labels:  # one switch case (block obj.<label>) per object
        assert f"# {label}" in bodies["sdfc_normal"], label
    for name in ("sdfc_march", "sdfc_shadow"):
        assert "# sphere1@scene.sdf:5" in bodies[name], name
        assert "# (kernel)" in bodies[name]
    assert ".loc\t" not in bodies["sdfc_march"] and ".debug_" not in "".join(bodies.values())


def test_comments_name_every_object_in_the_march_loop(scene_file, labels):
    bodies = _kernel_bodies(assembly(load(scene_file), "avx2"))
    for label in labels:
        assert f"# {label}" in bodies["sdfc_march"], label


def test_annotation_does_not_change_the_code(scene_file):
    scene = load(scene_file)
    plain = instructions(assembly(scene, "avx2", annotate=False))
    marked = instructions(assembly(scene, "avx2", annotate=True))
    assert marked == plain


def test_cli_asm_prints_one_kernel(sdfc, scene_file, labels, tmp_path):
    r = sdfc("asm", scene_file, "--kernel", "normal", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("sdfc_normal:")
    assert "sdfc_march" not in r.stdout
    assert all(f"# {lab}" in r.stdout for lab in labels)
