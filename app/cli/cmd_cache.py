"""sdfc cache: where compiled kernels are kept, how many, and how to drop them.

Entries are object files keyed by scene, plan, target and compiler version
(compiler/cache.py), plus the C runtime compiled for ``sdfc compile``; ``clear`` only
ever removes the cache's own files.
"""
from __future__ import annotations

HELP = "show (info) or empty (clear) the kernel cache"


def add_arguments(p):
    p.add_argument("action", choices=("info", "clear"), help="info: location, entries and size; clear: remove them")
    p.add_argument("--verbose", "-v", action="store_true", help="info: one line per entry")


def run(args) -> int:
    from sdfc.compiler import cache

    store = cache.KernelCache()
    if args.action == "clear":
        n = store.clear()
        m = cache.clear_runtime_objects()
        cache.clear_fingerprints()
        print(f"removed {n} cached kernel {'entry' if n == 1 else 'entries'} from {store.dir}"
              f"{f' and {m} runtime build(s)' if m else ''}")
        return 0
    entries = store.entries()
    size = sum(p.stat().st_size for p in entries)
    print(f"kernel cache  {store.dir}{'' if store.dir.is_dir() else ' (not created yet)'}")
    print(f"entries       {len(entries)}")
    print(f"size          {size / 1024:.1f} KiB")
    rt = cache.runtime_dir()
    builds = [p for p in rt.iterdir() if p.is_dir()] if rt.is_dir() else []
    print(f"runtime       {len(builds)} compiled build(s) for 'sdfc compile' in {rt}")
    if args.verbose:
        for p in entries:
            meta = store.describe(p)
            if meta is None:
                print(f"  {p.name}  (damaged: rebuilt on next use)")
            else:
                print(f"  {p.name}  {meta.get('created', '?')}  {meta.get('target', '?')}  "
                      f"{p.stat().st_size / 1024:.0f} KiB  {meta.get('scene', '?')}")
    return 0
