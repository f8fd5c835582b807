"""The march, shared by every layout: the loop that advances t, and the kernels around it.

A layout is a choice of three things: how many rays share a vector (the packet width),
how the scene distance at a point is emitted (``distance``), and how the hit object is
picked at the end (``identify``). The loop that advances t, the thresholds, the step
cap, the counters and the ABI loads and stores are the same code for all of them
(``emit_march_loop``, ``emit_march_kernel``), so a ray's t, step count and hit do not
depend on the layout that marched it.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from llvmlite import ir

from sdfc.runtime.abi import POINTS_GEOMETRY, RAYS_GEOMETRY

from . import abi_types as T
from .abi_types import load_field, load_lanes, store_lanes
from .lanes import (
    Lanes, any_lane, emit_if, int_const, int_lanes, lane_iota, mask_const, popcount, splat, stats_add,
)


@dataclass(frozen=True)
class KernelConfig:
    """What a march or shadow kernel needs to know beyond its objects (which come from
    the object source, compiler/sources.py)."""

    hit_epsilon: float
    max_steps: int
    precision: str = "f32"
    stats: bool = False
    cull: bool = True  # branch over bounding-hierarchy clusters (exact; compiler/bounds.py)
    #: How far a ray that starts exactly on a surface (t = 0, d = 0) looks along itself to
    #: tell leaving from entering (``_emit_leave_pass``); the scene's normal_epsilon, the
    #: length its distances are resolved at. 0: no such check (t = 0 rays hit at once).
    start_probe: float = 0.0
    #: A soft-shadow kernel (sdfc_soft_shadow): per-ray softness, penumbra tracking.
    soft: bool = False
    #: A march or hard-shadow kernel that reads each ray's origin object (sdfc_rays.origin:
    #: mirror and shadow rays have one) and hands it to the distance (``distance(...,
    #: origin=)``), which leaves that object out where it is convex (Plan.skip_origin;
    #: layouts.Layout.skips_origin).
    skip_origin: bool = False
    #: March and hard-shadow kernels leave out, per ray, the objects its segment cannot
    #: reach (Plan.segments; compiler/segments.py): the layout's ``prepare`` hook.
    segment_cull: bool = False
    #: Over-relaxed sphere tracing (Plan.relax; Keinert et al. 2014): steps of relax x d
    #: while the unbounding spheres of consecutive points overlap, back to plain steps for
    #: the rest of the ray at the first pair that does not. 0: plain steps. Only march and
    #: hard-shadow kernels: cones and soft shadows read their own step sequence.
    relax: float = 0.0
    #: With segment_cull: planes' values become exact distances along the ray
    #: (Plan.plane_steps; compiler/segments.py ``along``). Never with relax.
    plane_steps: bool = False


def to_kernel_precision(e: Lanes, b, value):
    """f32 ABI values (softness, cone_slope) into the kernel's precision."""
    if e.scalar == T.F32:
        return value
    return b.fpext(value, e.ty)


def to_f32(e: Lanes, b, value, width: int):
    if e.scalar == T.F32:
        return value
    ty = T.F32 if width == 1 else ir.VectorType(T.F32, width)
    return b.fptrunc(value, ty)


@dataclass
class MarchState:
    """A march (a packet of rays, or one ray) at loop entry or exit.

    ``active``: lanes still marching; ``hit``: lanes that met the threshold; ``it``:
    iterations done (an active lane has been active in every one of them, so it is
    also that lane's step count); ``steps``/``low`` exist in stats builds only.
    """

    t: ir.Value
    active: ir.Value
    hit: ir.Value
    it: ir.Value
    steps: ir.Value = None
    low: ir.Value = None
    pen: ir.Value = None  # soft shadows: min over the steps of d / (softness t), from 1
    # over-relaxation (KernelConfig.relax): the last step taken, |d| where it was taken
    # from, and the step factor (relax until the first failed step, then 1)
    step: ir.Value = None
    dprev: ir.Value = None
    omega: ir.Value = None


@dataclass
class RayLanes:
    """Origin, direction and tmax of the rays in a march, in the kernel's precision;
    for a soft-shadow march also each ray's softness and its occlusion threshold."""

    o: tuple
    d: tuple
    tmax: ir.Value
    soft: ir.Value = None
    soft_thr: ir.Value = None  # max(hit_epsilon, PENUMBRA_FLOOR * softness)
    origin: ir.Value = None  # i32 lanes: the object each ray is cast from, -1 for none (skip_origin)
    cull: object = None  # the layout's per-packet segment culling (compiler/segments.py)
    widen: object = None  # cones: their radius at tmax, by which every bound is widened
    live: object = None  # lanes that march at all (segment culling of rows skips the rest)
    #: The hit threshold: a float, or in the merged march/shadow body the kind's lanes
    #: (``Threshold``); None: the loop's cfg.hit_epsilon.
    eps: object = None
    threshold: object = None  # the Threshold the rays' kernel tests (segment culling's clearance reads it)


class Threshold:
    """A march body's hit threshold (a hit where d <= threshold t), from which its
    kernel's other constants are made (a shadow ray's shortened tmax, segment culling's
    clearance). A kernel of its own has one float. The body that serves as both
    sdfc_march and sdfc_shadow (``emit_march_kernel(..., shadow_cfg=)``) has both
    kernels' floats and its ``is_shadow`` argument: each constant is made from both, as
    its own kernel made it, and the kind's is selected where it is used, so a ray's
    every number is the one its kernel of its own computed."""

    def __init__(self, value: float, shadow: float = None, is_shadow=None):
        # value: the kernel's own threshold (in the merged body, the march's)
        self.value, self.shadow, self.is_shadow = value, shadow, is_shadow

    @property
    def merged(self) -> bool:
        return self.is_shadow is not None

    def lanes(self, e: Lanes, f=lambda x: x):
        """f(threshold): a float (then a constant of e's lanes where it is used), or the
        kind's constant, selected."""
        if not self.merged:
            return f(self.value)
        return e.b.select(self.is_shadow, e.const(f(self.shadow)), e.const(f(self.value)))


def low_lane_share(width: int) -> int:
    """A packet iteration is 'low' at <= 25% live lanes (the paper's Figure 4)."""
    return max(1, width // 4)


def any_active(e: Lanes, active):
    return any_lane(e.b, active, e.width)


def emit_march_loop(e: Lanes, cfg: KernelConfig, ray: RayLanes, start: MarchState, distance, stats,
                    keep_going=None, packets: bool = True, cone_slope=None) -> MarchState:
    """Sphere-trace from ``start`` while ``keep_going(e, active)`` holds and fewer than
    ``cfg.max_steps`` iterations are done; returns the state at exit.

    ``distance(e, p, active, stats)`` emits the scene distance at p (it may branch; it
    counts its own evaluations when ``stats`` is given). ``keep_going`` defaults to
    'any lane active'. Lanes still active at exit either ran out of steps or were
    stopped by ``keep_going`` (a mixed-layout hand-over), with ``it`` telling which.
    ``packets``: the lanes are a packet of rays (ray, mixed), so the lane histogram and
    the per-ray low-utilization flag are kept; object-layout lanes are rays in flight
    side by side, which the histogram does not describe.
    """
    b = e.b
    width = e.width
    keep_going = keep_going or any_active
    fn = b.function
    loop_bb = fn.append_basic_block("march")
    done_bb = fn.append_basic_block("march.done")
    pre_bb = b.block
    cap = T.I32(cfg.max_steps)
    # The lane state crosses the back edge as floats only: t, and lim, the bound t must
    # stay under (tmax while marching, -inf once hit, NaN for lanes that never ran).
    # active = t < lim. AVX2 has no mask registers; <W x i1> phis are legalized into
    # pack/unpack shuffles on every iteration, float phis are plain ymm registers.
    ninf, nan = e.const(float("-inf")), e.const(float("nan"))
    lim0 = b.select(start.active, ray.tmax, b.select(start.hit, ninf, nan), name="lim0")
    b.cbranch(b.and_(keep_going(e, start.active), b.icmp_signed("<", start.it, cap)), loop_bb, done_bb)

    b.position_at_end(loop_bb)
    ity = int_lanes(width)
    t = b.phi(e.ty, name="t")
    lim = b.phi(e.ty, name="lim")
    it = b.phi(T.I32, name="iter")
    steps = b.phi(ity, name="steps") if cfg.stats else None
    low = b.phi(e.mask_ty, name="low") if cfg.stats else None
    soft = ray.soft is not None
    pen = b.phi(e.ty, name="pen") if soft else None
    relax = relaxes(cfg, soft, cone_slope is not None)
    if relax:
        step = b.phi(e.ty, name="relax.step")
        dprev = b.phi(e.ty, name="relax.dprev")
        omega = b.phi(e.ty, name="relax.omega")
    active = e.lt(t, lim, name="active")
    p = tuple(e.fma(t, ray.d[i], ray.o[i]) for i in range(3))
    dist = distance(e, p, active, stats if cfg.stats else None, **_origin_of(ray))
    if cone_slope is not None:  # a cone of radius slope * t around the ray (sdfc_cone)
        dist = e.sub(dist, e.mul(t, cone_slope), name="dist.cone")
    eps = cfg.hit_epsilon if ray.eps is None else ray.eps
    close = e.le(dist, e.mul(t, ray.soft_thr if soft else eps), name="close")
    if relax:
        # This point's unbounding sphere (radius |d|) and the last one's (dprev) must
        # overlap, |d| + dprev >= step, for the relaxed step between them to have passed
        # over no surface; a point inside (d < 0) after a relaxed step overshot. Either
        # way the step fails: no hit is taken here, the ray goes back to (2 - relax) x
        # relax x dprev <= dprev past the last point, inside its sphere, and marches on
        # with plain steps.
        relaxed = e.lt(1.0, omega, name="relaxed")
        apart = e.lt(e.add(e.abs(dist), dprev), step)
        fail = b.and_(relaxed, b.or_(apart, e.lt(dist, 0.0)), name="relax.fail")
        close = b.and_(close, b.not_(fail), name="close.relaxed")
    pen_n = None
    if soft:
        # The penumbra estimate: the narrowest d / (softness t) seen along the ray. A
        # hard light (softness 0) never lowers it (d < 0 is a hit), so it marches and
        # stops exactly as in sdfc_shadow.
        st = e.mul(ray.soft, t, name="soft.t")
        lower = b.and_(b.and_(active, b.not_(close)), e.lt(dist, e.mul(pen, st)), name="pen.lower")
        pen_n = b.select(lower, e.div(dist, st), pen, name="pen.next")
    lim_n = b.select(b.and_(active, close), ninf, lim, name="lim.next")
    moves = b.and_(active, b.not_(close))
    if relax:
        # a relaxed step that would end past tmax is taken plain: the ray must not end
        # without a point of its own at or past the last stretch it has not cleared
        far = e.mul(dist, omega)
        far_ok = e.lt(e.add(t, far), ray.tmax)
        stride = b.select(fail, e.mul(step, e.sub(1.0, omega)), b.select(far_ok, far, dist), name="relax.stride")
        t_n = b.select(moves, e.add(t, stride), t, name="t.next")
        step_n = b.select(moves, stride, step, name="relax.step.next")
        dprev_n = b.select(moves, e.abs(dist), dprev, name="relax.dprev.next")
        omega_n = b.select(fail, e.const(1.0), omega, name="relax.omega.next")
    else:
        t_n = b.select(moves, e.add(t, dist), t, name="t.next")
    active_n = e.lt(t_n, lim_n, name="active.next")
    it_n = b.add(it, T.I32(1), name="iter.next")
    steps_n = low_n = None
    if cfg.stats:
        live = popcount(b, active, width)
        live64 = b.zext(live, T.I64)
        stats_add(b, stats, "steps", live64)
        stats_add(b, stats, "packet_iters", T.I64(1))
        if packets:
            stats_add(b, stats, "lanes", T.I64(1), lane_index=live)
        steps_n = b.add(steps, b.zext(active, ity))
        if packets and width > 1:
            is_low = b.icmp_unsigned("<=", live, T.I32(low_lane_share(width)))
            low_n = b.or_(low, b.and_(active, b.select(is_low, mask_const(e, True), mask_const(e, False))))
        else:
            low_n = low
    b.cbranch(b.and_(keep_going(e, active_n), b.icmp_signed("<", it_n, cap)), loop_bb, done_bb)
    end_bb = b.block

    relax_phis = ()
    if relax:
        s0, d0, w0 = relax_start(e, cfg, start)
        relax_phis = ((step, s0, step_n), (dprev, d0, dprev_n), (omega, w0, omega_n))
    for phi, first, nxt in ((t, start.t, t_n), (lim, lim0, lim_n), (it, start.it, it_n),
                            (steps, start.steps, steps_n), (low, start.low, low_n),
                            (pen, start.pen, pen_n)) + relax_phis:
        if phi is not None:
            phi.add_incoming(first, pre_bb)
            phi.add_incoming(nxt, end_bb)

    b.position_at_end(done_bb)

    def merge(name, ty, first, nxt):
        if first is None:
            return None
        ph = b.phi(ty, name=name)
        ph.add_incoming(first, pre_bb)
        ph.add_incoming(nxt, end_bb)
        return ph

    t_x = merge("t.exit", e.ty, start.t, t_n)
    lim_x = merge("lim.exit", e.ty, lim0, lim_n)
    it_x = merge("iter.exit", T.I32, start.it, it_n)
    steps_x = merge("steps.exit", ity, start.steps, steps_n)
    low_x = merge("low.exit", e.mask_ty, start.low, low_n)
    pen_x = merge("pen.exit", e.ty, start.pen, pen_n)
    relax_x = [merge(f"relax.{k}.exit", e.ty, first, nxt)
               for k, (_, first, nxt) in zip(("step", "dprev", "omega"), relax_phis)] or [None] * 3
    return MarchState(t=t_x, active=e.lt(t_x, lim_x, name="active.exit"),
                      hit=b.fcmp_ordered("==", lim_x, ninf, name="hit.exit"),
                      it=it_x, steps=steps_x, low=low_x, pen=pen_x,
                      step=relax_x[0], dprev=relax_x[1], omega=relax_x[2])


def relaxes(cfg: KernelConfig, soft: bool, cone: bool) -> bool:
    """Whether a march loop of ``cfg`` over-relaxes its steps (KernelConfig.relax)."""
    return cfg.relax > 1.0 and not soft and not cone


def relax_start(e: Lanes, cfg: KernelConfig, start: MarchState):
    """(step, dprev, omega) lanes a march starts with: the state's (a mixed hand-over's
    gathered rays), or no step yet and the plan's factor."""
    if start.omega is not None:
        return start.step, start.dprev, start.omega
    return e.const(0.0), e.const(0.0), e.const(cfg.relax)


class _Batch:
    """The arrays of one sdfc_rays batch, and loads of W consecutive rays from it."""

    def __init__(self, e: Lanes, rays, stats: bool, soft: bool = False):
        b = e.b
        self.e, self.b = e, b
        fields = ("ox", "oy", "oz", "dx", "dy", "dz", "t", "tmax", "obj", "origin") \
            + (("steps", "lowlane") if stats else ()) + (("softness", "vis") if soft else ())
        self.arrays = {f: load_field(b, T.RAYS, T.RAYS_FIELDS, rays, f, T.PTR) for f in fields}
        self.n = load_field(b, T.RAYS, T.RAYS_FIELDS, rays, "n", T.I32)

    def load(self, name, base):
        """Lanes of a field in the kernel's precision: the geometry arrays are of it
        (sdfc_rays in f32, sdfc_rays_f64 in f64), the others f32."""
        if name in RAYS_GEOMETRY:
            return load_lanes(self.b, self.arrays[name], base, self.e.scalar, self.e.width, name=name)
        v = load_lanes(self.b, self.arrays[name], base, T.F32, self.e.width, name=name)
        return to_kernel_precision(self.e, self.b, v)

    def live(self, base):
        """Lanes whose index is < n."""
        b, w = self.b, self.e.width
        if w == 1:
            return b.icmp_signed("<", base, self.n)
        idx = b.add(splat(b, base, w), lane_iota(w))
        return b.icmp_signed("<", idx, splat(b, self.n, w))


class _BatchLoop:
    """A kernel's loop over the packets of its sdfc_rays batch (``fn``'s first argument):
    the entry block (``before_loop(b)`` may add to it), the packet block with ``base``,
    the index of the packet's first ray, and ``close()``, the back edge and the return."""

    def __init__(self, fn, width: int, precision: str, stats: bool, soft: bool, before_loop=None):
        entry = fn.append_basic_block("entry")
        b = ir.IRBuilder(entry)
        self.e = Lanes(b, width, precision)
        self.batch = _Batch(self.e, fn.args[0], stats, soft)
        if before_loop is not None:
            before_loop(b)
        self.packet_bb = fn.append_basic_block("packet")
        self.exit_bb = fn.append_basic_block("exit")
        b.cbranch(b.icmp_signed(">", self.batch.n, T.I32(0)), self.packet_bb, self.exit_bb)
        b.position_at_end(self.packet_bb)
        self.base = b.phi(T.I32, name="base")
        self.base.add_incoming(T.I32(0), entry)

    def close(self):
        b = self.e.b
        base_n = b.add(self.base, T.I32(self.e.width), name="base.next")
        self.base.add_incoming(base_n, b.block)
        b.cbranch(b.icmp_signed("<", base_n, self.batch.n), self.packet_bb, self.exit_bb)
        b.position_at_end(self.exit_bb)
        b.ret_void()


#: A shadow ray stops this many occlusion thresholds (shadow_epsilon * t) short of its
#: light. Near its end the ray's occlusion band is shadow_epsilon * |L| wide, so a light
#: that sits exactly on a surface (or within that band of one) would otherwise be hidden
#: by that surface from every point that sees it; ending 4 bands early lets through
#: every ray that meets that surface within 75 degrees of its normal (docs/numerics.md).
SHADOW_END = 4.0

#: A soft shadow ray whose penumbra estimate d / (softness t) falls to this is occluded:
#: the ray stops there (its threshold is max(hit_epsilon, PENUMBRA_FLOOR * softness) * t)
#: and sees nothing, instead of marching on towards a visibility of at most 1/256
#: (smoothstep(1/256) ~ 5e-5), below one step of an 8-bit image.
PENUMBRA_FLOOR = 1.0 / 256.0


#: The cone kernel stops where distance - cone radius falls to this many hit thresholds
#: (hit_epsilon * t): then every ray of the cone stays farther than one threshold from
#: every surface over [t_start, the cone's t], so no step of its own march could have
#: stopped there, and starting it at the cone's t changes no hit.
CONE_MARGIN = 4.0


def emit_cone_kernel(module: ir.Module, cfg: KernelConfig, width: int, *, distance, prepare=None):
    """sdfc_cone: marches each ray with distance - rays->cone_slope * t (its cone's
    radius) and writes the t where that stopped (a hit of the cone, tmax, or the step
    cap); obj is -1. Counted like any march (the runtime books it as primary work)."""
    return emit_march_kernel(module, replace(cfg, hit_epsilon=cfg.hit_epsilon * CONE_MARGIN, skip_origin=False),
                             width, shadow=False, distance=distance, identify=None, cone=True, prepare=prepare)


def mergeable(march_cfg: KernelConfig, shadow_cfg: KernelConfig) -> bool:
    """Whether one body can serve as both sdfc_march and sdfc_shadow: the two configs
    differ in their threshold only, and neither kernel has a leave pass (a kernel of
    its own per kind) or soft shadows."""
    return (march_cfg.start_probe == 0.0 and not march_cfg.soft and not shadow_cfg.soft
            and replace(shadow_cfg, hit_epsilon=march_cfg.hit_epsilon) == march_cfg)


def _emit_kernel_entries(module: ir.Module, body, stats: bool) -> None:
    """sdfc_march and sdfc_shadow as calls of the merged ``body`` with their kind (and
    the counters only in a stats build: without, nothing reads them)."""
    for name, kind in (("sdfc_march", 0), ("sdfc_shadow", 1)):
        fn = ir.Function(module, T.MARCH_FN, name=name)
        rays, counters = fn.args
        rays.name, counters.name = "rays", "stats"
        b = ir.IRBuilder(fn.append_basic_block("entry"))
        b.call(body, [rays, counters if stats else ir.Constant(T.PTR, None), ir.IntType(1)(kind)], tail=True)
        b.ret_void()


def emit_march_kernel(module: ir.Module, cfg: KernelConfig, width: int, *, shadow: bool, distance,
                      identify=None, handover=None, keep_going=None, packets: bool = True,
                      cone: bool = False, prepare=None, shadow_cfg: KernelConfig = None):
    """sdfc_march (first hit, identified) or sdfc_shadow (any hit, early exit), marching
    packets of ``width`` consecutive rays of the batch.

    ``identify(e, p, t)`` gives the hit object per lane; ``handover(e, ray, state,
    stats)`` finishes lanes a ``keep_going`` exit left active (mixed layout) and
    returns the state as if they had been marched in the packet. Lanes still active
    after that ran out of steps: they count as exhausted and are identified on their
    nearest object (march) or count as unoccluded (shadow). ``prepare(e, ray)``: the
    layout's per-packet segment culling (compiler/segments.py), computed before the
    loop and handed to ``distance`` as ``cull=``.

    ``shadow_cfg`` (with ``shadow`` False; ``mergeable``): one body, ``sdfc_march.any``,
    serves as both kernels, sdfc_march and sdfc_shadow calling it with their kind; the
    code the two kernels had in common (the march loop and the scene distance in it,
    all but the threshold: ``Threshold``) is emitted and compiled once instead of twice.
    A shadow ray gets the very numbers its kernel of its own gave it.
    """
    soft = shadow and cfg.soft
    merged = shadow_cfg is not None
    assert not merged or (not shadow and not cone and handover is None and mergeable(cfg, shadow_cfg))
    name = "sdfc_cone" if cone else "sdfc_soft_shadow" if soft else "sdfc_shadow" if shadow else "sdfc_march"
    if merged:
        fn = ir.Function(module, T.MARCH_BODY_FN, name="sdfc_march.any")
        fn.linkage = "internal"
        fn.attributes.add("noinline")
        rays, stats, is_shadow = fn.args
        is_shadow.name = "is_shadow"
        threshold = Threshold(cfg.hit_epsilon, shadow_cfg.hit_epsilon, is_shadow)
        _emit_kernel_entries(module, fn, cfg.stats)
    else:
        fn = ir.Function(module, T.MARCH_FN, name=name)
        rays, stats = fn.args
        threshold = Threshold(cfg.hit_epsilon)
    rays.name, stats.name = "rays", "stats"

    def before_loop(b):
        if cfg.start_probe > 0.0:
            b.call(_emit_leave_pass(module, cfg, width, name, shadow, distance), [rays, stats])

    loop = _BatchLoop(fn, width, cfg.precision, cfg.stats, soft, before_loop)
    e, b, batch, base = loop.e, loop.e.b, loop.batch, loop.base
    ray, t0, active0 = _packet_start(e, cfg, batch, base, shadow, threshold)
    ray.eps = threshold.lanes(e)  # before the loop: a select per packet, not per step
    slope = None
    if cone:
        slope = load_field(b, T.RAYS, T.RAYS_FIELDS, rays, "cone_slope", T.F32)
        slope = slope if e.scalar == T.F32 else b.fpext(slope, e.scalar)  # a scalar: then splat
        slope = splat(b, slope, width) if width > 1 else slope
    if prepare is not None:
        if cone:
            ray.widen = e.mul(slope, ray.tmax, name="cone.reach")  # the cone's radius at tmax
        ray.live = active0
        ray.cull = prepare(e, ray)
    if soft:
        s = batch.load("softness", base)
        ray.soft = s
        ray.soft_thr = e.max(e.mul(s, PENUMBRA_FLOOR), e.const(cfg.hit_epsilon), name="soft.thr")
    false_m = mask_const(e, False)
    start = MarchState(t0, active0, false_m, T.I32(0),
                       int_const(width, 0) if cfg.stats else None, false_m if cfg.stats else None,
                       e.const(1.0) if soft else None)
    end = emit_march_loop(e, cfg, ray, start, distance, stats, keep_going, packets and width > 1, slope)
    if handover is not None:
        end = handover(e, ray, end, stats if cfg.stats else None)
    exhausted = end.active
    if cfg.stats:
        stats_add(b, stats, "exhausted", b.zext(popcount(b, exhausted, width), T.I64))
        store_lanes(b, end.steps, batch.arrays["steps"], base, T.I32)
        lty = T.I8 if width == 1 else ir.VectorType(T.I8, width)
        store_lanes(b, b.zext(end.low, lty), batch.arrays["lowlane"], base, T.I8)
    minus1 = int_const(width, -1)
    if soft:
        # visibility: 0 where occluded, else smoothstep of the clamped penumbra estimate
        # (a ray that ran out of steps counts as unoccluded, as in sdfc_shadow).
        k = e.min(e.max(end.pen, e.const(0.0)), e.const(1.0), name="pen.clamped")
        smooth = e.mul(e.mul(k, k), e.sub(e.const(3.0), e.mul(k, 2.0)), name="pen.smooth")
        vis = b.select(end.hit, e.const(0.0), smooth, name="visibility")
        store_lanes(b, to_f32(e, b, vis, width), batch.arrays["vis"], base, T.F32)

    def occluders(_):
        obj = b.select(end.hit, int_const(width, 0), minus1, name="occluder")
        store_lanes(b, obj, batch.arrays["obj"], base, T.I32)
        return []

    def first_hits(_):
        found = b.or_(end.hit, exhausted, name="found")
        obj = _emit_identify_found(e, ray, end.t, found, identify, minus1)
        store_lanes(b, end.t, batch.arrays["t"], base, e.scalar)
        store_lanes(b, obj, batch.arrays["obj"], base, T.I32)
        return []

    if merged:
        emit_if(b, is_shadow, [], occluders, "end.shadow")
        emit_if(b, b.not_(is_shadow), [], first_hits, "end.march")
    else:
        (occluders if shadow else first_hits)([])
    loop.close()
    return fn


def _origin_of(ray: RayLanes) -> dict:
    """The keywords a distance takes a ray's origin object and its segment culling by,
    when the kernel has them."""
    out = {} if ray.origin is None else {"origin": ray.origin}
    if ray.cull is not None:
        out["cull"] = ray.cull
    return out


def _load_origin(e: Lanes, batch: "_Batch", base):
    """sdfc_rays.origin lanes at ``base``; -1 on every lane when the pointer is NULL."""
    b, w = e.b, e.width
    ptr = batch.arrays["origin"]
    given = b.icmp_unsigned("!=", ptr, ir.Constant(ptr.type, None), name="origin.given")
    return emit_if(b, given, [int_const(w, -1)],
                   lambda vals: [load_lanes(b, ptr, base, T.I32, w, name="origin")], "origin")[0]


def _packet_start(e: Lanes, cfg: KernelConfig, batch: "_Batch", base, shadow: bool, threshold: Threshold = None):
    """The rays of the packet at ``base``: their lanes, start t and which of them march
    (live, t < tmax and finite), the same in the kernel and in its leave pass. A shadow
    ray ends SHADOW_END thresholds short of its light; in the merged body, where the
    kind is a shadow (``threshold``)."""
    b = e.b
    threshold = threshold or Threshold(cfg.hit_epsilon)
    tmax = batch.load("tmax", base)
    if shadow or threshold.merged:
        eps = threshold.shadow if threshold.merged else threshold.value
        short = e.mul(tmax, 1.0 - SHADOW_END * eps, name="tmax.short")
        tmax = b.select(threshold.is_shadow, short, tmax, name="tmax.kind") if threshold.merged else short
    ray = RayLanes(tuple(batch.load(f, base) for f in ("ox", "oy", "oz")),
                   tuple(batch.load(f, base) for f in ("dx", "dy", "dz")), tmax, threshold=threshold)
    t0 = batch.load("t", base)
    # A ray with a NaN or infinite origin or direction is a miss from the start, in
    # every layout: its distances are NaN, and what culling or min() makes of a NaN
    # depends on which objects are code and which are culled (x - x is NaN exactly
    # when x is not finite).
    total = ray.o[0]
    for v in ray.o[1:] + ray.d:
        total = e.add(total, v)
    finite = b.fcmp_ordered("==", e.sub(total, total), e.const(0.0), name="finite")
    active0 = b.and_(b.and_(batch.live(base), e.lt(t0, ray.tmax)), finite, name="active0")
    if cfg.skip_origin and not cfg.soft:
        ray.origin = _load_origin(e, batch, base)
    return ray, t0, active0


def _emit_leave_pass(module: ir.Module, cfg: KernelConfig, width: int, kernel: str, shadow: bool, distance):
    """``{kernel}.leave``: the rays of the batch born exactly on a surface (t = 0 and
    d = 0, where the hit test d <= epsilon t holds whatever the direction) that leave
    it (the distance ``cfg.start_probe`` along the ray is > 0) get start t = the probe,
    written to rays->t before the kernel marches; one that enters it, or starts inside
    (d < 0), keeps t = 0 and is a hit there, as before.

    Built only where a ray can start at t = 0 (``cfg.start_probe`` > 0: t_start or
    shadow_t_start 0, or a generic build; compiler/codegen.KernelInputs.start_probe).
    A function of its own, called once per batch: inlined in the kernel's packet loop,
    its two distance evaluations (never run in an ordinary render) cost the march loop
    registers, 1.06M of easy_scene's 21.8M march instructions (callgrind, 160x120);
    here a packet with no ray at t = 0 costs a load of t, one compare and a branch."""
    fn = ir.Function(module, T.MARCH_FN, name=f"{kernel}.leave")
    fn.linkage = "internal"
    fn.attributes.add("noinline")
    loop = _BatchLoop(fn, width, cfg.precision, False, False)
    e, b, batch, base = loop.e, loop.e.b, loop.batch, loop.base

    def check(vals):
        ray, t0, active0 = _packet_start(e, cfg, batch, base, shadow)
        zero = b.and_(active0, b.fcmp_ordered("==", t0, e.const(0.0)), name="at.zero")
        emit_if(b, any_active(e, zero), [], lambda v: probe(ray, t0, zero), "start.probe")
        return []

    def probe(ray, t0, zero):
        d0 = distance(e, ray.o, zero, None, **_origin_of(ray))
        h = e.const(cfg.start_probe)
        p1 = tuple(e.fma(h, ray.d[i], ray.o[i]) for i in range(3))
        d1 = distance(e, p1, zero, None, **_origin_of(ray))
        on = b.fcmp_ordered("==", e.const(d0), e.const(0.0))
        leaves = b.and_(b.and_(zero, on), b.fcmp_ordered(">", e.const(d1), e.const(0.0)), name="leaves")
        t_probe = b.select(leaves, h, t0, name="t0.probe")
        store_lanes(b, t_probe, batch.arrays["t"], base, e.scalar)
        return []

    # Only t is read first: a packet with no lane at t = 0 (padding lanes have t = 0, so
    # a batch's last packet may) costs one load, compare and branch.
    t_in = batch.load("t", base)
    emit_if(b, any_active(e, b.fcmp_ordered("==", t_in, e.const(0.0))), [], check, "start.zero")
    loop.close()
    return fn


def _emit_identify_found(e: Lanes, ray: RayLanes, t, found, identify, minus1):
    """Object per lane where ``found``, else -1; the identify step runs only when some
    lane found something (a packet of misses costs no distance evaluation)."""
    b = e.b
    if identify is None:
        return minus1

    def identified(vals):
        pf = tuple(e.fma(t, ray.d[i], ray.o[i]) for i in range(3))
        return [b.select(found, identify(e, pf, t), vals[0], name="obj")]

    return emit_if(b, any_active(e, found), [minus1], identified, "identify")[0]


def emit_points_map(module: ir.Module, name: str, width: int, precision: str, inputs, output: str, body):
    """An sdfc_points kernel that maps ``width`` points at a time (lanes past n read and
    write padding): the geometry arrays named by ``inputs`` (of the kernel's precision:
    sdfc_points, or sdfc_points_f64) are loaded as lanes, ``body(e, lanes)`` (lanes:
    name -> value) gives one value per lane, stored to the array ``output`` (f32 unless
    it is a geometry array)."""
    fn = ir.Function(module, T.NORMAL_FN, name=name)
    pts = fn.args[0]
    pts.name = "points"
    entry = fn.append_basic_block("entry")
    b = ir.IRBuilder(entry)
    e = Lanes(b, width, precision)
    arr = {f: load_field(b, T.POINTS, T.POINTS_FIELDS, pts, f, T.PTR) for f in (*inputs, output)}
    n = load_field(b, T.POINTS, T.POINTS_FIELDS, pts, "n", T.I32)
    loop = fn.append_basic_block("packet")
    exit_bb = fn.append_basic_block("exit")
    b.cbranch(b.icmp_signed(">", n, T.I32(0)), loop, exit_bb)
    b.position_at_end(loop)
    base = b.phi(T.I32, name="base")
    base.add_incoming(T.I32(0), entry)
    lanes = {f: load_lanes(b, arr[f], base, e.scalar, width, name=f) for f in inputs}
    value = e.const(body(e, lanes))
    if output in POINTS_GEOMETRY:
        store_lanes(b, value, arr[output], base, e.scalar)
    else:
        store_lanes(b, to_f32(e, b, value, width), arr[output], base, T.F32)
    base_n = b.add(base, T.I32(width), name="base.next")
    base.add_incoming(base_n, b.block)
    b.cbranch(b.icmp_signed("<", base_n, n), loop, exit_bb)
    b.position_at_end(exit_bb)
    b.ret_void()
    return fn


def emit_points_kernel(module: ir.Module, name: str, width: int, precision: str, distance):
    """Testing aid: ``distance(e, p)`` at each point of an sdfc_points batch, written to nx."""
    return emit_points_map(module, name, width, precision, ("px", "py", "pz"), "nx",
                           lambda e, v: distance(e, (v["px"], v["py"], v["pz"])))
