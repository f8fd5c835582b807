"""A long fuzz campaign over both input formats: counts of internal errors, hangs over
5 s, non-finite values in models that checked ok, and NaN/Inf pixels in what renders.

The cases come from tests/fuzz/generators.py (the same generators the hypothesis tests
draw from), each from its own seed, so any case is reproduced with ``--seed S --cases 1``.
Most cases only load and check (cheap); one in ``--render-every`` of those that check
ok is rendered at 8x6, one sample, one thread (compiles dominate: keep it rare).

    python bench/fuzz.py --cases 100000 [--seed 1] [--render-every 500] [--out report.json]

Exit status 1 when any defect was found. The folder each case runs in gets a FIFO
(``fifo.sdf``) and a link to /dev/zero (``zero.sdf``) for includes to hit.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import random
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "fuzz"))

from generators import RandomChooser, any_case  # noqa: E402
from oracle import check_case, render_case  # noqa: E402

DEFECTS = ("internal", "hang", "nonfinite", "nanpixels", "render_internal")


def prepare(folder: str) -> None:
    os.makedirs(folder, exist_ok=True)
    if hasattr(os, "mkfifo"):
        os.mkfifo(os.path.join(folder, "fifo.sdf"))
    if os.path.exists("/dev/zero"):
        os.symlink("/dev/zero", os.path.join(folder, "zero.sdf"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--render-every", type=int, default=500, help="render one in N of the cases that check ok")
    ap.add_argument("--out", help="write the counts and the first examples of each outcome as JSON")
    ap.add_argument("--progress", type=int, default=10_000, help="print counts every N cases")
    args = ap.parse_args(argv)

    os.environ.setdefault("SDFC_CACHE_DIR", tempfile.mkdtemp(prefix="sdfc-fuzz-cache-"))
    counts = collections.Counter()
    examples = collections.defaultdict(list)
    root = tempfile.mkdtemp(prefix="sdfc-fuzz-")
    slowest = (0.0, None)
    ok_seen = 0
    t0 = time.perf_counter()
    try:
        for i in range(args.cases):
            seed = args.seed + i
            case = any_case(RandomChooser(random.Random(seed)))
            folder = os.path.join(root, "case")
            prepare(folder)
            res = check_case(case, folder)
            counts[f"{case.kind}:{res.outcome}"] += 1
            counts[res.outcome] += 1
            if res.seconds > slowest[0]:
                slowest = (res.seconds, seed)
            if res.outcome != "ok" and res.outcome != "error" and len(examples[res.outcome]) < 10:
                examples[res.outcome].append({"seed": seed, "kind": case.kind, "detail": res.detail})
            if res.outcome == "ok":
                ok_seen += 1
                if ok_seen % args.render_every == 0:
                    r = render_case(res.scene)
                    counts["rendered"] += 1
                    key = {"ok": "render_ok", "error": "render_error", "internal": "render_internal"}.get(
                        r.outcome, r.outcome)
                    counts[key] += 1
                    if key in DEFECTS and len(examples[key]) < 10:
                        examples[key].append({"seed": seed, "kind": case.kind, "detail": r.detail})
            shutil.rmtree(folder, ignore_errors=True)
            if args.progress and (i + 1) % args.progress == 0:
                print(f"{i + 1} cases, {time.perf_counter() - t0:.0f} s: {dict(sorted(counts.items()))}",
                      file=sys.stderr, flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    seconds = time.perf_counter() - t0
    report = {"cases": args.cases, "seed": args.seed, "seconds": round(seconds, 1),
              "slowest_case": {"seconds": round(slowest[0], 3), "seed": slowest[1]},
              "counts": dict(sorted(counts.items())), "examples": examples}
    summary = {k: counts[k] for k in ("ok", "error", *DEFECTS, "rendered", "render_ok", "render_error")}
    print(json.dumps({"cases": args.cases, "seconds": round(seconds, 1), **summary}))
    for kind, found in examples.items():
        for e in found[:3]:
            print(f"  {kind}: seed {e['seed']} ({e['kind']}): {e['detail']}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(report, fh, indent=1)
    return 1 if any(counts[k] for k in DEFECTS) else 0


if __name__ == "__main__":
    sys.exit(main())
