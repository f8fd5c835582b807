"""Digests of every paper scene's image in every build, to prove a change leaves them alone.

A restructuring of the compiler must not change a single pixel, step count or IR line.
This renders each of the paper's 14 scenes (``../shared/seed-scenes``) in every layout,
with object tables on and off, in f32 and f64, and writes one line per build: SHA-256
digests of the float image, of the raw IR text, and (in a stats build) of the counters.
Run it before and after, and diff the two files:

    python bench/identity.py -o before.txt     # on the old tree
    python bench/identity.py -o after.txt      # on the new one
    python bench/identity.py --compare before.txt after.txt

``--compare`` prints every build whose image or counters changed (and exits 1 if any
did), and how many IR digests changed (a restructuring may rename values; the images
and counters are what must not move). A build that failed before (``error=``) is
compared with the same build without tables, when that one is known.

``--no-ir`` leaves the IR digest out (for changes that rename values on purpose).
``--tables 1`` (or 0) makes only the builds with object tables on (off), for a change
that touches one side only; ``--compare`` then reports the other side's builds missing.
The counters digest leaves out ``nodes`` (the table walk's node visits, a measure of
work like evals, added after the first digests were made) and the per-kind split.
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
    ap.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), help="compare two digest files")
    ap.add_argument("--tables", choices=("0", "1"), help="only the builds with tables off (0) or on (1)")
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    w, h = (int(x) for x in args.size.split("x"))

    from sdfc.api import render_scene
    from sdfc.compiler import pipeline, cache
    from sdfc.language import load

    cache.set_enabled(False)
    out = open(args.output, "w") if args.output else sys.stdout
    for path in sorted(Path(args.scenes).glob("*.json")):
        base = load(str(path), width=w, height=h)
        for precision in ("f32", "f64"):
            scene = base.with_settings(precision=precision)
            for layout in LAYOUTS:
                for tables in (False, True) if args.tables is None else (args.tables == "1",):
                    for stats in (False, True) if layout in ("ray", "mixed") and precision == "f32" else (False,):
                        parts = [path.stem, precision, layout, f"tables={int(tables)}", f"stats={int(stats)}"]
                        try:
                            r = render_scene(scene, threads=1, mode=layout, tables=tables, stats=stats)
                        except Exception as exc:  # noqa: BLE001 - a build that fails is a line too
                            print(" ".join(parts + [f"error={type(exc).__name__}"]), file=out, flush=True)
                            continue
                        parts.append("rgb=" + digest(r.rgb.tobytes()))
                        if stats:
                            # the by-kind split sums to the totals; times are not repeatable
                            kept = {k: v for k, v in r.stats.items() if not k.startswith("kind_") and k not in ("trace_ns", "nodes")}
                            counters = repr(sorted(kept.items())).encode() + r.steps.tobytes()
                            parts.append("counters=" + digest(counters))
                        if not args.no_ir:
                            irb = pipeline.build_ir(scene, pipeline.resolve_plan(r.plan, runnable=False))
                            parts.append("ir=" + digest(irb.text.encode()))
                        print(" ".join(parts), file=out, flush=True)
    if args.output:
        out.close()
    return 0


def _read(path):
    out = {}
    for line in open(path):
        parts = line.split()
        out[tuple(parts[:5])] = dict(p.split("=", 1) for p in parts[5:])
    return out


def compare(before_path: str, after_path: str) -> int:
    before, after = _read(before_path), _read(after_path)
    changed, ir_changed = [], 0
    for key, old in before.items():
        new = after.get(key)
        if new is None:
            changed.append((key, "missing"))
            continue
        if "error" in old:
            old = before.get(key[:3] + ("tables=0",) + key[4:], {})
            fields = ("rgb",)  # the decider picks another width with tables: counters differ
        else:
            fields = ("rgb", "counters")
        for f in fields:
            if old.get(f) != new.get(f):
                changed.append((key, f))
        ir_changed += old.get("ir") != new.get("ir")
    for key, what in changed:
        print("changed", what, " ".join(key))
    print(f"{len(before)} builds: {len(changed)} with another image or counters, {ir_changed} with other IR text")
    return 1 if changed else 0


if __name__ == "__main__":
    sys.exit(main())
