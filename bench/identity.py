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

``--precision f32`` (or f64) makes only that precision's builds: a change to f64 alone
(issue 13's f64 rays) must leave every f32 line as it was. bench/results/identity_f32.txt
holds the f32 lines of the tree before that change (main at 2291c27, 80x60);
tests/test_identity.py renders some of those builds again and checks their digests.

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
PRECISIONS = ("f32", "f64")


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
    ap.add_argument("--precision", choices=PRECISIONS, help="only the builds of this precision")
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    w, h = (int(x) for x in args.size.split("x"))

    from sdfc.compiler import cache

    cache.set_enabled(False)
    out = open(args.output, "w") if args.output else sys.stdout
    precisions = (args.precision,) if args.precision else PRECISIONS
    for path in sorted(Path(args.scenes).glob("*.json")):
        for precision in precisions:
            for layout in LAYOUTS:
                for tables in (False, True) if args.tables is None else (args.tables == "1",):
                    for stats in (False, True) if layout in ("ray", "mixed") and precision == "f32" else (False,):
                        print(build_line(path, w, h, precision, layout, tables, stats, ir=not args.no_ir),
                              file=out, flush=True)
    if args.output:
        out.close()
    return 0


def build_line(path: Path, w: int, h: int, precision: str, layout: str, tables: bool, stats: bool,
               ir: bool = True) -> str:
    """One build's line: its key (scene, precision, layout, tables, stats) and digests.
    Built with Plan.skip_origin and Plan.segments off: they move hits within the hit
    threshold (on by default since issue 16), and the committed digests are of a tree
    without them."""
    from sdfc.api import render_scene
    from sdfc.compiler import pipeline
    from sdfc.language import load

    scene = load(str(path), width=w, height=h).with_settings(precision=precision)
    parts = [path.stem, precision, layout, f"tables={int(tables)}", f"stats={int(stats)}"]
    try:
        r = render_scene(scene, threads=1, mode=layout, tables=tables, stats=stats, skip_origin=False,
                         segments=False)
    except Exception as exc:  # noqa: BLE001 - a build that fails is a line too
        return " ".join(parts + [f"error={type(exc).__name__}"])
    parts.append("rgb=" + digest(r.rgb.tobytes()))
    if stats:
        # the by-kind split sums to the totals; times are not repeatable
        kept = {k: v for k, v in r.stats.items() if not k.startswith("kind_") and k not in ("trace_ns", "nodes")}
        counters = repr(sorted(kept.items())).encode() + r.steps.tobytes()
        parts.append("counters=" + digest(counters))
    if ir:
        irb = pipeline.build_ir(scene, pipeline.resolve_plan(r.plan, runnable=False))
        parts.append("ir=" + digest(irb.text.encode()))
    return " ".join(parts)


def read_lines(path) -> dict:
    """{key: {digest name: value}} of a digest file (keys as build_line writes them)."""
    return _read(path)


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
