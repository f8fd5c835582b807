"""Human-readable reports of render counters (``--stats``, ``--heatmap``), shared by the commands.

What the counters mean in every layout (march.emit_march_loop counts them all):
steps are march iterations summed over rays of every kind; evaluations are (ray, object)
distance evaluations actually computed, so culled clusters and packs do not count and
a pack counts its real objects, not its padding; packet iterations are iterations of a
vector loop (ray and mixed: a packet of W rays; object and scalar: one ray). The lane
histogram (the paper's Table 1) is kept by packets only; a mixed render's packet
iterations beyond the histogram are its handed-over rays' one-ray iterations.
"""
from __future__ import annotations

import numpy as np


def lane_shares(stats: dict, width: int):
    """(share of packet iterations with k live lanes for k = 1..W, mean live share)."""
    lanes = stats["lanes"][: width + 1]
    total = sum(lanes[1:])
    if not total:
        return [], 0.0
    shares = [lanes[k] / total for k in range(1, width + 1)]
    return shares, sum(k * lanes[k] for k in range(1, width + 1)) / (width * total)


def kind_rows(stats: dict):
    """Per ray kind: (name, rays, steps, evaluations, share of the tracing time spent in
    that kind's kernels). The runtime splits the kernels' counters around each call."""
    from sdfc.runtime.abi import KIND_NAMES

    trace = stats.get("trace_ns", 0)
    rows = []
    for k, name in enumerate(KIND_NAMES):
        rows.append((name, stats[f"rays_{name}"], stats["kind_steps"][k], stats["kind_evals"][k],
                     stats["kind_ns"][k] / trace if trace else 0.0))
    return rows


def kind_lines(stats: dict):
    """The by-kind table of ``--stats``: steps per ray and evaluations per step per kind,
    and each kind's share of the time spent tracing tiles (the rest: camera, normals,
    shading, the runtime's bookkeeping)."""
    rows = kind_rows(stats)
    lines = ["by ray kind        rays          steps  steps/ray    evaluations  evals/step  time share"]
    for name, rays, steps, evals, share in rows:
        lines.append(f"  {name:<10} {rays:>12,d} {steps:>14,d} {steps / max(rays, 1):>10.2f} "
                     f"{evals:>14,d} {evals / max(steps, 1):>11.2f} {share:>10.1%}")
    rest = 1.0 - sum(r[4] for r in rows) if stats.get("trace_ns") else 0.0
    lines.append(f"  {'shading':<10} {'':>12} {'':>14} {'':>10} {'':>14} {'':>11} {rest:>10.1%}"
                 "  (camera, normals, shading: outside the march kernels)")
    return lines


def print_stats(stats: dict, plan, file=None) -> None:
    out = lambda text: print(text, file=file)  # noqa: E731
    rays = stats["rays_primary"] + stats["rays_shadow"] + stats["rays_reflection"]
    steps = stats["steps"]
    out(f"rays        {rays:>14,d}  (primary {stats['rays_primary']:,d}, shadow {stats['rays_shadow']:,d}, "
        f"reflection {stats['rays_reflection']:,d})")
    out(f"steps       {steps:>14,d}  ({steps / max(rays, 1):.1f} per ray)")
    out(f"evaluations {stats['evals']:>14,d}  ({stats['evals'] / max(steps, 1):.2f} objects per step; "
        f"culled ones not counted)")
    out(f"exhausted   {stats['exhausted']:>14,d}  (rays that ran out of max_steps)")
    if stats.get("nodes"):
        out(f"tree nodes  {stats['nodes']:>14,d}  ({stats['nodes'] / max(stats['packet_iters'], 1):.2f} per packet "
            "iteration: the table walk's visits, compiler/tables.py)")
    for line in kind_lines(stats):
        out(line)
    from sdfc.compiler.layouts import get as layout_of

    iters = stats["packet_iters"]
    layout = layout_of(plan.layout)
    if not layout.packets:
        out(f"iterations  {iters:>14,d}  (one ray each: the {plan.layout} layout keeps no lane histogram)")
        return
    shares, mean = lane_shares(stats, plan.width)
    packets = sum(stats["lanes"][1: plan.width + 1])
    out(f"iterations  {iters:>14,d}  ({packets:,d} of packets of {plan.width} rays"
        + (f", {iters - packets:,d} of single rays handed over to object layout at "
           f"<= {plan.mixed_threshold} live lanes" if layout.handover else "") + ")")
    if not shares:
        return
    out(f"lane utilization over {packets:,d} packet iterations (W = {plan.width}; mean {mean:.1%} of lanes live):")
    for k, share in enumerate(shares, start=1):
        out(f"  {k:2d} live  {share * 100:6.2f}%  {'#' * int(round(share * 50))}")


def heatmap(rgb: np.ndarray, lowlane: np.ndarray, display: str = "linear", exposure: float = 0.0) -> np.ndarray:
    """The paper's Figure 4: the image as its 8-bit file shows it (the display transform),
    red where a primary sample marched in a packet with <= 25% of its lanes live."""
    from sdfc import image_io

    out = image_io.to_8bit(rgb, display, exposure)
    if lowlane is not None:
        out[np.asarray(lowlane, dtype=bool)] = (255, 0, 0)
    return out


def write_heatmap(path: str, rgb: np.ndarray, lowlane: np.ndarray, plan, quiet: bool = False, file=None,
                  display: str = "linear", exposure: float = 0.0) -> None:
    from sdfc import image_io

    import os

    codes = heatmap(rgb, lowlane, display, exposure)
    ext = os.path.splitext(path)[1].lower()
    if ext in image_io.FLOAT_FORMATS:  # a float heat map holds the 8-bit picture's values
        image_io.write_image(path, codes.astype(np.float32) / np.float32(255.0))
    else:
        image_io.write_channels(path, [codes], ["R", "G", "B"], float_pixels=False,
                                colour=image_io.colour_space(".png", display))
    if quiet:
        return
    n = int(np.count_nonzero(lowlane)) if lowlane is not None else 0
    from sdfc.compiler.layouts import get as layout_of

    note = "" if layout_of(plan.layout).packets else f" (the {plan.layout} layout has no packets)"
    print(f"heatmap {path}: {n:,d} of {lowlane.size if lowlane is not None else 0:,d} pixels "
          f"in packets at <= 25% live lanes{note}", file=file)
