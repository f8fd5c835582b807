"""Per paper scene at 640x480 (2x2 samples): compile ms, render Mpix/s on 1 thread and on
all threads, and the ratio to the paper's best single-thread time on this machine type;
with --peers, the peer renderers of ../shared/peers timed in the same run.

    python bench/seed_scenes.py [--runs 3] [--out bench/results/seed_scenes.md]
                                [--peers /path/to/peer-venv/bin/python] [--peer-repeat 2]

Issue 16's parts are each timed off as well, on one thread (CPU time, median of --runs,
the builds rendered in turn run by run, so their ratios are same-run ones): the
decider's plan as it is (cone-marched starts off, mirror and shadow rays skipping their
own convex object, segment culling and plane steps on, the host's target), with cone
starts on (ray layout), with the skip off, with segment culling off, with plane steps
off, and with the AVX2 target where the plan chose AVX-512; with --stats, the counters
of the plan as it is, with plane steps off and with segment culling off (steps per
primary ray, evaluations per step, by ray kind).

The peers (Dr.Jit, Numba, Taichi; ../shared/peers/README.md) run one thread, in their own
process after sdfc's renders of the same scene, with ``--repeat``: their ``render_s`` is
the median warm render (kernels compiled, scene to 8-bit image, wall time), compared with
sdfc's median single-thread render call in wall time (which stops at the float image:
the 8-bit conversion is a few ms more).

Render times are medians of --runs renders of the compiled scene (the paper's figures
are whole-process; its start-up, JSON load and PPM write cost about 7 ms of them); the
single-thread one is the process's CPU time, which other load on a shared machine
moves less than wall time, the all-threads one wall time. The
whole-process column runs `sdfc render` once per scene, Python start-up included.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

from common import ROOT, interleaved_cpu_medians, machine, median_time, paper_times, seed_scenes

from sdfc.compiler import codegen, decider, pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.language import files, load
from sdfc.runtime.library import Runtime

PEERS_DIR = ROOT.parent / "shared" / "peers"
PEERS = ("drjit", "numba", "taichi")


def peer_render(python: str, peer: str, scene: str, repeat: int):
    """(median warm render seconds, None) of one peer on one scene, one thread, or
    (None, why) when it did not run."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            out = subprocess.run([python, str(PEERS_DIR / f"{peer}_trace.py"), scene, os.path.join(tmp, "x.ppm"),
                                  "--width", "640", "--height", "480", "--threads", "1", "--repeat", str(repeat)],
                                 capture_output=True, text=True, timeout=1800, cwd=str(PEERS_DIR))
        except subprocess.TimeoutExpired:
            return None, "timed out"
    m = re.search(r"render_s=([0-9.]+)", out.stdout)
    if out.returncode != 0 or not m:
        return None, (out.stderr.strip().splitlines() or ["exit status %d" % out.returncode])[-1][:120]
    return float(m.group(1)), None


def kind_counters(rt, scene, plan, W: int, H: int) -> dict:
    """The counters of one render of a --stats build of ``plan``, with rays by kind."""
    spec = frame_spec(pipeline.compile_scene(scene, plan.with_(stats=True), use_cache=False), W, H)
    st = dict(rt.render(spec, threads=2).stats)
    st["rays"] = (st["rays_primary"], st["rays_shadow"], st["rays_reflection"])
    return st


def part_spec(scene, plan, W: int, H: int):
    return frame_spec(pipeline.compile_scene(scene, plan, use_cache=False), W, H)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "seed_scenes.md"))
    ap.add_argument("--only", help="comma-separated scene names")
    ap.add_argument("--peers", metavar="PYTHON", help="an interpreter with drjit, numba and taichi installed")
    ap.add_argument("--peer-repeat", type=int, default=2, help="warm renders per peer process (their median)")
    ap.add_argument("--stats", action="store_true", help="also the counters with segment culling on and off")
    args = ap.parse_args()
    rt = Runtime.load()
    load0 = os.getloadavg()[0]
    paper = paper_times()
    rows = []
    W, H = 640, 480
    cores = os.cpu_count()
    for path in seed_scenes():
        name = path.stem
        if args.only and name not in args.only.split(","):
            continue
        scene = load(str(path))
        plan = pipeline.plan_for(scene, width=W, height=H)  # the host's target, as sdfc render plans
        t0 = time.perf_counter()
        cs = pipeline.compile_scene(scene, plan, use_cache=False)  # cold: the kernel cache is off
        compile_ms = (time.perf_counter() - t0) * 1e3
        spec = frame_spec(cs, W, H)
        w1 = median_time(lambda: rt.render(spec, threads=1), args.runs)
        tn = median_time(lambda: rt.render(spec, threads=cores), args.runs)
        # The planned build and each part switched, one render each in turn, run by run
        # (bench/common.interleaved_cpu_medians): a slow minute of this shared machine
        # falls on all of them, so the ratios are same-run ones.
        parts = {"planned": spec}
        if plan.layout == "ray":
            parts["cone"] = part_spec(scene, plan.with_(cone=True), W, H)
        if codegen.has_skip_origin(plan):
            parts["skip"] = part_spec(scene, plan.with_(skip_origin=False), W, H)
        if codegen.has_segments(plan):
            parts["seg"] = part_spec(scene, plan.with_(segments=False), W, H)
        if codegen.has_plane_steps(plan):
            parts["planes"] = part_spec(scene, plan.with_(plane_steps=False), W, H)
        if plan.target == "avx512":
            parts["avx2"] = part_spec(scene, plan.with_(target="avx2", width=decider.vector_width(plan.precision,
                                                                                                "avx2")), W, H)
        times = interleaved_cpu_medians(rt, parts, args.runs)
        t1 = times["planned"]
        cone, no_skip, no_seg, no_planes, avx2 = (times.get(k) for k in ("cone", "skip", "seg", "planes", "avx2"))
        builds = {"as planned": plan, "plane steps off": plan.with_(plane_steps=False) if no_planes else None,
                  "segments off": plan.with_(segments=False)}
        counters = {k: kind_counters(rt, scene, p, W, H) for k, p in builds.items() if p is not None} \
            if args.stats else None
        peers = {}
        if args.peers:
            for peer in PEERS:
                peers[peer] = peer_render(args.peers, peer, str(path), args.peer_repeat)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "sdfc", "render", str(path), "-o", os.path.join(tmp, "x.png"),
                            "--threads", "1", "--quiet"], check=True, cwd=tmp)
            whole = time.perf_counter() - t0
        best = paper.get(name, {}).get("best")
        rows.append((name, plan.layout, compile_ms, W * H / t1 / 1e6, W * H / tn / 1e6, t1, whole, best,
                     plan.target, cone, avx2, w1, peers, no_skip, no_seg, no_planes, counters))
        print(f"{name:34s} {plan.layout:6s} compile {compile_ms:6.1f} ms  1T {t1:6.3f} s  "
              f"{cores}T {tn:6.3f} s  whole {whole:6.3f} s  paper best {best} s  cone {cone}  skip off {no_skip}  "
              f"segments off {no_seg}  plane steps off {no_planes}  avx2 {avx2}  "
              f"1T wall {w1:.3f}  peers {peers}", flush=True)
    lines = [
        "# Paper scenes: sdfc against the paper's renderer",
        "",
        f"Machine: {machine()}; load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
        f"640x480, 2x2 samples. Median of {args.runs} renders (1T: CPU time; "
        f"{cores}T and whole process: wall time); "
        "speedup = paper's best single-thread whole-process time / sdfc's single-thread render time "
        "(and / sdfc's whole-process time including Python start-up and JIT compile).",
        "",
        f"| scene | layout | compile ms | Mpix/s 1T | Mpix/s {cores}T | render 1T s | whole process 1T s | paper best s | speedup (render) | speedup (whole) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, layout, cms, m1, mn, t1, whole, best, *_ in rows:
        sp = f"{best / t1:.2f}x" if best else "-"
        spw = f"{best / whole:.2f}x" if best else "-"
        lines.append(f"| {name} | {layout} | {cms:.0f} | {m1:.2f} | {mn:.2f} | {t1:.3f} | {whole:.3f} | {best} | {sp} | {spw} |")
    speedups = [r[7] / r[5] for r in rows if r[7]]
    if speedups:
        geo = statistics.geometric_mean(speedups)
        lines += ["", f"Render speedup over the paper's best mode: geometric mean {geo:.2f}x, lowest "
                  f"{min(speedups):.2f}x (goal: 5x and no scene below 3x)."]
    lines += ["", "## Each part off (1 thread, CPU s, median of the renders, the builds interleaved run by run)", "",
              "| scene | target | as planned | cone starts on | cone on / planned | skip-origin off | "
              "skip off / planned | segments off | segments off / planned | plane steps off | "
              "plane steps off / planned | AVX2 | AVX2 / planned |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, layout, cms, m1, mn, t1, whole, best, target, cone, avx2, w1, peers, no_skip, no_seg, no_planes, _ \
            in rows:
        c = f"{cone:.3f} | {cone / t1:.3f}" if cone else "- | -"
        k = f"{no_skip:.3f} | {no_skip / t1:.3f}" if no_skip else "- | -"
        g = f"{no_seg:.3f} | {no_seg / t1:.3f}" if no_seg else "- | -"
        g += " | " + (f"{no_planes:.3f} | {no_planes / t1:.3f}" if no_planes else "- | -")
        a = f"{avx2:.3f} | {avx2 / t1:.3f}" if avx2 else "- | -"
        lines.append(f"| {name} | {target} | {t1:.3f} | {c} | {k} | {g} | {a} |")
    if args.stats:
        lines += ["", "## Counters as planned, with plane steps off and with segment culling off (which takes "
                  "plane steps with it) (--stats build, 640x480, 2x2 samples)", "",
                  "| scene | build | primary steps/ray | primary evals/step | shadow steps/ray | "
                  "shadow evals/step | reflection steps/ray | reflection evals/step | evals (M) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for row in rows:
            for label, st in (row[-1] or {}).items():
                cells = []
                for k in range(3):
                    rays = st["rays"][k]
                    cells += [f"{st['kind_steps'][k] / max(1, rays):.2f}",
                              f"{st['kind_evals'][k] / max(1, st['kind_steps'][k]):.2f}"]
                lines.append(f"| {row[0]} | {label} | " + " | ".join(cells)
                             + f" | {st['evals'] / 1e6:.1f} |")
    if args.peers:
        lines += ["", "## Peers, same run (1 thread, wall s: sdfc's render call against each peer's warm render, "
                  f"median of {args.runs} and of {args.peer_repeat})", "",
                  "| scene | sdfc | " + " | ".join(PEERS) + " | fastest peer / sdfc |",
                  "|---|---|" + "---|" * len(PEERS) + "---|"]
        ratios = []
        for name, layout, cms, m1, mn, t1, whole, best, target, cone, avx2, w1, peers, *_ in rows:
            cells = [f"{peers[p][0]:.3f}" if peers[p][0] else f"({peers[p][1]})" for p in PEERS]
            done = [peers[p][0] for p in PEERS if peers[p][0]]
            ratio = min(done) / w1 if done else None
            if ratio:
                ratios.append(ratio)
            lines.append(f"| {name} | {w1:.3f} | " + " | ".join(cells) + f" | {f'{ratio:.2f}x' if ratio else '-'} |")
        if ratios:
            lines += ["", f"Fastest peer / sdfc: lowest {min(ratios):.2f}x, geometric mean "
                      f"{statistics.geometric_mean(ratios):.2f}x (goal: at least 2x on every scene)."]
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    files.write_text(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
