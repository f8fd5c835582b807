"""``sdfc import`` of randomly rotated shapes of every kind: the exported script's
rotation angles must give back each object's matrix bit for bit (language/export.py's
``_rotation``), whatever the angles (long decimals, beyond a turn, near the gimbal
angles +-90, where the paper's degree factor makes cos b tiny but not 0)."""
from __future__ import annotations

import json

from hypothesis import HealthCheck, example, given, settings, strategies as st

from sdfc.language import parse_string, scene_difference, to_sdf
from sdfc.language.paper_json import load_paper_json

KIND_PARAMS = {
    "sphere": {"radius": 0.5},
    "plane": {"normal": {"x": 0, "y": 1, "z": 0}},
    "box": {"extents": {"x": 0.5, "y": 0.3, "z": 0.2}},
    "boxframe": {"extents": {"x": 0.5, "y": 0.4, "z": 0.3}, "thickness": 0.05},
    "torus": {"r1": 0.5, "r2": 0.1},
}

special = st.sampled_from([0.0, 90.0, -90.0, 180.0, 270.0, -270.0, 360.0, 45.0, 89.999999, 1e-7])
# Angles of at least 1e-9 degrees (or 0): a smaller one turns the matrix by less than
# its own rounding in some entries, and no angle search can name it (docs/numerics.md).
angle = st.one_of(
    st.floats(-720.0, 720.0, allow_nan=False).filter(lambda a: a == 0.0 or abs(a) >= 1e-9),
    special,
    st.builds(lambda a, k: round(a, k), st.floats(-400.0, 400.0, allow_nan=False), st.integers(0, 8)),
)
rotation = st.tuples(angle, angle, angle)
shape = st.tuples(st.sampled_from(sorted(KIND_PARAMS)), rotation)


def _scene_json(shapes) -> str:
    objs = []
    for i, (kind, (rx, ry, rz)) in enumerate(shapes):
        objs.append({"kind": kind, "position": {"x": i, "y": 0.5, "z": -i},
                     "rotation": {"x": rx, "y": ry, "z": rz},
                     "color": {"x": 0.5, "y": 0.5, "z": 0.5}, "reflection": 0.0, "shininess": 10,
                     "params": KIND_PARAMS[kind]})
    return json.dumps({"camera": {"fov": 60, "position": {"x": 0, "y": 1, "z": 5},
                                  "rotation": {"x": 0, "y": 0, "z": 0}},
                       "pointlights": [{"position": {"x": 0, "y": 5, "z": 0},
                                        "emission": {"x": 100, "y": 100, "z": 100}}],
                       "objects": objs})


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(shape, min_size=1, max_size=5))
# A small angle whose own float has more digits than any rounding tried (CI, stop 22).
@example(shapes=[("box", (0.0, 130.0, 5.960464477539063e-08))])
def test_import_round_trips_random_rotations_exactly(tmp_path, shapes):
    path = tmp_path / "rotated.json"
    path.write_text(_scene_json(shapes))
    scene = load_paper_json(str(path))
    back = parse_string(to_sdf(scene), "rotated.sdf")
    assert scene_difference(scene, back) is None


def test_gimbal_angles_round_trip():
    """The case the paper's two big scenes hit: b = 90 with a and c both set."""
    from sdfc.language.export import _rotation
    from sdfc.language.model import object_matrix

    for r in ((30.0, 90.0, 45.0), (-12.5, -90.0, 170.25), (0.357, 180.0, 30.2), (500.3, 379.8, -352.7)):
        q = object_matrix(r)
        assert object_matrix(_rotation(q)) == q
