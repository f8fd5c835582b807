"""What a scene does not use is absent from its code and never counted at run time;
adding the effect back brings it back. The generic build (specialize=False) has
everything in and switches it off by data."""
from __future__ import annotations

import dataclasses

import pytest
from effect_scenes import CAMERA, LIGHT, MATTE, SHINY, ball, function, ir_of, multiplies, scene

from sdfc.api import render_scene
from sdfc.language import parse_string

def box_scene(rotated: bool, **settings):
    rot = "  rotation (0, 30, 0)" if rotated else ""
    sc = scene(f"box {{ extents (1, 0.5, 0.8)  position (0, 0.5, 0){rot}  {MATTE} }}\n")
    return dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, **settings)) if settings else sc


def march_multiplies(sc, **plan) -> int:
    """Multiplies of sdfc_march and what it calls (its leave pass, compiler/march.py, when
    it has one): the distance's, so without segment culling's tests (which specialized
    builds have and generic ones do not; tests/compiler/test_segments.py)."""
    ir = ir_of(sc, **{"segments": False, **plan})
    return multiplies(function(ir, "sdfc_march"))


# -- shadows ----------------------------------------------------------------------------

def test_no_shadow_kernel_without_a_shadowing_light():
    assert "sdfc_shadow" not in ir_of(scene(ball(), shadows=False))
    function(ir_of(scene(ball(), shadows=True)), "sdfc_shadow")  # asserts it is there


def test_the_generic_build_always_has_the_shadow_kernel():
    assert "sdfc_shadow" in ir_of(scene(ball(), shadows=False), specialize=False)


def test_a_shadowless_light_spawns_no_shadow_rays():
    off = render_scene(scene(ball(), shadows=False), stats=True, threads=1)
    assert off.stats["rays_shadow"] == 0
    on = render_scene(scene(ball(), shadows=True), stats=True, threads=1)
    assert on.stats["rays_shadow"] > 0


def test_shadow_rays_are_spawned_per_light():
    one = scene(ball(), shadows=True)
    light_off = "light { position (-5, 10, 5)  emission (3000, 3000, 3000)  shadows false }\n"
    text = CAMERA + LIGHT.replace("{shadows}", "") + light_off + f"plane {{ normal (0, 1, 0)  {MATTE} }}\n" + ball()
    both = parse_string(text, "effects.sdf")
    # plane steps off: the generic build has none (no segment culling), and the hits they
    # move within the threshold would spawn a shadow ray more or less at a grazing edge
    a = render_scene(one, stats=True, threads=1, plane_steps=False).stats["rays_shadow"]
    for specialize in (True, False):
        b = render_scene(both, stats=True, threads=1, specialize=specialize, plane_steps=False).stats["rays_shadow"]
        assert b == a > 0, specialize


# -- reflections and specular -------------------------------------------------------------

def test_no_reflection_rays_without_a_reflective_material():
    for specialize in (True, False):
        r = render_scene(scene(ball()), stats=True, threads=1, specialize=specialize)
        assert r.stats["rays_reflection"] == 0
        assert r.plan.effects.runtime_flags & 4 == 0
    shiny = render_scene(scene(ball(SHINY)), stats=True, threads=1)
    assert shiny.stats["rays_reflection"] > 0 and shiny.plan.effects.runtime_flags & 4


def test_reflection_depth_zero_traces_no_mirror_rays():
    sc = scene(ball(SHINY)).with_settings(reflection_depth=0)
    for specialize in (True, False):
        assert render_scene(sc, stats=True, threads=1, specialize=specialize).stats["rays_reflection"] == 0


def test_the_frame_asks_for_exactly_the_effects_used():
    from sdfc.compiler import pipeline, decider
    from sdfc.compiler.frame import frame_spec

    def flags(sc, specialize):
        plan = decider.plan_layout(sc).with_(specialize=specialize)
        spec = frame_spec(pipeline.compile_scene(sc, plan), 8, 8)
        return spec.effects, spec.reflection_depth, bool(spec.shadow)

    assert flags(scene(ball(), shadows=False), True) == (0, 0, False)
    assert flags(scene(ball(), shadows=True), True) == (1, 0, True)
    assert flags(scene(ball(SHINY), shadows=False), True) == (6, 3, False)
    assert flags(scene(ball(), shadows=False), False) == (7, 3, True)


# -- geometry ---------------------------------------------------------------------------

#: Evaluations of the scene in sdfc_march: the loop and identify, and with rays starting at
#: t = 0 (t_start 0, or any generic build) the leave pass' two taps too.
EVALUATIONS = 2
EVALUATIONS_T0 = 4


def test_an_unrotated_box_pays_no_matrix_multiply():
    plain, rotated = march_multiplies(box_scene(False)), march_multiplies(box_scene(True))
    # The march kernel evaluates the box twice (march loop, identify): four nonzero
    # entries of Ry(30) multiply in each; an unrotated box multiplies nowhere.
    assert rotated - plain == EVALUATIONS * 4, (plain, rotated)
    # With t_start 0, twice more: the two taps of the rays-born-on-a-surface probe.
    plain0, rotated0 = march_multiplies(box_scene(False, t_start=0.0)), march_multiplies(box_scene(True, t_start=0.0))
    assert rotated0 - plain0 == EVALUATIONS_T0 * 4, (plain0, rotated0)


def test_the_leave_pass_is_built_only_where_a_ray_can_start_at_zero():
    """t_start > 0 and shadow_t_start > 0: the runtime never hands the kernels a ray at
    t = 0, so there is no probe to build (compiler/codegen.starts_at_zero)."""
    assert "sdfc_march.leave" not in ir_of(box_scene(False))
    assert "sdfc_shadow.leave" not in ir_of(box_scene(False))
    for settings in ({"t_start": 0.0}, {"shadow_t_start": 0.0}):
        ir = ir_of(box_scene(False, **settings))
        assert '@"sdfc_march.leave"' in ir and '@"sdfc_shadow.leave"' in ir, settings
    assert '@"sdfc_march.leave"' in ir_of(box_scene(False), specialize=False)  # t_start is data there


def test_the_generic_build_multiplies_by_the_full_matrix():
    # Specialized builds with t_start 0 have the leave pass, as every generic build does.
    plain, rotated = march_multiplies(box_scene(False, t_start=0.0)), march_multiplies(box_scene(True, t_start=0.0))
    g_plain = march_multiplies(box_scene(False), specialize=False)
    g_rotated = march_multiplies(box_scene(True), specialize=False)
    # Per evaluation, whatever the rotation: the box's 9 matrix entries and its distance
    # scale, and the floor's whole dot product (3) where n = (0, 1, 0) folded to one term.
    assert g_plain == g_rotated == plain + EVALUATIONS_T0 * (10 + 3), (plain, rotated, g_plain, g_rotated)


def test_the_generic_build_reads_object_constants_from_writable_globals():
    ir = ir_of(box_scene(False), specialize=False)
    globals_ = [line for line in ir.splitlines() if line.startswith("@") and "sdfc.data." in line]
    assert len(globals_) == 2  # the floor and the box
    assert all(" = global " in line for line in globals_)  # not 'constant', not internal
    assert "sdfc.data" not in ir_of(box_scene(False))


def test_a_sphere_never_pays_for_rotation():
    r = "sphere { radius 1  position (0, 1, 0)  rotation (10, 20, 30)  " + MATTE + " }\n"
    assert march_multiplies(scene(r)) == march_multiplies(scene(ball()))


@pytest.mark.parametrize("kind, code", [
    ("box { extents (1, 1, 1)  " + MATTE + " }", "llvm.fabs"),
    ("torus { major 1  minor 0.3  " + MATTE + " }", "llvm.sqrt"),
])
def test_absent_shape_kinds_have_no_code(kind, code):
    only_plane = function(ir_of(scene("")), "sdfc_march")
    assert code not in only_plane
    assert code in function(ir_of(scene(kind + "\n")), "sdfc_march")


def test_a_smooth_union_brings_its_operator_code():
    two = ("sphere { radius 1  position (0, 1, 0)  " + MATTE + " }\n"
           "sphere { radius 1  position (1, 1, 0)  " + MATTE + " }\n")
    melted = ("smooth_union { radius 0.4  " + MATTE + "\n"
              "  sphere { radius 1  position (0, 1, 0) }  sphere { radius 1  position (1, 1, 0) } }\n")
    assert "llvm.fabs" not in function(ir_of(scene(two)), "sdfc_march")
    assert "llvm.fabs" in function(ir_of(scene(melted)), "sdfc_march")  # |a - b|
