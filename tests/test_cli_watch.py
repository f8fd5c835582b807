"""`sdfc watch` end to end: a test edits a script and the file it includes in a temporary
folder and reads the watch's one line per render; a broken script keeps the last good
image and the watch recovers when it is fixed; SIGINT ends it cleanly."""
import os
import queue
import signal
import subprocess
import sys
import threading
import time

from test_cli_cancel import default_sigint  # tests/ is on sys.path (conftest.py)

MAIN = """include "lights.sdf"
material white { color (1, 1, 1) }
camera { position (0, 1, 6) fov 50 }
plane { normal (0, 1, 0) material white }
sphere { radius 1 position (0, 1, 0) material { color (1, 0.2, 0.2) } }
"""
LIGHTS = "light { position (4, 6, 5) emission (%s) }\n"


class Watch:
    def __init__(self, folder, *args):
        env = dict(os.environ)
        env.pop("SDFC_DEBUG", None)
        self.p = subprocess.Popen([sys.executable, "-m", "sdfc", "watch", *map(str, args)], cwd=folder, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  preexec_fn=default_sigint)
        self.lines = queue.Queue()
        self.seen = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def next_render(self, timeout=90.0):
        """The lines up to and including the next one that ends a render (or an error)."""
        got = []
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            assert line is not None, f"watch ended: {self.seen + got}"
            got.append(line)
            if line.startswith("[") and ("-> " in line or "error" in line):
                self.seen += got
                return got
        raise AssertionError(f"no render within {timeout} s: {self.seen + got}")

    def stop(self):
        self.p.send_signal(signal.SIGINT)
        try:
            self.p.wait(timeout=30)
        finally:
            if self.p.poll() is None:
                self.p.kill()
        rest = []
        while True:
            line = self.lines.get(timeout=5)
            if line is None:
                return rest
            rest.append(line)


def edit(path, text):
    """Write as editors do: a new file renamed over the old one."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def test_watch_rerenders_survives_a_broken_script_and_stops_on_sigint(tmp_path):
    main, lights, out = tmp_path / "scene.sdf", tmp_path / "lights.sdf", tmp_path / "out.png"
    main.write_text(MAIN)
    lights.write_text(LIGHTS % "3000, 3000, 3000")
    w = Watch(tmp_path, main, "-o", out, "--width", 48, "--height", 32, "--threads", 1)
    try:
        first = w.next_render()
        assert "first render" in first[-1] and "compile" in first[-1], first
        image0 = out.read_bytes()

        # An edit in the included file: a light is a frame input, the kernels are reused.
        edit(lights, LIGHTS % "9000, 9000, 9000")
        line = w.next_render()[-1]
        assert "lights.sdf: lights (1 changed)" in line and "compile hit" in line, line
        assert "edit-to-image" in line
        image1 = out.read_bytes()
        assert image1 != image0

        # A render setting the kernels do not read: a hit too.
        edit(main, MAIN.replace('include "lights.sdf"', 'include "lights.sdf"\nrender { background (0.2, 0.3, 0.9) }'))
        line = w.next_render()[-1]
        assert "settings (background)" in line and "compile hit" in line, line
        image2 = out.read_bytes()
        assert image2 != image1

        # A broken script: its positioned error, and the last good image stays.
        edit(main, MAIN + "sphere { radius }\n")
        got = w.next_render()
        assert any("scene.sdf:6:17: error: expected a value" in l for l in got), got
        assert "kept the last good image" in got[-1]
        assert out.read_bytes() == image2

        # Fixed, with one object more: the geometry changed, so it compiles once.
        edit(main, MAIN + "sphere { radius 0.3 position (1.5, 0.3, 1) material white }\n")
        line = w.next_render()[-1]
        assert "objects (2 -> 3)" in line and "compile miss" in line, line
        assert out.read_bytes() != image2
    finally:
        rest = w.stop()
    assert w.p.returncode == 0, rest
    assert rest[-1:] == ["sdfc watch: stopped"], rest
    assert not any("Traceback" in l for l in w.seen + rest)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lights.sdf", "out.png", "scene.sdf"]


def test_watch_of_a_missing_script_is_one_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "sdfc", "watch", "nope.sdf", "-o", "out.png"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert "nope.sdf" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
