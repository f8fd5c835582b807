"""How sdfc writes files (language/files.py), for every writer: images, `sdfc import -o`
scripts, compiled outputs and cache entries follow the umask when new, keep the mode of
what they replace, write through symlinks, refuse a read-only target without --force,
write into devices such as /dev/null, and never lose the old file when a write fails."""
from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest

from paths import seed_scene
from sdfc import image_io
from sdfc.language import files
from sdfc.language.errors import SdfcError

SCENE = """camera { position (0, 1, 6) look_at (0, 0.8, 0) fov 50 }
light { position (4, 6, 5) emission (3000, 3000, 3000) }
plane { normal (0, 1, 0) material { color (0.8, 0.8, 0.8) } }
sphere { radius 1 position (0, 1, 0) material { color (1, 0.2, 0.2) } }
"""
SIZE = ("--width", "24", "--height", "16", "--spp", "1")


def sdfc(*args, cwd, umask=None, prefix=()):
    env = dict(os.environ)
    env.pop("SDFC_DEBUG", None)
    cmd = [*prefix, sys.executable, "-m", "sdfc", *map(str, args)]

    def pre():
        if umask is not None:
            os.umask(umask)

    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=env, timeout=120, preexec_fn=pre)


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.sdf"
    path.write_text(SCENE)
    return path


def no_temporaries(folder):
    return [p.name for p in folder.iterdir() if files.TMP_MARK in p.name] == []


# -- the helper itself ---------------------------------------------------------------


@pytest.mark.parametrize("umask,want", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_file_follows_the_umask(tmp_path, umask, want):
    old = os.umask(umask)
    try:
        assert files.current_umask() == umask
        files.write_text(str(tmp_path / "a.txt"), "x")
        files.write_bytes(str(tmp_path / "prog"), b"\x7fELF", executable=True)
    finally:
        os.umask(old)
    assert mode(tmp_path / "a.txt") == want
    assert mode(tmp_path / "prog") == want | ((want & 0o444) >> 2)
    assert no_temporaries(tmp_path)


def test_overwrite_keeps_the_mode(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    path.chmod(0o640)
    files.write_text(str(path), "new")
    assert path.read_text() == "new" and mode(path) == 0o640


def test_symlink_is_written_through(tmp_path):
    target = tmp_path / "real.txt"
    target.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(target.name)
    files.write_text(str(link), "new")
    assert link.is_symlink() and target.read_text() == "new"


def test_read_only_target_needs_force(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    path.chmod(0o444)
    with pytest.raises(SdfcError, match="read-only .*--force"):
        files.write_text(str(path), "new")
    assert path.read_text() == "old"
    files.write_text(str(path), "new", force=True)
    assert path.read_text() == "new" and mode(path) == 0o444
    with files.replacing_read_only(True):
        files.write_text(str(path), "newer")
    assert path.read_text() == "newer"


def test_devices_are_written_into():
    files.write_text("/dev/null", "nothing")
    assert os.path.exists("/dev/null") and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_bad_targets_are_errors(tmp_path):
    for path, needle in ((tmp_path, "is a directory"), (tmp_path / "no" / "x", "does not exist"), ("", "empty")):
        with pytest.raises(SdfcError, match=needle):
            files.write_text(str(path), "x")


def test_a_failing_fill_leaves_the_old_file(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")

    def fill(tmp):
        with open(tmp, "w") as fh:
            fh.write("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(SdfcError, match="No space left"):
        files.atomic_write(str(path), fill)
    assert path.read_text() == "old" and no_temporaries(tmp_path)


def test_temporaries_of_dead_processes_are_cleaned(tmp_path):
    # a process that is gone: start one and wait for it
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f".img{files.TMP_MARK}{dead.pid}-0123abcd.png"
    stale.write_bytes(b"half")
    mine = tmp_path / f".img{files.TMP_MARK}{os.getpid()}-0123abcd.png"
    mine.write_bytes(b"mine")
    files.write_text(str(tmp_path / "other.txt"), "x")
    assert not stale.exists() and mine.exists()


def test_cache_writes_replace_a_symlink_instead_of_following_it(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    entry = tmp_path / "entry.bin"
    entry.symlink_to(victim)
    files.write_bytes(str(entry), b"entry", follow_symlinks=False)
    assert not entry.is_symlink() and entry.read_bytes() == b"entry" and victim.read_text() == "keep"


# -- every writer, end to end --------------------------------------------------------


@pytest.mark.parametrize("umask,want", [(0o022, 0o644), (0o077, 0o600)])
def test_render_and_import_follow_the_umask(tmp_path, scene, umask, want):
    r = sdfc("render", scene, "-o", tmp_path / "a.png", *SIZE, "--quiet", cwd=tmp_path, umask=umask)
    assert r.returncode == 0, r.stderr
    assert mode(tmp_path / "a.png") == want
    r = sdfc("import", seed_scene("sphere_scene"), "-o", tmp_path / "s.sdf", cwd=tmp_path, umask=umask)
    assert r.returncode == 0, r.stderr
    assert mode(tmp_path / "s.sdf") == want


def test_render_overwrite_symlink_read_only_and_dev_null(tmp_path, scene):
    out = tmp_path / "a.png"
    assert sdfc("render", scene, "-o", out, *SIZE, "--quiet", cwd=tmp_path).returncode == 0
    out.chmod(0o604)
    assert sdfc("render", scene, "-o", out, *SIZE, "--quiet", cwd=tmp_path).returncode == 0
    assert mode(out) == 0o604
    link = tmp_path / "link.png"
    link.symlink_to(out.name)
    out.write_bytes(b"stale")
    assert sdfc("render", scene, "-o", link, *SIZE, "--quiet", cwd=tmp_path).returncode == 0
    assert link.is_symlink() and image_io.read_image(str(out)).shape == (16, 24, 3)
    out.chmod(0o444)
    before = out.read_bytes()
    r = sdfc("render", scene, "-o", out, *SIZE, "--exposure", "1", cwd=tmp_path)
    assert r.returncode == 1 and "read-only" in r.stderr and "--force" in r.stderr
    assert len(r.stderr.splitlines()) == 1 and out.read_bytes() == before
    assert sdfc("render", scene, "-o", out, *SIZE, "--exposure", "1", "--force", "--quiet",
                cwd=tmp_path).returncode == 0
    assert out.read_bytes() != before and mode(out) == 0o444
    r = sdfc("render", scene, "-o", "/dev/null", *SIZE, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert no_temporaries(tmp_path)


def test_import_refuses_a_read_only_script(tmp_path):
    out = tmp_path / "s.sdf"
    out.write_text("old")
    out.chmod(0o444)
    r = sdfc("import", seed_scene("sphere_scene"), "-o", out, cwd=tmp_path)
    assert r.returncode == 1 and "read-only" in r.stderr and out.read_text() == "old"
    assert sdfc("import", seed_scene("sphere_scene"), "-o", out, "--force", cwd=tmp_path).returncode == 0
    assert out.read_text().startswith("#") and mode(out) == 0o444


@pytest.mark.parametrize("ext", [".png", ".jpg", ".exr", ".tif"])
def test_full_disk_keeps_the_old_image_and_fails(tmp_path, scene, ext):
    """prlimit --fsize=4096: a truncated PNG used to replace the old image with exit 0,
    a JPEG ended inside libjpeg and left its temporary file."""
    if subprocess.run(["sh", "-c", "command -v prlimit"], capture_output=True).returncode != 0:
        pytest.skip("prlimit not installed")
    out = tmp_path / f"old{ext}"
    assert sdfc("render", scene, "-o", out, "--width", 200, "--height", 150, "--quiet", cwd=tmp_path).returncode == 0
    before = out.read_bytes()
    r = sdfc("render", scene, "-o", out, "--width", 200, "--height", 150, "--exposure", "1", cwd=tmp_path,
             prefix=("prlimit", "--fsize=4096"))
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "cannot write" in r.stderr and "unchanged" in r.stderr and "Traceback" not in r.stderr
    assert out.read_bytes() == before
    assert no_temporaries(tmp_path)


def test_verification_catches_a_truncated_write(tmp_path, monkeypatch):
    """Past the size check, an encoder whose output is cut short is caught on reading it back."""
    out = tmp_path / "a.png"
    rgb = np.random.default_rng(1).random((40, 50, 3), dtype=np.float32)
    image_io.write_image(str(out), rgb)
    before = out.read_bytes()
    real = image_io._write_with_oiio

    def truncating(tmp, *args):
        real(tmp, *args)
        with open(tmp, "r+b") as fh:
            fh.truncate(os.path.getsize(tmp) // 2)

    monkeypatch.setattr(image_io, "_write_with_oiio", truncating)
    with pytest.raises(SdfcError, match="unchanged"):
        image_io.write_image(str(out), rgb * 0.5)
    assert out.read_bytes() == before and no_temporaries(tmp_path)


def test_sigkill_leaves_a_temporary_the_next_run_removes(tmp_path, scene):
    """A render killed while writing leaves its temporary; the next write in the folder
    removes it (its process is gone)."""
    code = ("import os, sys, numpy as np\n"
            "from sdfc import image_io\n"
            "from sdfc.language import files\n"
            "real = image_io._write_with_oiio\n"
            "def slow(tmp, *a):\n"
            "    real(tmp, *a); print(tmp, flush=True); import time; time.sleep(60)\n"
            "image_io._write_with_oiio = slow\n"
            f"image_io.write_image({str(tmp_path / 'k.png')!r}, np.zeros((8, 8, 3), np.float32))\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    tmp = p.stdout.readline().strip()
    assert files.TMP_MARK in os.path.basename(tmp) and os.path.exists(tmp)
    p.send_signal(signal.SIGKILL)
    p.wait()
    p.stdout.close()
    assert os.path.exists(tmp) and not (tmp_path / "k.png").exists()
    assert sdfc("render", scene, "-o", tmp_path / "next.png", *SIZE, "--quiet", cwd=tmp_path).returncode == 0
    assert not os.path.exists(tmp) and no_temporaries(tmp_path)


def test_compile_outputs_follow_the_rules(tmp_path, scene):
    from sdfc.compiler import aot

    try:
        aot.find_cc()
    except SdfcError:
        pytest.skip("no C compiler")
    obj = tmp_path / "s.o"
    r = sdfc("compile", scene, "-o", obj, *SIZE, "--quiet", cwd=tmp_path, umask=0o027)
    assert r.returncode == 0, r.stderr
    assert mode(obj) == 0o640 and mode(tmp_path / "s.h") == 0o640
    exe = tmp_path / "prog"
    assert sdfc("compile", scene, "-o", exe, *SIZE, "--quiet", cwd=tmp_path, umask=0o022).returncode == 0
    assert mode(exe) == 0o755
    exe.chmod(0o555)
    r = sdfc("compile", scene, "-o", exe, *SIZE, cwd=tmp_path)
    assert r.returncode == 1 and "read-only" in r.stderr and len(r.stderr.splitlines()) == 1
    assert sdfc("compile", scene, "-o", exe, *SIZE, "--force", "--quiet", cwd=tmp_path).returncode == 0
    assert mode(exe) == 0o555 and no_temporaries(tmp_path)


@pytest.mark.parametrize("ext", [".png", ".exr", ".tif", ".ppm"])
def test_encoder_failures_past_the_size_check_have_reasons(tmp_path, ext):
    """With the pre-flight size check out of the way, the file size limit hits inside the
    encoder: every OIIO result is checked (and the file read back), the error says why,
    and the old image stays."""
    out = tmp_path / f"old{ext}"
    code = (
        "import resource, sys, numpy as np\n"
        "from sdfc import image_io\n"
        "from sdfc.language.errors import SdfcError\n"
        "rgb = np.random.default_rng(2).random((150, 200, 3), dtype=np.float32)\n"
        f"image_io.write_image({str(out)!r}, rgb[:8, :8])\n"
        "image_io._room_for = lambda *a: None\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.RLIM_INFINITY))\n"
        "try:\n"
        f"    image_io.write_image({str(out)!r}, rgb)\n"
        "except SdfcError as e:\n"
        "    print(e); sys.exit(1)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1, (r.stdout, r.stderr)
    msg = r.stdout.strip()
    assert len(msg.splitlines()) == 1 and r.stderr == "" and ".sdfc-tmp-" not in msg, (msg, r.stderr)
    assert msg.startswith(f"sdfc: error: cannot write '{out}': ") and "unchanged" in msg, msg
    reason = msg.split(f"'{out}': ", 1)[1]
    assert len(reason) > len("; the old file, if any, is unchanged") + 3, msg
    assert image_io.read_image(str(out)).shape == (8, 8, 3)
    assert no_temporaries(tmp_path)
