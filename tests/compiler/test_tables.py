"""Object tables (compiler/tables.py) against inlined code: same distances, same marches,
same images, same counters where the walk is the same; code that does not grow with
the scene; and the decider's choice.

Tables hold kinds of at least TABLE_MIN objects; most tests lower it to 1 so that every
sphere, box, frame and torus of a scene is a table row (planes and CSG stay code).
"""
import numpy as np
import pytest

from kernels import Marcher, eval_kernel
from paths import seed_scene
from sdfc.compiler import pipeline, decider, tables
from sdfc.compiler.layouts import NAMES as LAYOUTS
from sdfc.language import load, parse_string
from test_layouts import WIDTHS, _rays, crowd_text, hard_points


@pytest.fixture(scope="module")
def crowd():
    return parse_string(crowd_text(), "crowd.sdf")


@pytest.fixture
def every_kind_tabled(monkeypatch):
    monkeypatch.setattr(tables, "TABLE_MIN", 1)


@pytest.mark.parametrize("layout,width", WIDTHS)
@pytest.mark.parametrize("table_min", [1, 8])
def test_table_distances_are_the_inlined_ones(crowd, layout, width, table_min):
    """Bit for bit (up to the sign of a zero): the loops compute the inlined formulas."""
    pts = hard_points(crowd, np.random.default_rng(width + table_min))
    inline = eval_kernel(crowd, layout, width)(pts)
    tabled = eval_kernel(crowd, layout, width, tables=table_min)(pts)
    assert np.array_equal(inline, tabled), (layout, width, np.abs(inline - tabled).max())


def test_table_culling_is_exact(crowd):
    pts = hard_points(crowd, np.random.default_rng(4))
    for layout, width in [("scalar", 1), ("object", 8), ("ray", 8)]:
        a = eval_kernel(crowd, layout, width, tables=1, cull=True)(pts)
        b = eval_kernel(crowd, layout, width, tables=1, cull=False)(pts)
        assert np.array_equal(a, b), layout


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("shadow", [False, True])
def test_table_marches_are_the_inlined_ones(crowd, layout, shadow, every_kind_tabled):
    o, d = _rays(crowd, 517, np.random.default_rng(13))
    t0, tmax = (1e-4, 30.0) if shadow else (1e-5, 100.0)
    plan = decider.plan_layout(crowd, layout=layout, tables=False, segments=False).with_(stats=True)
    inline = Marcher(crowd, plan)(o, d, t0, tmax, shadow=shadow)
    tabled = Marcher(crowd, plan.with_(tables=True))(o, d, t0, tmax, shadow=shadow)
    finite = np.isfinite(d[:, 0])
    assert (inline["obj"] >= 0).mean() > 0.3
    assert np.array_equal(inline["obj"], tabled["obj"])
    assert np.array_equal(inline["steps"], tabled["steps"])
    assert np.array_equal(inline["t"][finite], tabled["t"][finite])


def test_table_walk_is_the_inlined_hierarchy_nearest_first():
    """Every bounded object of massive_scene is a row: the walk goes over a hierarchy of
    the same cuts (leaves of 8, by boxes) nearest child first, so it gives the same
    image, steps and rays and evaluates fewer objects than the inlined code (with leaves
    of 3 it was under half; leaves of 8 evaluate more rows and visit fewer nodes, fewer
    instructions in all: compiler/tables.py TABLE_LEAF)."""
    from sdfc import api

    scene = load(str(seed_scene("massive_scene")), width=40, height=30)
    plan = decider.plan_layout(scene, layout="ray", tables=False, segments=False).with_(width=8)
    a = api.render_scene(scene, plan=plan, stats=True)
    b = api.render_scene(scene, plan=plan.with_(tables=True, segments=False), stats=True)
    assert b.plan.tables and not a.plan.tables
    assert np.array_equal(a.rgb, b.rgb)
    for k in ("steps", "exhausted", "rays_shadow", "rays_reflection"):
        assert a.stats[k] == b.stats[k], k
    assert b.stats["evals"] < a.stats["evals"]
    assert a.stats["nodes"] == 0 < b.stats["nodes"] < b.stats["packet_iters"] * 8


def test_identify_picks_the_first_object_in_kind_order():
    """Two coincident spheres and a box around the same hit: the inlined rule (first in
    kind order, then file order, within the threshold) holds whatever the rows' order."""
    text = ["material a { color (1, 0, 0) }", "material b { color (0, 1, 0) }",
            "camera { position (0, 0, 10) fov 40 }"]
    for i in range(10):
        text.append(f"sphere {{ radius 1 position ({(i - 5) * 0.5 if i else 0}, 0, 0) material {'ab'[i % 2]} }}")
    text.append("sphere { radius 1 position (0, 0, 0) material b }")
    scene = parse_string("\n".join(text) + "\n", "twins.sdf")
    o = np.array([[0.0, 0.0, 10.0]] * 3)
    d = np.array([[0.0, 0.0, -1.0], [0.02, 0.0, -1.0], [-0.3, 0.0, -1.0]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    plan = decider.plan_layout(scene, layout="ray", tables=False, segments=False)
    inline = Marcher(scene, plan)(o, d, 1e-5, 100.0)
    tabled = Marcher(scene, plan.with_(tables=True))(o, d, 1e-5, 100.0)
    assert inline["obj"][0] == 0  # the first of the coincident spheres
    assert np.array_equal(inline["obj"], tabled["obj"])


SCENES = ["example_scene0", "room_scene", "vec_box_scene", "vec_spheres_scene", "massive_scene"]


@pytest.mark.parametrize("name", SCENES)
@pytest.mark.parametrize("layout", ["ray", "mixed", "object"])
def test_paper_scenes_render_the_same_from_tables(name, layout, every_kind_tabled):
    from sdfc import api

    scene = load(str(seed_scene(name)), width=64, height=48)
    inline = api.render_scene(scene, mode=layout, tables=False, segments=False).rgb
    tabled = api.render_scene(scene, mode=layout, tables=True, segments=False)
    assert tabled.plan.tables
    assert np.array_equal(inline, tabled.rgb), (name, layout)


def test_tables_in_f64_stats_and_generic_builds(every_kind_tabled):
    from sdfc import api

    scene = load(str(seed_scene("vec_box_scene")), width=48, height=36)
    for opts in ({"precision": "f64"}, {}):
        sc = scene.with_settings(**opts)
        for extra in ({"stats": True}, {"specialize": False}):
            a = api.render_scene(sc, mode="ray", tables=False, segments=False, **extra)
            b = api.render_scene(sc, mode="ray", tables=True, segments=False, **extra)
            assert np.array_equal(a.rgb, b.rgb), (opts, extra)
            if extra.get("stats"):
                assert a.stats["steps"] == b.stats["steps"]  # (evals: the table plan packs 8 rays, not 16)


def _spheres(n: int) -> str:
    rng = np.random.default_rng(n)
    out = ["material m { color (1, 1, 1) }", "camera { position (0, 2, 20) fov 60 }",
           "light { position (0, 10, 10) emission (500, 500, 500) }", "plane { normal (0, 1, 0) material m }"]
    for _ in range(n):
        x, y, z = rng.uniform(-8, 8), rng.uniform(0, 4), rng.uniform(-8, 4)
        out.append(f"sphere {{ radius {rng.uniform(0.1, 0.5):.3f} position ({x:.3f}, {y:.3f}, {z:.3f}) material m }}")
    return "\n".join(out) + "\n"


def _code_lines(text: str) -> int:
    """IR lines other than comments and globals (a table is one line, however long)."""
    return sum(1 for line in text.splitlines() if line and not line.startswith((";", "@")))


def test_table_code_does_not_grow_with_the_scene():
    sizes = {}
    for n in (60, 600):
        scene = parse_string(_spheres(n), f"spheres{n}.sdf").with_settings(width=320, height=240)
        # skip_origin pinned: the decider turns it off past 64 objects, which changes code
        plan = pipeline.resolve_plan(pipeline.plan_for(scene, skip_origin=True, target="avx2"), runnable=False)
        assert plan.tables and plan.layout == "ray" and plan.width == 8
        ir = pipeline.build_ir(scene, plan)
        sizes[n] = _code_lines(ir.text)
        assert f"row {n - 1}: sphere" in ir.comments  # every row is named after its object (what `sdfc ir` prints first)
    assert sizes[60] == sizes[600]
    inline = pipeline.build_ir(parse_string(_spheres(60), "s.sdf"), pipeline.resolve_plan(
        pipeline.plan_for(parse_string(_spheres(60), "s.sdf"), tables=False), runnable=False))
    assert _code_lines(inline.text) > 4 * sizes[60]


def test_decider_tables_big_scenes_in_small_frames_only():
    massive = load(str(seed_scene("massive_scene")))
    plan = decider.plan_layout(massive, 320, 240)
    assert plan.tables and plan.layout == "ray" and plan.width == 8
    assert any(r.startswith("tables: 90 of 91 objects") for r in plan.reasons)
    off = decider.plan_layout(massive, 320, 240, tables=False, segments=False)
    assert not off.tables and off.layout == "mixed"
    assert decider.plan_layout(massive, 320, 240, layout="mixed").tables  # --mode keeps the tables
    forced = decider.plan_layout(massive, 640, 480, tables=True)  # --tables on: ray packets too
    assert forced.tables and forced.layout == "ray" and "--tables on" in " ".join(forced.reasons)
    assert not decider.plan_layout(massive, 640, 480, segments=False).tables
    assert decider.plan_layout(massive, 640, 480).tables  # segment culled: tables at any size
    for name in ("example_scene0", "room_scene", "vec_spheres_scene"):
        assert not decider.plan_layout(load(str(seed_scene(name))), 160, 120).tables, name
    assert "/t1" in plan.key() and "/t1" not in off.key()


NEW_KINDS = {
    "capsule": lambda r: f"a ({r(-0.8, 0):.3f}, 0, 0) b (0, {r(0.2, 0.9):.3f}, 0) radius {r(0.05, 0.3):.3f}",
    "cylinder": lambda r: f"radius {r(0.2, 0.8):.3f} height {r(0.2, 0.9):.3f}",
    "cone": lambda r: f"height {r(0.2, 0.9):.3f} bottom {r(0, 0.8):.3f} top {r(0.1, 0.5):.3f}",
    "roundbox": lambda r: f"extents ({r(0.4, 1):.3f}, {r(0.4, 1):.3f}, 0.5) radius {r(0.05, 0.3):.3f}",
    "ellipsoid": lambda r: f"radii ({r(0.2, 1):.3f}, {r(0.2, 1):.3f}, {r(0.2, 1):.3f})",
    "octahedron": lambda r: f"size {r(0.3, 1):.3f}",
    "hexprism": lambda r: f"radius {r(0.2, 0.8):.3f} height {r(0.1, 0.8):.3f}",
    "link": lambda r: f"length {r(0.1, 0.5):.3f} major {r(0.3, 0.6):.3f} minor {r(0.05, 0.2):.3f}",
}


def new_kinds_crowd(seed: int = 3) -> str:
    """Nine of each new kind, placed at random, every other one rotated, one per kind
    scaled in a group: every kind a table of plain, rotated and scaled rows."""
    rng = np.random.default_rng(seed)
    r = rng.uniform
    out = ["material m { color (1, 1, 1) }", "camera { position (0.5, 3, 14) fov 60 }"]

    def pos():
        return "({:.3f}, {:.3f}, {:.3f})".format(r(-6, 6), r(0, 4), r(-6, 3))

    for kind, params in NEW_KINDS.items():
        for i in range(9):
            rot = " rotation ({:.1f}, {:.1f}, {:.1f})".format(*r(-90, 90, 3)) if i % 2 else ""
            shape = f"{kind} {{ {params(r)} position {pos()}{rot} material m }}"
            out.append(f"group {{ scale 1.5 {shape} }}" if i == 4 else shape)
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("layout,width", WIDTHS)
def test_new_kinds_from_tables(layout, width):
    """The new kinds' rows: the table loops give the inlined distances bit for bit, and
    both match the numpy oracle; culling by their bounding balls changes nothing."""
    import reference_sdf
    scene = parse_string(new_kinds_crowd(), "new_kinds.sdf")
    pts = hard_points(scene, np.random.default_rng(width))
    inline = eval_kernel(scene, layout, width)(pts)
    tabled = eval_kernel(scene, layout, width, tables=8)(pts)
    unculled = eval_kernel(scene, layout, width, tables=8, cull=False)(pts)
    assert np.array_equal(inline, tabled), (layout, width, np.abs(inline - tabled).max())
    assert np.array_equal(tabled, unculled)
    want = reference_sdf.scene_distance(scene, pts)
    err = np.abs(inline - want) / (1.0 + np.abs(pts).max(axis=1) + np.abs(want))
    assert err.max() < 2e-6, float(err.max())
    from sdfc.compiler.objects import prepare_objects
    groups = {g.variant.name.split(".")[0] for g in
              tables.SceneTables(prepare_objects(scene), scene.camera.position, 8).groups}
    assert groups == set(NEW_KINDS), groups
