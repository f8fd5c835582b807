"""sdfc watch: render, then render again whenever the script or a file it includes changes.

The process stays warm between edits: the modules, the C runtime and the kernel cache's
entries are loaded once, and the kernel cache keys on what the kernels read only
(compiler/codegen.py KernelInputs), so an edit to a light, a material or a render setting
re-renders with the same kernels and an edit to the geometry compiles once. A script
with an error prints its positioned error and is watched on; the last good image stays
in place (every write is atomic). Ctrl-C ends the watch with status 0.

One line per render: the time, what changed, the compile (hit or miss) and stage times,
and edit-to-image: from the changed file's modification time to the image written.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Optional, Set

from sdfc.cli.options import add_scene_options, load_scene, plan_overrides

HELP = "render a scene, then re-render it whenever it (or a file it includes) changes"

# watchfiles groups the events of one save: it yields once no new event came for STEP_MS
# (an editor's write-rename-chmod is one change), and at the latest after DEBOUNCE_MS.
STEP_MS = 30
DEBOUNCE_MS = 400
# Every POLL_MS without events the watched files' stat signatures are compared with those
# of the last render too: that catches an edit made while the watcher was being set up.
POLL_MS = 300


def add_arguments(p):
    from sdfc.formats import DISPLAYS

    add_scene_options(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output image, rewritten on every change")
    p.add_argument("--display", choices=DISPLAYS, help="how radiance becomes 8-bit values (as for sdfc render)")
    p.add_argument("--exposure", type=float, metavar="EV", help="EV stops before the display transform")
    p.add_argument("--threads", type=int, default=0, help="worker threads (default: all cores)")


class Watcher:
    def __init__(self, args, out=sys.stdout, err=sys.stderr):
        self.args, self.out, self.err = args, out, err
        self.files: Set[str] = {os.path.realpath(args.scene)}  # the script and its includes
        self.scene = None  # the last scene that loaded
        self.broken = False
        self.signatures = {}  # path -> stat signature at the last render

    @staticmethod
    def signature(path: str):
        try:
            st = os.stat(path)
        except OSError:
            return None
        return (st.st_mtime_ns, st.st_size, st.st_ino)

    def changed_since_render(self) -> Set[str]:
        return {f for f in self.files if self.signature(f) != self.signatures.get(f)}

    def dirs(self):
        return sorted({os.path.dirname(f) for f in self.files})

    def wants(self, _change, path: str) -> bool:
        real = os.path.realpath(path)
        if real in self.files:
            return True
        # While the script is broken, a missing include may be created next to it.
        return self.broken and real.endswith(".sdf") and not os.path.basename(real).startswith(".")

    def say(self, text: str, *, error: bool = False) -> None:
        stream = self.err if error else self.out
        print(text, file=stream, flush=True)

    def render(self, changed: Optional[Set[str]] = None) -> None:
        from sdfc import api, image_io
        from sdfc.language import scene_changes
        from sdfc.language.errors import SdfcError

        stamp = time.strftime("%H:%M:%S")
        edited = None
        if changed:
            times = [os.stat(p).st_mtime for p in changed if os.path.exists(p)]
            edited = max(times) if times else None
        names = ", ".join(sorted(os.path.basename(p) for p in changed)) if changed else ""
        t0 = time.perf_counter()
        try:
            self.signatures = {f: self.signature(f) for f in self.files}
            scene = load_scene(self.args)
        except SdfcError as exc:
            self.broken = True
            if exc.span is not None and exc.span.file and not exc.span.file.startswith("<"):
                self.files.add(os.path.realpath(exc.span.file))
            self.say(str(exc), error=True)
            self.say(f"[{stamp}] {names or os.path.basename(self.args.scene)}: error, "
                     f"kept the last good image; watching for changes", error=True)
            return
        t1 = time.perf_counter()
        self.broken = False
        self.files = {os.path.realpath(f) for f in (scene.files or (self.args.scene,))}
        for f in self.files - set(self.signatures):
            self.signatures[f] = self.signature(f)
        if self.scene is None:
            what = "first render"
        else:
            what = ", ".join(scene_changes(self.scene, scene)) or "no change to the scene"
        for w in scene.warnings:
            if w not in (self.scene.warnings if self.scene is not None else ()):
                self.say(w, error=True)
        try:
            res = api.render_scene(scene, threads=self.args.threads, specialize=not self.args.no_specialize,
                                   **plan_overrides(self.args))
            t2 = time.perf_counter()
            image_io.write_image(self.args.output, res.pixels, scene.settings.display, scene.settings.exposure)
        except SdfcError as exc:
            self.say(str(exc), error=True)
            return
        t3 = time.perf_counter()
        self.scene = scene
        tm = res.timings
        line = (f"[{stamp}] {names + ': ' if names else ''}{what}; "
                f"compile {'hit' if res.cache_hit else 'miss'} {tm['compile'] * 1e3:.0f} ms, "
                f"parse {(t1 - t0) * 1e3:.0f} ms, render {tm['render'] * 1e3:.0f} ms, "
                f"write {(t3 - t2) * 1e3:.0f} ms")
        if edited is not None:
            line += f", edit-to-image {(time.time() - edited) * 1e3:.0f} ms"
        self.say(line + f" -> {self.args.output}")


def run(args) -> int:
    from sdfc import image_io
    from sdfc.language.errors import SdfcError

    try:
        import watchfiles
    except ImportError:
        raise SdfcError("sdfc watch needs the 'watchfiles' package: pip install watchfiles") from None
    image_io.check_writable(args.output)
    if args.threads < 0:
        raise SdfcError(f"--threads must be >= 0 (0: all cores), got {args.threads}")
    if not os.path.isfile(args.scene):
        raise SdfcError(f"cannot read '{args.scene}': no such file")
    w = Watcher(args)
    try:
        w.render()
        while True:
            dirs = w.dirs()
            for batch in watchfiles.watch(*dirs, watch_filter=w.wants, debounce=DEBOUNCE_MS, step=STEP_MS,
                                          rust_timeout=POLL_MS, yield_on_timeout=True, recursive=False,
                                          raise_interrupt=True):
                changed = {os.path.realpath(path) for _, path in batch} | w.changed_since_render()
                if not changed:
                    continue
                w.render(changed)
                if w.dirs() != dirs:
                    break  # an include in another folder: watch the new set of folders
    except KeyboardInterrupt:
        w.say("sdfc watch: stopped")
    return 0
