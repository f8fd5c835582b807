"""--stats counters on scenes small enough to count by hand, in every layout.

One pixel, one sample, one sphere straight ahead of the ray: the march takes two steps
(t = 1e-5 leaves 4.99999 to the surface; the second step lands on it), each evaluating
the one object; no light, no mirror, so no other rays.
"""
import math

import pytest

from sdfc import api
from sdfc.compiler.layouts import NAMES as LAYOUTS
from sdfc.language import parse_string

DEG = 0.0174532925199


def one_sphere(extra: str = "", reflection: float = 0.0, objects: str = "") -> str:
    # the only ray: pixel (0, 0), sample offset (0, 0): d = normalize(-a, a, -1), a = tan(30 deg)
    a = math.tan(60 * 0.5 * DEG)
    n = math.sqrt(2 * a * a + 1)
    c = tuple(6.0 * v / n for v in (-a, a, -1.0))
    return (f"material m {{ color (1, 1, 1) reflection {reflection} shininess 10 }}\n"
            "camera { position (0, 0, 0) fov 60 }\n"
            "render { width 1 height 1 samples 1 }\n"
            f"sphere {{ radius 1 position ({c[0]:.9f}, {c[1]:.9f}, {c[2]:.9f}) material m }}\n"
            + objects + extra)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_one_ray_two_steps(layout):
    scene = parse_string(one_sphere(), "one.sdf")
    st = api.render_scene(scene, mode=layout, stats=True).stats
    assert (st["rays_primary"], st["rays_shadow"], st["rays_reflection"]) == (1, 0, 0)
    assert st["steps"] == 2
    assert st["evals"] == 2  # one object per step
    assert st["exhausted"] == 0
    assert st["packet_iters"] == 2
    if layout == "ray":
        assert st["lanes"][1] == 2 and sum(st["lanes"]) == 2
    else:  # mixed: one live lane is below the hand-over threshold from the start
        assert sum(st["lanes"]) == 0


@pytest.mark.parametrize("layout", LAYOUTS)
def test_evals_count_objects_actually_evaluated(layout):
    # a second sphere far off the ray's path: with two objects the hierarchy culls
    # nothing, and segment culling leaves the far one out before the march
    scene = parse_string(one_sphere(objects="sphere { radius 0.5 position (30, 0, 0) material m }\n"), "two.sdf")
    st = api.render_scene(scene, mode=layout, stats=True, segments=False).stats
    assert st["steps"] == 2 and st["evals"] == 4
    st = api.render_scene(scene, mode=layout, stats=True).stats
    assert st["steps"] == 2 and st["evals"] == 2


@pytest.mark.parametrize("layout", LAYOUTS)
def test_shadow_and_reflection_rays_are_counted(layout):
    scene = parse_string(one_sphere("light { position (0, 0, 0) emission (100, 100, 100) }\n", reflection=0.5),
                         "lit.sdf")
    res = api.render_scene(scene, mode=layout, stats=True)
    st = res.stats
    # the light sits at the camera: the hit point sees it; the mirror ray leaves the sphere
    # and misses, so it makes no further rays
    assert (st["rays_primary"], st["rays_shadow"], st["rays_reflection"]) == (1, 1, 1)
    assert st["steps"] > 2
    # by ray kind: the runtime splits the kernels' totals around each call
    primary, shadow, reflection = st["kind_steps"]
    assert primary == 2 and shadow >= 1 and reflection >= 1
    assert sum(st["kind_steps"]) == st["steps"] and sum(st["kind_evals"]) == st["evals"]
    assert st["kind_evals"][0] == 2
    assert st["trace_ns"] >= sum(st["kind_ns"])


@pytest.mark.parametrize("layout", LAYOUTS)
def test_kind_counters_of_a_scene_without_secondary_rays(layout):
    st = api.render_scene(parse_string(one_sphere(), "one.sdf"), mode=layout, stats=True).stats
    assert st["kind_steps"] == [2, 0, 0] and st["kind_evals"] == [2, 0, 0]
    assert st["kind_ns"][1] == st["kind_ns"][2] == 0


def test_stats_report_has_a_line_per_ray_kind():
    import io

    from sdfc.cli.report import print_stats

    res = api.render_scene(parse_string(one_sphere("light { position (0, 0, 0) emission (100, 100, 100) }\n",
                                                   reflection=0.5), "lit.sdf"), stats=True)
    text = io.StringIO()
    print_stats(res.stats, res.plan, file=text)
    rows = {line.split()[0]: line.split() for line in text.getvalue().splitlines() if line.startswith("  ")}
    assert rows["primary"][1:3] == ["1", "2"] and rows["primary"][3] == "2.00"
    assert rows["shadow"][1] == "1" and rows["reflection"][1] == "1"
    assert rows["shading"][-1].endswith(")")


@pytest.mark.parametrize("layout", LAYOUTS)
def test_step_cap_counts_exhausted(layout):
    scene = parse_string(one_sphere().replace("samples 1", "samples 1 max_steps 1"), "cap.sdf")
    res = api.render_scene(scene, mode=layout, stats=True)
    assert res.stats["steps"] == 1 and res.stats["exhausted"] == 1
    assert res.steps[0, 0] == 1


def test_counting_costs_nothing_when_off():
    """Counters are compiled in only when asked for: without them no instruction touches
    the stats argument, or the per-ray steps and lowlane arrays."""
    from sdfc.compiler import pipeline, decider

    scene = parse_string(one_sphere("light { position (0, 0, 0) emission (100, 100, 100) }\n"), "one.sdf")
    for layout in LAYOUTS:
        plan = pipeline.resolve_plan(decider.plan_layout(scene, layout=layout), runnable=False)
        off = pipeline.build_ir(scene, plan).text.splitlines()
        on = pipeline.build_ir(scene, plan.with_(stats=True)).text.splitlines()
        uses = [line for line in off if '%"stats"' in line and not line.startswith("define")]
        assert uses == [], (layout, uses[:3])
        assert not any('"steps.pp"' in line or '"lowlane.pp"' in line for line in off), layout
        assert any('%"stats"' in line and not line.startswith("define") for line in on), layout


def test_nodes_count_the_table_walks_visits():
    """The one ray again, with 24 more spheres in a far cluster, all table rows (tables
    on): the surface-area cut puts the target sphere in a leaf of its own beside the
    cluster's subtree. Each of the two steps visits the root and the target's leaf, never
    the cluster's side (its box is farther than the target sphere), and evaluates one
    row; inlined, no table walk counts anything. With segment culling the ray's segment
    meets the target's leaf alone: each step tests that one listed leaf."""
    far = "".join(f"sphere {{ radius 0.2 position ({30 + i % 6 * 0.5}, {i // 6 * 0.5}, -10) material m }}\n"
                  for i in range(24))
    scene = parse_string(one_sphere(objects=far), "far.sdf")
    tabled = api.render_scene(scene, mode="ray", stats=True, tables=True, segments=False).stats
    inline = api.render_scene(scene, mode="ray", stats=True, tables=False, segments=False).stats
    assert tabled["steps"] == inline["steps"] == 2
    assert inline["nodes"] == 0
    assert tabled["nodes"] == 2 * 2  # per step: the root and the target's leaf
    assert tabled["evals"] == inline["evals"] == 2
    culled = api.render_scene(scene, mode="ray", stats=True, tables=True).stats
    assert culled["steps"] == 2 and culled["evals"] == 2
    assert culled["nodes"] == 2  # per step: the one leaf listed
