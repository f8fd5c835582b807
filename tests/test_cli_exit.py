"""The ``sdfc`` command leaves without the interpreter's teardown (cli/main.py ``entry``)
and loses nothing by it: its output, its exit code, its atexit handlers and its files."""
import subprocess
import sys
import threading

import pytest

from paths import seed_scene
from sdfc.cli import main as cli_main

LAUNCH = ("import atexit, sys\n"
          "atexit.register(lambda: print('atexit ran', flush=True))\n"
          "sys.argv = ['sdfc'] + sys.argv[1:]\n"
          "from sdfc.cli.main import entry\n"
          "entry()\n")


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-c", LAUNCH, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def test_a_render_keeps_its_output_code_file_and_handlers(tmp_path):
    out = tmp_path / "sphere.png"
    r = run("render", seed_scene("sphere_scene"), "-o", out, "--width", 64, "--height", 48, "--threads", 1)
    assert r.returncode == 0, r.stderr
    assert "Mpix/s" in r.stdout and r.stdout.rstrip().endswith("atexit ran"), r.stdout
    from sdfc.image_io import read_image

    assert read_image(str(out)).shape == (48, 64, 3)


def test_an_error_keeps_its_message_and_code(tmp_path):
    r = run("render", tmp_path / "missing.sdf", "-o", tmp_path / "x.png")
    assert r.returncode == 1
    assert "missing.sdf" in r.stderr and "Traceback" not in r.stderr
    assert "atexit ran" in r.stdout
    assert not (tmp_path / "x.png").exists()


def test_help_and_argument_errors_keep_their_codes():
    assert run("--help").returncode == 0
    bad = run("render", "--no-such-option")
    assert bad.returncode == 1 and "sdfc: error" in bad.stderr and "Traceback" not in bad.stderr


@pytest.fixture
def recorded(monkeypatch):
    calls = []
    monkeypatch.setattr(cli_main, "main", lambda: 3)
    monkeypatch.setattr(cli_main.os, "_exit", lambda code: calls.append(("_exit", code)))
    import atexit

    monkeypatch.setattr(atexit, "_run_exitfuncs", lambda: calls.append(("atexit",)))

    def fake_exit(code):
        calls.append(("sys.exit", code))
        raise SystemExit(code)

    monkeypatch.setattr(cli_main.sys, "exit", fake_exit)
    return calls


def test_entry_runs_the_handlers_then_leaves_with_mains_code(recorded):
    alive = [t for t in threading.enumerate() if t is not threading.main_thread()]
    if alive:
        pytest.skip(f"other threads run in this test process: {alive[:2]}")
    cli_main.entry()
    assert recorded == [("atexit",), ("_exit", 3)]


def test_entry_ends_the_ordinary_way_while_another_thread_runs(recorded):
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        with pytest.raises(SystemExit):
            cli_main.entry()
    finally:
        stop.set()
        t.join()
    assert recorded == [("sys.exit", 3)]
