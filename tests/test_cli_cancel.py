"""Ctrl-C during `sdfc render`: exit status 130, one line, the old output untouched and
no temporary file left beside it."""
import os
import signal
import subprocess
import sys
import time

from test_cli_render import SCENE, sdfc


def default_sigint():
    """In the child: Ctrl-C's default disposition. A shell runs a background job (`pytest &`,
    `nohup ... &`) with SIGINT ignored, the child inherits that, and Python then never
    installs its KeyboardInterrupt handler: the signal these tests send would do nothing."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_sigint_during_a_render_keeps_the_old_output(tmp_path):
    scene = tmp_path / "scene.sdf"
    scene.write_text(SCENE)
    out = tmp_path / "out.png"
    # Warm the kernel cache (the image size is a frame input, not in the key), so the
    # big render below spends its time rendering, not compiling.
    assert sdfc("render", scene, "-o", out, "--width", 32, "--height", 24, cwd=tmp_path).returncode == 0
    old = out.read_bytes()
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")  # no threads but the render's
    env.pop("SDFC_DEBUG", None)
    # Minutes of work on one thread: it can only end early by being cancelled.
    p = subprocess.Popen([sys.executable, "-m", "sdfc", "render", str(scene), "-o", str(out),
                          "--width", "2400", "--height", "1800", "--spp", "64", "--threads", "1"],
                         cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=default_sigint)
    try:
        # Wait until the render runs (its helper thread exists), however slow start-up
        # is on a loaded machine: a SIGINT during Python's own imports is not this test's.
        deadline = time.monotonic() + 120
        while len(os.listdir(f"/proc/{p.pid}/task")) < 2 and time.monotonic() < deadline:
            assert p.poll() is None, p.communicate()
            time.sleep(0.05)
        time.sleep(0.3)
        assert p.poll() is None, p.communicate()
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, stderr
    assert stderr.strip().splitlines()[-1] == "sdfc: interrupted"  # after the scene's warnings, if any
    assert "Traceback" not in stderr and stdout == ""
    assert out.read_bytes() == old
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out.png", "scene.sdf"]


def test_ctrl_c_while_the_render_thread_starts_still_cancels_it(monkeypatch):
    """A Ctrl-C that lands while Thread.start() waits for the render thread to run (a
    loaded machine makes that window wide) must still set the runtime's cancel flag and
    wait for the thread: before, it escaped start() outside the handler, and the process
    went on to exit with the runtime still tracing."""
    import threading

    from sdfc import api

    class Runtime:
        saw_cancel = False

        def render(self, spec, threads, collect, progress, aov, cancel):
            deadline = time.monotonic() + 5
            while not cancel[0] and time.monotonic() < deadline:
                time.sleep(0.001)
            Runtime.saw_cancel = bool(cancel[0])
            return None

    real_start = threading.Thread.start

    def start(self):
        real_start(self)
        raise KeyboardInterrupt  # as if it arrived while start() waited

    monkeypatch.setattr(threading.Thread, "start", start)
    t = time.monotonic()
    try:
        api._render_interruptible(Runtime(), None, 1, False, None)
    except KeyboardInterrupt:
        pass
    else:
        raise AssertionError("the interrupt was swallowed")
    monkeypatch.undo()
    assert Runtime.saw_cancel and time.monotonic() - t < 4
    assert not [th for th in threading.enumerate() if th.name == "sdfc-render"]
