"""The decider's plans: static rules with their reasons, overrides, and measuring with
its per-scene cache (under the test session's private SDFC_CACHE_DIR)."""
import json

import pytest

from paths import seed_scene
from sdfc.compiler import autotune, decider, pipeline
from sdfc.compiler.layouts import MEASURED
from sdfc.language import SdfcError, load, parse_string


def test_small_scenes_get_ray_packets():
    for name in ("sphere_scene", "easy_scene", "room_scene", "vec_box_scene"):
        plan = decider.plan_layout(load(str(seed_scene(name))), 640, 480)
        assert plan.layout == "ray" and plan.width == decider.RAY_WIDTH == 16, name
        assert plan.reasons and plan.reasons[0].startswith("layout ray:")


def test_many_objects_get_mixed_when_inlined():
    plan = decider.plan_layout(load(str(seed_scene("massive_scene_no_reflections"))), 640, 480, tables=False)
    assert plan.layout == "mixed" and not plan.tables
    assert "91 objects" in plan.reasons[0] and "box 36" in plan.reasons[0]


def test_many_objects_get_tables_and_ray_packets_in_small_frames():
    scene = load(str(seed_scene("massive_scene_no_reflections")))
    walked = decider.plan_layout(scene, 320, 240, segments=False)
    assert walked.tables and walked.layout == "ray" and walked.width == 8
    assert walked.reasons[0].startswith("layout ray: a packet walks the tables")
    big = decider.plan_layout(scene, 640, 480, segments=False)  # 1.2M samples: the render outweighs the compile
    assert not big.tables and big.layout == "mixed"
    assert any(r.startswith("tables off: 90 objects") for r in big.reasons)


def test_many_objects_get_segment_culled_tables_in_any_frame():
    """With segment culling a march reads only the rows its rays may meet: tables from 48
    such objects at any frame size, 16 lanes in one zmm on an AVX-512 host."""
    scene = load(str(seed_scene("massive_scene_no_reflections")))
    for size in ((320, 240), (640, 480)):
        plan = decider.plan_layout(scene, *size)
        assert plan.tables and plan.segments and plan.layout == "ray" and plan.width == 8, size
        assert any(r.startswith("tables: 90 of 91 objects") and "segment culling" in r for r in plan.reasons)
    avx512 = {"avx2", "fma", "avx512f", "avx512vl", "avx512bw", "avx512dq", "avx512cd"}
    wide = decider.plan_layout(scene, 640, 480, host=avx512)
    assert (wide.tables, wide.target, wide.width) == (True, "avx512", 16)
    narrow = decider.plan_layout(scene, 640, 480, host={"avx2", "fma"})
    assert (narrow.tables, narrow.target, narrow.width) == (True, "avx2", 8)


def test_thousands_of_objects_get_tables_in_any_frame():
    """From plan.TABLES_ALWAYS_OBJECTS table-able objects, tables even at 1.2M samples
    (inlined, the compile would take minutes), ray packets walking the hierarchy."""
    from sdfc.compiler.plan import TABLES_ALWAYS_OBJECTS

    def spheres(n):
        return parse_string("material m { color (1, 1, 1) }\ncamera { position (0, 0, 80) }\n" + "".join(
            f"sphere {{ radius 0.3 position ({i % 40 - 20}, {i // 40 - 20}, 0) material m }}\n" for i in range(n)),
            f"s{n}.sdf")

    plan = decider.plan_layout(spheres(TABLES_ALWAYS_OBJECTS), 640, 480)
    assert plan.tables and plan.layout == "ray"
    assert any(r.startswith(f"tables: {TABLES_ALWAYS_OBJECTS} of") and "at any frame size" in r for r in plan.reasons)
    fewer = decider.plan_layout(spheres(TABLES_ALWAYS_OBJECTS - 1), 640, 480, segments=False)
    assert not fewer.tables


def test_many_objects_of_no_packed_kind_stay_ray():
    """Fifty CSG objects: nothing for the object layout to pack, so no hand-over."""
    text = "material m { color (1, 1, 1) }\ncamera { position (0, 0, 30) }\n" + "".join(
        f"union {{ material m sphere {{ radius 0.3 position ({i % 10 - 5}, {i // 10 - 2}, 0) }} "
        f"box {{ extents (0.2, 0.2, 0.2) position ({i % 10 - 5}, {i // 10 - 2}, 0.3) }} }}\n" for i in range(50))
    plan = decider.plan_layout(parse_string(text, "csg50.sdf"))
    assert plan.layout == "ray" and "no kind has 5 objects to pack" in plan.reasons[0]


def test_mode_overrides_and_says_so():
    scene = load(str(seed_scene("sphere_scene")))
    for layout in ("scalar", "object", "ray", "mixed"):
        plan = decider.plan_layout(scene, layout=layout)
        assert plan.layout == layout
        assert "--mode " + layout in plan.reasons[0]
    assert decider.plan_layout(scene, layout="scalar").width == 1
    assert decider.plan_layout(scene, layout="object").width == 8


def test_unknown_decide_mode_is_an_error():
    with pytest.raises(SdfcError, match="--decide"):
        pipeline.plan_for(load(str(seed_scene("sphere_scene"))), decide="guess")


def test_features():
    f = decider.scene_features(load(str(seed_scene("massive_scene"))), 160, 120)
    assert f.objects == 91 and f.largest_kind == ("box", 36)
    assert f.reflective == 1.0 and f.shadow_lights == 1 and f.pixels == 160 * 120
    f = decider.scene_features(load(str(seed_scene("massive_scene_no_reflections"))))
    assert f.reflective == 0.0


def test_micro_size_keeps_aspect():
    assert autotune.micro_size(640, 480) == (80, 60)
    assert autotune.micro_size(40, 30) == (40, 30)
    w, h = autotune.micro_size(1920, 1080)
    assert abs(w / h - 16 / 9) < 0.05 and w * h <= 1.05 * autotune.MICRO_PIXELS


def test_measure_times_each_layout_then_uses_the_cache(monkeypatch):
    scene = parse_string("material m { color (1, 1, 1) }\ncamera { position (0, 0, 5) }\n"
                         "render { width 32 height 24 samples 1 }\nsphere { radius 1 material m }\n", "tiny.sdf")
    plan = pipeline.plan_for(scene, decide="measure")
    assert plan.layout in MEASURED
    assert "micro-image" in plan.reasons[0] and "measured now" in plan.reasons[0]
    files = list(autotune.decide_dir().glob("*.json"))
    assert files
    data = json.loads(files[0].read_text())
    assert set(data["times"]) == set(MEASURED) and data["layout"] == plan.layout

    def no_timing(*a, **k):
        raise AssertionError("a cached choice must not be measured again")

    monkeypatch.setattr(pipeline, "time_layouts", no_timing)
    again = pipeline.plan_for(scene, decide="measure")
    assert again.layout == plan.layout and "cached in" in again.reasons[0]
    # another size is another question
    key_a = autotune.decide_key(scene, 32, 24, plan)
    assert key_a != autotune.decide_key(scene, 64, 48, plan)


def test_measure_survives_a_corrupt_cache_entry():
    scene = parse_string("material m { color (1, 1, 1) }\ncamera { position (0, 0, 5) }\n"
                         "render { width 24 height 16 samples 1 }\nbox { extents (1, 1, 1) material m }\n", "b.sdf")
    from sdfc.compiler import jit

    base = decider.plan_layout(scene, 24, 16, host=jit.host_features())  # the probe's target
    path = autotune.decide_dir() / f"{autotune.decide_key(scene, 24, 16, base)}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("{ not json")
    plan = pipeline.plan_for(scene, decide="measure")
    assert "measured now" in plan.reasons[0]
    assert json.loads(path.read_text())["layout"] == plan.layout


# -- the target: the decider's choice for a host's CPU features ------------------------------

AVX2_HOST = frozenset({"sse4.2", "avx", "avx2", "fma"})
AVX512_HOST = AVX2_HOST | {"avx512f", "avx512vl", "avx512bw", "avx512dq", "avx512cd"}


def test_avx512_host_gets_zmm_packets_for_scenes_with_long_distances():
    """room (boxframe, torus), example_scene0 and vec_box (boxes), massive (tables, ray
    packets): one zmm of 16 rays measured faster than two ymm packets (bench/results/targets.md)."""
    for name, layout in (("room_scene", "ray"), ("example_scene0", "ray"), ("vec_box_scene", "ray"),
                         ("massive_scene_no_reflections", "ray")):
        plan = decider.plan_layout(load(str(seed_scene(name))), 640, 480, host=AVX512_HOST)
        assert (plan.layout, plan.target, plan.width) == (layout, "avx512", 16), name
        assert any(r.startswith("target avx512: this host has AVX-512") for r in plan.reasons), name


def test_avx512_host_keeps_ymm_packets_for_spheres_and_planes():
    for name in ("sphere_scene", "easy_scene", "vec_spheres_scene_no_reflections"):
        plan = decider.plan_layout(load(str(seed_scene(name))), 640, 480, host=AVX512_HOST)
        assert (plan.target, plan.width) == ("avx2", 16), name
        assert any(r.startswith("target avx2: the host has AVX-512, but every object is a sphere or a plane")
                   for r in plan.reasons), name


def test_avx512_stays_off_where_it_was_not_measured_faster():
    room = load(str(seed_scene("room_scene")))
    for plan in (decider.plan_layout(room, host=AVX512_HOST, layout="object"),
                 decider.plan_layout(room.with_settings(precision="f64"), host=AVX512_HOST),
                 decider.plan_layout(room, host=AVX512_HOST, tables=True, segments=False)):
        assert plan.target == "avx2" and any("measured faster for f32 ray and mixed" in r for r in plan.reasons)


def test_target_follows_the_host_and_overrides_win():
    room = load(str(seed_scene("room_scene")))
    plan = decider.plan_layout(room, host=AVX2_HOST)
    assert plan.target == "avx2" and any("this host has no AVX-512" in r for r in plan.reasons)
    plan = decider.plan_layout(room)  # host unknown: a build that may run elsewhere
    assert plan.target == "avx2" and any("the baseline" in r for r in plan.reasons)
    forced = decider.plan_layout(room, host=AVX512_HOST, target="avx2")
    assert (forced.target, forced.width) == ("avx2", 16)
    assert "target avx2: chosen on the command line (--target)" in forced.reasons
    mixed = decider.plan_layout(load(str(seed_scene("massive_scene"))), 640, 480, host=AVX512_HOST, target="avx2",
                                tables=False)
    assert (mixed.layout, mixed.width) == ("mixed", 8)


def test_plan_for_reads_this_hosts_features(monkeypatch):
    from sdfc.compiler import jit

    room = load(str(seed_scene("room_scene")))
    for host, target in ((AVX512_HOST, "avx512"), (AVX2_HOST, "avx2")):
        monkeypatch.setattr(jit, "host_features", lambda host=host: host)
        assert pipeline.plan_for(room).target == target
        assert pipeline.plan_for(room, target="auto").target == target
        assert pipeline.plan_for(room, target="avx2").target == "avx2"
        assert pipeline.plan_for(room, portable=True).target == "avx2"  # sdfc compile, Dask


def test_forced_avx2_is_avx2_code_on_an_avx512_host(monkeypatch):
    """--target avx2 on a host the decider would give avx512: the kernels' IR names the
    avx2 machine (x86-64-v3, no AVX-512), the auto plan's the avx512 one."""
    from sdfc.compiler import jit

    monkeypatch.setattr(jit, "host_features", lambda: AVX512_HOST)
    room = load(str(seed_scene("room_scene")))
    auto = pipeline.build_ir(room, pipeline.plan_for(room)).text
    forced = pipeline.build_ir(room, pipeline.plan_for(room, target="avx2")).text
    defines = [line for line in forced.splitlines() if line.startswith("define ")]
    assert defines and all('"target-cpu"="x86-64-v3"' in d and "-avx512f" in d for d in defines)
    assert "+avx512f" not in forced and "x86-64-v4" not in forced
    defines = [line for line in auto.splitlines() if line.startswith("define ")]
    assert defines and all('"target-cpu"="x86-64-v4"' in d and "+avx512f" in d for d in defines)
