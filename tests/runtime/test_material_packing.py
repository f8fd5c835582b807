"""The runtime's per-object material array (runtime/library.py ``_pack_materials``): each
distinct material packed once, the array reused by the next render of the same spec
while its materials are the same tuple, and packed again when they are replaced."""
from __future__ import annotations

import ctypes as C

import numpy as np

from sdfc.compiler import pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import parse_string
from sdfc.runtime import abi
from sdfc.runtime.library import Runtime, _pack_materials

SCENE = """
render { width 24 height 18 samples 1 }
camera { position (0, 1, 6) fov 50 }
light { position (2, 6, 4) emission (900, 900, 900) }
material red { color (0.9, 0.1, 0.1) reflection 0.25 shininess 12 }
material grey { color (0.5, 0.5, 0.5) ao 0.5 }
plane { normal (0, 1, 0) material grey }
sphere { radius 0.8 position (0, 0.8, 0) material red }
sphere { radius 0.3 position (1.4, 0.3, 0) material red }
"""


def test_packed_fields_are_the_materials_fields():
    mats = (((0.9, 0.1, 0.1), 0.75, 0.25, 12.0, 0.0), ((0.5, 0.5, 0.5), 1.0, 0.0, 20.0, 0.5),
            ([0.2, 0.3, 0.4], 1, 0, 5))  # a list colour (unhashable), ao left out
    arr = _pack_materials(mats + mats[:1])
    assert len(arr) == 4 and C.sizeof(arr) == 4 * C.sizeof(abi.Material)
    for slot, (color, kd, ks, ns, *ao) in zip(arr, mats + mats[:1]):
        assert list(slot.color) == [float(np.float32(c)) for c in color]
        assert (slot.kd, slot.ks, slot.ns) == tuple(float(np.float32(x)) for x in (kd, ks, ns))
        assert slot.ao == float(np.float32(ao[0] if ao else 0.0))
    assert len(_pack_materials(())) == 1  # the runtime is never handed a NULL array


def test_a_spec_reuses_its_array_until_its_materials_change():
    scene = parse_string(SCENE, "mats.sdf")
    cs = pipeline.compile_scene(scene, pipeline.plan_for(scene))
    spec = frame_spec(cs, 24, 18)
    rt = Runtime.load()
    first = np.array(rt.render(spec, threads=1).rgb)
    packed = spec._packed
    assert packed is not None and packed[0] is spec.materials
    again = np.array(rt.render(spec, threads=1).rgb)
    assert spec._packed is packed and np.array_equal(first, again)
    spec.materials = tuple(((0.1, 0.9, 0.1),) + m[1:] if i > 0 else m for i, m in enumerate(spec.materials))
    green = np.array(rt.render(spec, threads=1).rgb)
    assert spec._packed is not packed
    assert green[..., 1].sum() > first[..., 1].sum() and green[..., 0].sum() < first[..., 0].sum()
