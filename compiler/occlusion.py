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

from .emit_ray import emit_scene_distance
from .march import KernelConfig, emit_points_map

#: Distance samples along the normal.
SAMPLES = 5
WEIGHTS = tuple(0.5 ** k for k in range(SAMPLES))


def emit_occlusion_kernel(module: ir.Module, source, cfg: KernelConfig, width: int, radius: float):
    def occlusion(e, v):
        p = (v["px"], v["py"], v["pz"])
        nrm = (v["nx"], v["ny"], v["nz"])
        occ = e.const(0.0)
        for k, w in enumerate(WEIGHTS):
            h = radius * (k + 1) / SAMPLES
            q = tuple(e.fma(h, nrm[i], p[i]) for i in range(3))
            d = emit_scene_distance(e, source, cfg, q)
            missing = e.max(e.sub(h, d), 0.0, name=f"ao.missing{k + 1}")
            occ = e.fma(missing, w / (h * sum(WEIGHTS)), occ, name=f"ao.sum{k + 1}")
        return e.min(occ, 1.0, name="ao")

    return emit_points_map(module, "sdfc_occlusion", width, cfg.precision,
                           ("px", "py", "pz", "nx", "ny", "nz"), "occ", occlusion)
