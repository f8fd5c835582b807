"""Digests of every paper scene's image in every build, to prove a change leaves them alone.

A restructuring of the compiler must not change a single pixel, step count or IR line.
This renders each of the paper's 14 scenes (``../shared/seed-scenes``) in every layout,
with object tables on and off, in f32 and f64, and writes one line per build: SHA-256
digests of the float image, of the raw IR text, and (in a stats build) of the counters.
Run it before and after, and diff the two files:

    python bench/identity.py -o before.txt     # on the old tree
    python bench/identity.py -o after.txt      # on the new one
    diff before.txt after.txt                  # images: must be empty; IR: explain every line

``--no-ir`` leaves the IR digest out (for changes that rename values on purpose).
"""
from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENES = HERE.parent.parent / "shared" / "seed-scenes" / "scenes"
LAYOUTS = ("scalar", "object", "ray", "mixed")


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", help="write here (default: stdout)")
    ap.add_argument("--size", default="80x60", help="image size (default 80x60)")
    ap.add_argument("--scenes", default=str(SCENES), help="folder of the paper's JSON scenes")
    ap.add_argument("--no-ir", action="store_true", help="leave the IR digest out")
    args = ap.parse_args(argv)
    w, h = (int(x) for x in args.size.split("x"))

    from sdfc.api import render_scene
    from sdfc.compiler import build, cache
    from sdfc.language import load

    cache.set_enabled(False)
    out = open(args.output, "w") if args.output else sys.stdout
    for path in sorted(Path(args.scenes).glob("*.json")):
        base = load(str(path), width=w, height=h)
        for precision in ("f32", "f64"):
            scene = base.with_settings(precision=precision)
            for layout in LAYOUTS:
                for tables in (False, True):
                    for stats in (False, True) if layout in ("ray", "mixed") and precision == "f32" else (False,):
                        parts = [path.stem, precision, layout, f"tables={int(tables)}", f"stats={int(stats)}"]
                        try:
                            r = render_scene(scene, threads=1, mode=layout, tables=tables, stats=stats)
                        except Exception as exc:  # noqa: BLE001 - a build that fails is a line too
                            print(" ".join(parts + [f"error={type(exc).__name__}"]), file=out, flush=True)
                            continue
                        parts.append("rgb=" + digest(r.rgb.tobytes()))
                        if stats:
                            counters = repr(sorted(r.stats.items())).encode() + r.steps.tobytes()
                            parts.append("counters=" + digest(counters))
                        if not args.no_ir:
                            irb = build.build_ir(scene, build.resolve_plan(r.plan, runnable=False))
                            parts.append("ir=" + digest(irb.text.encode()))
                        print(" ".join(parts), file=out, flush=True)
    if args.output:
        out.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
