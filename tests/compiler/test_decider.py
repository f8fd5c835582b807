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
    plan = decider.plan_layout(scene, 320, 240)
    assert plan.tables and plan.layout == "ray" and plan.width == 8
    assert plan.reasons[0].startswith("layout ray: a packet walks the tables")
    big = decider.plan_layout(scene, 640, 480)  # 1.2M samples: the render outweighs the compile
    assert not big.tables and big.layout == "mixed"
    assert any(r.startswith("tables off: 90 objects") for r in big.reasons)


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
    fewer = decider.plan_layout(spheres(TABLES_ALWAYS_OBJECTS - 1), 640, 480)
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
    base = decider.plan_layout(scene, 24, 16)
    path = autotune.decide_dir() / f"{autotune.decide_key(scene, 24, 16, base)}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("{ not json")
    plan = pipeline.plan_for(scene, decide="measure")
    assert "measured now" in plan.reasons[0]
    assert json.loads(path.read_text())["layout"] == plan.layout
