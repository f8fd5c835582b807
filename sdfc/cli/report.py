"""Human-readable reports of render counters (``--stats``), shared by the commands."""
from __future__ import annotations


def print_stats(stats: dict, plan) -> None:
    rays = stats["rays_primary"] + stats["rays_shadow"] + stats["rays_reflection"]
    print(f"rays        {rays:>14,d}  (primary {stats['rays_primary']:,d}, shadow {stats['rays_shadow']:,d}, "
          f"reflection {stats['rays_reflection']:,d})")
    print(f"steps       {stats['steps']:>14,d}  ({stats['steps'] / max(rays, 1):.1f} per ray)")
    print(f"evaluations {stats['evals']:>14,d}  (object distances)")
    print(f"exhausted   {stats['exhausted']:>14,d}  (rays that ran out of max_steps)")
    lanes = stats["lanes"][: plan.width + 1]
    total = sum(lanes)
    if total and plan.layout in ("ray", "mixed"):
        print(f"lane utilization over {total:,d} packet iterations (W = {plan.width}):")
        for k in range(1, plan.width + 1):
            share = lanes[k] / total
            print(f"  {k:2d} live  {share * 100:6.2f}%  {'#' * int(round(share * 50))}")
