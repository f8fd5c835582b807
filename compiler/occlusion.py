"""sdfc_occlusion: ambient occlusion at hit points, from the scene's own distance.

Emitted only for a scene that asks for it (compiler/effects.py: ambient > 0 and a
material with ``ao`` > 0); shared by every layout, like the normal kernel, because its
points are independent: ``width`` points per vector, the object source's packet
distance (code objects inline under the bounding hierarchy, tables walked).

At each point p with unit normal n it samples the scene distance at
``h_k = radius * k / SAMPLES`` along the normal (k = 1 .. SAMPLES). Were the scene a
plane through p with normal n, the distance there would be exactly h_k; what is missing,
``max(0, h_k - d_k) / h_k`` (0 in the open, 1 where a surface touches the sample, up to
2 inside another solid: a 1-Lipschitz distance keeps d_k >= -h_k), is weighted by
``2^-(k-1)`` (near samples count most), normalized by the weights' sum and clamped to
[0, 1]: 0 for an open surface, 1 in a crease closed all around (or under a solid that
touches p). The kernel counts no evaluations (sdfc_points has no stats): ``--stats``
leaves its 5 distances per hit out. The runtime scales it by
the material's ``ao`` and the ambient term by ``1 - ao * occlusion`` (runtime/shade.c).
"""
from __future__ import annotations

from llvmlite import ir

from . import abi_types as T
from .abi_types import load_field, load_lanes, store_lanes
from .emit_ray import emit_scene_distance
from .lanes import Lanes
from .march import KernelConfig, to_f32, to_kernel_precision

#: Distance samples along the normal.
SAMPLES = 5
WEIGHTS = tuple(0.5 ** k for k in range(SAMPLES))


def emit_occlusion_kernel(module: ir.Module, source, cfg: KernelConfig, width: int, radius: float):
    fn = ir.Function(module, T.NORMAL_FN, name="sdfc_occlusion")
    pts = fn.args[0]
    pts.name = "points"
    entry = fn.append_basic_block("entry")
    b = ir.IRBuilder(entry)
    e = Lanes(b, width, cfg.precision)
    arr = {f: load_field(b, T.POINTS, T.POINTS_FIELDS, pts, f, T.PTR)
           for f in ("px", "py", "pz", "nx", "ny", "nz", "occ")}
    n = load_field(b, T.POINTS, T.POINTS_FIELDS, pts, "n", T.I32)
    loop = fn.append_basic_block("packet")
    exit_bb = fn.append_basic_block("exit")
    b.cbranch(b.icmp_signed(">", n, T.I32(0)), loop, exit_bb)
    b.position_at_end(loop)
    base = b.phi(T.I32, name="base")
    base.add_incoming(T.I32(0), entry)

    def lanes(f):
        return to_kernel_precision(e, b, load_lanes(b, arr[f], base, T.F32, width, name=f))

    p = tuple(lanes(f) for f in ("px", "py", "pz"))
    nrm = tuple(lanes(f) for f in ("nx", "ny", "nz"))
    occ = e.const(0.0)
    for k, w in enumerate(WEIGHTS):
        h = radius * (k + 1) / SAMPLES
        q = tuple(e.fma(h, nrm[i], p[i]) for i in range(3))
        d = emit_scene_distance(e, source, cfg, q)
        missing = e.max(e.sub(h, d), 0.0, name=f"ao.missing{k + 1}")
        occ = e.fma(missing, w / (h * sum(WEIGHTS)), occ, name=f"ao.sum{k + 1}")
    occ = e.min(occ, 1.0, name="ao")
    store_lanes(b, to_f32(e, b, e.const(occ), width), arr["occ"], base, T.F32)
    base_n = b.add(base, T.I32(width), name="base.next")
    base.add_incoming(base_n, b.block)
    b.cbranch(b.icmp_signed("<", base_n, n), loop, exit_bb)
    b.position_at_end(exit_bb)
    b.ret_void()
    return fn
