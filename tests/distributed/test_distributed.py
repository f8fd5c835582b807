"""Rendering on Dask (sdfc.distributed) with a real LocalCluster of 2 worker processes on
127.0.0.1: bands, --vary frames and the frames of an animated script bit-identical to
single-process renders, the scene shipped as text (its includes, next to it or found
through --include-path, read from what the client sent, not the worker's disk), one
compile per worker (per sequence, for an animation), a worker killed mid-run losing
nothing and writing nothing twice, --resume, an error in one frame reaching the client
with its place, a scheduler that cannot be reached, and nothing listening beyond loopback.

One cluster serves the module (starting one costs seconds); the kill tests, which make
its nanny restart a worker, run last."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from sdfc import api, image_io  # noqa: E402
from sdfc.animation import Sequence  # noqa: E402
from sdfc.distributed import (  # noqa: E402
    Band, Frame, SceneJob, band_rows, connect, frame_path, local_client, render_animation, render_bands,
    render_frames,
)
from sdfc.language import load  # noqa: E402
from sdfc.language.errors import SdfcError  # noqa: E402

SCENE = """\
render { width 203 height 150 samples 2 }
camera { position (0, 1.2, 8) fov 55 }
light { position (20, 30, 20) emission (9000, 9000, 9000) }
light { position (-10, 8, 12) emission (2000, 2500, 3000) shadows false }
include "parts/materials.sdf"
plane { normal (0, 1, 0) material floor }
for i in 0..5 {
    sphere { radius 0.55 position (i * 1.25 - 2.5, 0.55, 0) material chrome }
}
box { extents (0.4, 0.4, 0.4) position (0, 0.4, 2) material matte }
"""
MATERIALS = """\
material floor { color (1, 1, 1) shininess 15 }
material chrome { color (0.9, 0.9, 1) reflection 0.6 shininess 40 }
material matte { color (0.8, 0.3, 0.2) }
"""


# An animated script whose materials are found through --include-path (../lib), not
# next to it: the camera circles, a ball bounces, a box turns (slots of every kind).
ANIMATED = """\
render { frames 0..11  fps 12  width 64  height 48  samples 1 }
include "../lib/anim_materials.sdf"
let a = time * 2 * pi / 4
camera { position (6 * sin(a), 2.5, 6 * cos(a))  look_at (0, 0.7, 0)  up (0, 1, 0)  fov 50 }
light { position (6, 10, 8)  emission (7000, 7000, 7000) }
plane { normal (0, 1, 0)  material floor }
sphere { radius 0.5  position (-1.2, 0.5 + abs(sin(time * 3)), 0)  material chrome }
group { translate (1.2, 0.6, 0)  rotate (0, time * 90, 0)
    box { extents (0.5, 0.3, 0.4)  material matte }
}
for i in 0..4 {
    sphere { radius 0.25  position (i - 1.5, 0.25, 1.8)  material matte }
}
"""
ANIM_MATERIALS = MATERIALS


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a.view(np.uint32), b.view(np.uint32))


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("dask-scene")
    (folder / "parts").mkdir()
    (folder / "parts" / "materials.sdf").write_text(MATERIALS)
    path = folder / "scene.sdf"
    path.write_text(SCENE)
    return path


@pytest.fixture(scope="module")
def anim_path(tmp_path_factory) -> Path:
    """scenes/anim.sdf, its include in lib/ (allowed by include_path=[lib])."""
    root = tmp_path_factory.mktemp("dask-anim")
    (root / "scenes").mkdir()
    (root / "lib").mkdir()
    (root / "lib" / "anim_materials.sdf").write_text(ANIM_MATERIALS)
    path = root / "scenes" / "anim.sdf"
    path.write_text(ANIMATED)
    return path


def lib_of(anim_path: Path) -> str:
    return str(anim_path.parent.parent / "lib")


@pytest.fixture(scope="module")
def anim_frames(anim_path):
    """The 12 frames rendered by one process (animation.Sequence, compiled once)."""
    seq = Sequence(anim_path, include_path=[lib_of(anim_path)])
    assert seq.animated and list(seq.frames) == list(range(12))
    return [seq.render_frame(k, threads=1).rgb for k in seq.frames]


@pytest.fixture(scope="module")
def client():
    with local_client(2) as c:
        c.wait_for_workers(2, timeout=120)
        yield c


def single_process(path, **settings) -> np.ndarray:
    scene = load(str(path), **settings)
    return api.render_scene(scene, threads=1).rgb


def test_band_rows_cover_the_image_on_tile_edges():
    assert band_rows(150, 4, 8) == [(0, 40), (40, 40), (80, 32), (112, 38)]
    assert band_rows(20, 10, 8) == [(0, 8), (8, 8), (16, 4)]  # no more bands than tile rows
    for h, n in [(1, 3), (7, 1), (1000, 24)]:
        rows = band_rows(h, n, 8)
        assert rows[0][0] == 0 and sum(r for _, r in rows) == h
        assert all(y0 % 8 == 0 for y0, _ in rows)


def test_the_job_carries_the_script_and_its_include_as_text(scene_path):
    job = SceneJob.from_path(scene_path, width=64)
    assert job.text == SCENE
    assert job.includes == ((os.path.normpath(str(scene_path.parent / "parts" / "materials.sdf")), MATERIALS),)
    assert dict(job.overrides) == {"width": 64}
    assert dict(job.plan_options)["mode"] in ("ray", "object", "mixed", "scalar")  # pinned by the client
    assert job.scene().settings.width == 64
    bad = SceneJob(job.path, job.text, (), job.overrides, job.plan_options)
    with pytest.raises(SdfcError, match="not among the files sent"):
        bad.scene()


def test_the_client_pins_the_baseline_target_unless_one_is_named(scene_path, monkeypatch):
    """Workers may be other hosts: --target auto (the default) ships avx2 even from an
    AVX-512 client; a named target is shipped as named."""
    from sdfc.compiler import jit

    monkeypatch.setattr(jit, "host_features", lambda: frozenset({"avx2", "fma", "avx512f", "avx512vl",
                                                                 "avx512bw", "avx512dq"}))
    for options in ({}, {"target": "auto"}, {"target": None}):
        assert dict(SceneJob.from_path(scene_path, plan_options=options).plan_options)["target"] == "avx2"
    job = SceneJob.from_path(scene_path, plan_options={"target": "avx512"})
    assert dict(job.plan_options)["target"] == "avx512"


def test_four_bands_are_bit_identical_to_one_process(client, scene_path, tmp_path):
    expect = single_process(scene_path)
    job = SceneJob.from_path(scene_path)
    # The include is read from the job on the workers, never from their disk.
    moved = scene_path.parent / "parts" / "materials.sdf"
    moved.rename(moved.with_suffix(".away"))
    try:
        out = tmp_path / "big.exr"
        seen = []
        rgb, report = render_bands(job, client=client, bands=4, output=str(out),
                                   progress=lambda d, t, eta: seen.append((d, t, eta)))
    finally:
        moved.with_suffix(".away").rename(moved)
    assert [type(r.unit) for r in report.results] == [Band] * 4
    assert len({r.pid for r in report.results}) == 2  # both workers took bands
    assert same_bits(rgb, expect)
    assert same_bits(image_io.read_image(str(out), float_pixels=True), expect)
    assert report.written == [str(out)]
    assert seen[0] == (0, 4, None) and seen[-1][:2] == (4, 4) and seen[-1][2] == 0.0
    # Each worker compiled once; a second job for the same scene compiles nowhere.
    assert sum(r.compiled for r in report.results) <= 2
    _, again = render_bands(job, client=client, bands=4)
    assert not any(r.compiled for r in again.results)


def test_twelve_frames_are_bit_identical_and_compile_once_per_worker(client, scene_path, tmp_path):
    greys = [k / 11 for k in range(12)]
    frames = [{"background": (g, g * 0.5, 1 - g)} for g in greys]
    job = SceneJob.from_path(scene_path, width=64, height=48)
    written = []
    report = render_frames(job, frames, str(tmp_path / "f_####.exr"), client=client, on_written=written.append)
    assert written == report.written and sorted(written) == [str(tmp_path / f"f_{k:04d}.exr") for k in range(12)]
    assert sum(r.compiled for r in report.results) <= 2  # background is a frame input
    for k, g in enumerate(greys):
        expect = single_process(scene_path, width=64, height=48, background=(g, g * 0.5, 1 - g))
        got = image_io.read_image(frame_path(str(tmp_path / "f_####.exr"), k), float_pixels=True)
        assert same_bits(got, expect), k


def test_resume_skips_frames_already_on_disk(client, scene_path, tmp_path):
    frames = [{"samples": n} for n in (1, 2, 1, 2, 1)]
    job = SceneJob.from_path(scene_path, width=40, height=30)
    pattern = str(tmp_path / "r_##.png")
    first = render_frames(job, frames[:3], pattern, client=client)
    assert len(first.written) == 3
    os.unlink(frame_path(pattern, 1))
    kept = {k: os.stat(frame_path(pattern, k)).st_mtime_ns for k in (0, 2)}
    again = render_frames(job, frames, pattern, client=client, resume=True)
    assert sorted(again.written) == [frame_path(pattern, k) for k in (1, 3, 4)]
    assert sorted(again.skipped) == [frame_path(pattern, k) for k in (0, 2)]
    assert {k: os.stat(frame_path(pattern, k)).st_mtime_ns for k in (0, 2)} == kept
    for k, n in enumerate(frames):
        s = load(str(scene_path)).settings
        expect = image_io.to_8bit(single_process(scene_path, width=40, height=30, **n), s.display, s.exposure)
        assert np.array_equal(image_io.read_image(frame_path(pattern, k)), expect), k


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sdfc(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("address, message", [
    ("nonsense", "expected an address like tcp://HOST:PORT"),
    ("tcp://127.0.0.1:notaport", "bad address"),
    ("tcp://127.0.0.1:0", "bad address"),
])
def test_a_malformed_scheduler_address_is_refused_before_any_work(address, message):
    with pytest.raises(SdfcError, match=message):
        connect(address)


def test_an_unreachable_scheduler_is_one_clear_line_and_no_file(scene_path, tmp_path):
    out = tmp_path / "never.png"
    address = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    done = sdfc("render", scene_path, "-o", out, "--scheduler", address, timeout=120)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert f"cannot reach the Dask scheduler at {address}: " in lines[0], done.stderr
    assert list(tmp_path.iterdir()) == []  # no image, no temporary file


def test_the_cli_renders_bands_and_resumes_sequences_on_a_scheduler(client, scene_path, tmp_path):
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    s = load(str(scene_path)).settings
    many = tmp_path / "many.png"
    done = sdfc("render", scene_path, "-o", many, "--scheduler", address, "--bands", "4")
    assert done.returncode == 0, done.stderr
    assert "rendered 4 bands on 2 worker(s)" in done.stdout
    expect = image_io.to_8bit(single_process(scene_path), s.display, s.exposure)
    assert np.array_equal(image_io.read_image(str(many)), expect)
    # frame 1 of three is missing: --resume renders it alone
    job = SceneJob.from_path(scene_path, width=32, height=24)
    seq = str(tmp_path / "s_###.png")
    render_frames(job, [{"samples": 1}, {"samples": 3}], seq, client=client)
    os.rename(frame_path(seq, 1), frame_path(seq, 2))
    done = sdfc("render", scene_path, "-o", seq, "--width", "32", "--height", "24", "--scheduler", address,
                "--vary", "samples=1,2,3", "--resume")
    assert done.returncode == 0 and "rendered 1 frames, 2 already on disk" in done.stdout, done.stderr
    expect = image_io.to_8bit(single_process(scene_path, width=32, height=24, samples=2), s.display, s.exposure)
    assert np.array_equal(image_io.read_image(frame_path(seq, 1)), expect)


def test_the_cli_starts_its_own_local_cluster_for_an_animation(anim_path, anim_frames, tmp_path):
    """The issue's command: `sdfc render anim.sdf -o out/frame_####.png --workers 2`, the
    script's 12 frames, its include found through --include-path; two frames already
    there are skipped (--resume) and left alone."""
    s = Sequence(anim_path, include_path=[lib_of(anim_path)]).settings
    out = tmp_path / "out"
    out.mkdir()
    pattern = str(out / "frame_####.png")
    for k in (0, 5):
        image_io.write_image(frame_path(pattern, k), anim_frames[k], s.display, s.exposure)
    kept = os.stat(frame_path(pattern, 5)).st_mtime_ns
    done = sdfc("render", anim_path, "-o", pattern, "--workers", "2", "--include-path", lib_of(anim_path),
                "--resume")
    assert done.returncode == 0, done.stderr
    assert "rendered 10 frames, 2 already on disk on 2 worker(s)" in done.stdout, done.stdout
    assert "Traceback" not in done.stderr
    assert sorted(os.listdir(out)) == [f"frame_{k:04d}.png" for k in range(12)]  # no temporary left
    assert os.stat(frame_path(pattern, 5)).st_mtime_ns == kept
    for k in range(12):
        want = image_io.to_8bit(anim_frames[k], s.display, s.exposure)
        assert np.array_equal(image_io.read_image(frame_path(pattern, k)), want), k


def test_nothing_listens_beyond_loopback(client):
    psutil = pytest.importorskip("psutil")
    pids = {os.getpid(), *client.run(os.getpid).values()}
    procs = [psutil.Process(p) for p in pids]
    procs += [c for p in list(procs) for c in p.children(recursive=True)]
    listening = [(p.pid, c.laddr) for p in procs for c in p.net_connections(kind="inet") if c.status == "LISTEN"]
    assert len(listening) >= 4  # the scheduler, its HTTP endpoint, two nannies and two workers
    assert all(addr.ip == "127.0.0.1" for _, addr in listening), listening


def test_the_python_api_renders_bands_and_sequences_with_a_client(client, scene_path, tmp_path):
    import sdfc

    rgb = sdfc.render_bands(str(scene_path), client=client, bands=3, width=64, height=40)
    assert same_bits(rgb, single_process(scene_path, width=64, height=40))
    seen = []
    report = sdfc.render_sequence(str(scene_path), str(tmp_path / "a_#.exr"), [{"exposure": 0.0}, {"samples": 1}],
                                  client=client, width=32, height=24, progress=lambda *p: seen.append(p))
    assert sorted(report.written) == [str(tmp_path / "a_0.exr"), str(tmp_path / "a_1.exr")]
    assert [p[:2] for p in seen] == [(0, 2), (1, 2), (2, 2)]
    got = image_io.read_image(str(tmp_path / "a_1.exr"), float_pixels=True)
    assert same_bits(got, single_process(scene_path, width=32, height=24, samples=1))
    again = sdfc.render_sequence(str(scene_path), str(tmp_path / "a_#.exr"), [{}, {}], client=client,
                                 width=32, height=24, resume=True)
    assert again.written == [] and len(again.skipped) == 2


def test_an_animated_sequence_on_two_workers_is_the_single_process_render(client, anim_path, anim_frames,
                                                                          tmp_path):
    """12 frames of an animated script, one unit each, through the public API: every
    frame bit-identical to one process's Sequence; each worker that rendered compiled
    the sequence's kernels exactly once; the include came from the job, not the disk;
    --resume renders only what is missing."""
    import sdfc

    lib = anim_path.parent.parent / "lib"
    pattern = str(tmp_path / "anim_####.exr")
    with pytest.raises(SdfcError, match="outside the script's folder"):
        SceneJob.from_path(anim_path)  # without the include path the include is refused
    job = SceneJob.from_path(anim_path, include_path=[lib])
    assert job.include_path == (str(lib),) and [p for p, _ in job.includes] == [str(lib / "anim_materials.sdf")]
    lib.rename(lib.with_name("lib-away"))  # the workers cannot read it; the client already did
    try:
        report = render_animation(job, pattern, client=client)
    finally:
        lib.with_name("lib-away").rename(lib)
    assert sorted(report.written) == [frame_path(pattern, k) for k in range(12)]
    assert all(isinstance(r.unit, Frame) and r.unit.animated for r in report.results)
    by_pid = {}
    for r in report.results:
        by_pid.setdefault(r.pid, []).append(r.compiled)
    assert all(sum(c) == 1 for c in by_pid.values()), by_pid  # once per worker, kept for its frames
    for k in range(12):
        assert same_bits(image_io.read_image(frame_path(pattern, k), float_pixels=True), anim_frames[k]), k
    # The same sequence again, through sdfc.render_sequence: 3 frames missing, the rest
    # skipped; no worker compiles again (each keeps the sequence).
    for k in (2, 7, 11):
        os.unlink(frame_path(pattern, k))
    kept = os.stat(frame_path(pattern, 0)).st_mtime_ns
    again = sdfc.render_sequence(str(anim_path), pattern, client=client, resume=True, include_path=[str(lib)])
    assert sorted(again.written) == [frame_path(pattern, k) for k in (2, 7, 11)] and len(again.skipped) == 9
    assert not any(r.compiled for r in again.results)
    assert os.stat(frame_path(pattern, 0)).st_mtime_ns == kept
    for k in (2, 7, 11):
        assert same_bits(image_io.read_image(frame_path(pattern, k), float_pixels=True), anim_frames[k]), k
    with pytest.raises(SdfcError, match="not a mix"):
        sdfc.render_sequence(str(anim_path), pattern, [1, {"samples": 2}], client=client, include_path=[str(lib)])


def test_animated_frames_to_png_ship_8_bit_codes_and_take_frames_and_times(client, anim_path, anim_frames,
                                                                         tmp_path):
    job = SceneJob.from_path(anim_path, include_path=[lib_of(anim_path)])
    s = job.scene().settings
    report = render_animation(job, str(tmp_path / "p_##.png"), [3, 9], client=client)
    assert sorted(report.written) == [str(tmp_path / "p_03.png"), str(tmp_path / "p_09.png")]
    assert all(r.rgb.dtype == np.uint8 for r in report.results)  # a quarter of float32's bytes
    for k in (3, 9):
        want = image_io.to_8bit(anim_frames[k], s.display, s.exposure)
        assert np.array_equal(image_io.read_image(str(tmp_path / f"p_{k:02d}.png")), want), k
    # time 0.5 s at 12 fps is frame 6 (written under its number), to a plain name
    one = render_animation(job, str(tmp_path / "at.exr"), time=0.5, client=client)
    assert one.written == [str(tmp_path / "at.exr")]
    assert same_bits(image_io.read_image(str(tmp_path / "at.exr"), float_pixels=True), anim_frames[6])
    with pytest.raises(SdfcError, match="need a run of '#'"):
        render_animation(job, str(tmp_path / "plain.png"), [1, 2], client=client)


def test_an_error_in_one_frame_on_a_worker_reaches_the_client_with_its_place(client, tmp_path):
    path = tmp_path / "shrinks.sdf"
    path.write_text("render { frames 0..11  fps 12  width 16  height 12  samples 1 }\n"
                    "camera { position (0, 2, 6)  look_at (0, 0.5, 0) }\n"
                    "light { position (5, 8, 6)  emission (6000, 6000, 6000) }\n"
                    "sphere { radius 0.5 - time  position (0, 0.5, 0)  material { color (1, 1, 1) } }\n")
    job = SceneJob.from_path(path)  # frame 0 is fine: the client cannot know
    with pytest.raises(SdfcError) as err:
        render_animation(job, str(tmp_path / "s_##.png"), client=client)
    assert str(err.value).startswith(f"{path}:4:17: error: sphere radius must be > 0"), str(err.value)
    assert not [p for p in os.listdir(tmp_path) if not p.endswith((".sdf", ".png"))]  # no temporary file


def test_the_cli_renders_an_animation_on_a_scheduler_with_an_include_path(client, anim_path, anim_frames,
                                                                          tmp_path):
    address = client.scheduler.address
    s = Sequence(anim_path, include_path=[lib_of(anim_path)]).settings
    out = tmp_path / "cli_####.png"
    done = sdfc("render", anim_path, "-o", out, "--frames", "4..7", "--scheduler", address)
    assert done.returncode == 1 and "outside the script's folder" in done.stderr  # no --include-path
    assert "Traceback" not in done.stderr and list(tmp_path.iterdir()) == []
    done = sdfc("render", anim_path, "-o", out, "--frames", "4..7", "--scheduler", address,
                "--include-path", lib_of(anim_path))
    assert done.returncode == 0, done.stderr
    assert "rendered 4 frames on" in done.stdout, done.stdout
    for k in range(4, 8):
        want = image_io.to_8bit(anim_frames[k], s.display, s.exposure)
        assert np.array_equal(image_io.read_image(frame_path(str(out), k)), want), k
    done = sdfc("render", anim_path, "-o", out, "--frames", "4..8", "--scheduler", address, "--resume",
                "--include-path", lib_of(anim_path), "--bands", "2")
    assert done.returncode == 1 and "--bands is for one still image" in done.stderr, done.stderr


def test_a_worker_killed_mid_run_loses_no_frame_and_writes_none_twice(client, scene_path, tmp_path):
    """SIGKILL a worker while both are busy: Dask runs its units again on the other
    worker (or the restarted one); every frame is written once and is right."""
    frames = [{"background": (k / 11, 0.2, 0.3)} for k in range(12)]
    job = SceneJob.from_path(scene_path, width=160, height=120, samples=3)
    pattern = str(tmp_path / "k_####.exr")
    pids = client.run(os.getpid)  # worker address -> pid
    killed = {}

    def kill_the_other(done, total, eta):
        if done == 1 and not killed:
            busy = [addr for addr, tasks in client.processing().items() if tasks]
            victim = busy[0] if busy else next(iter(pids))
            os.kill(pids[victim], signal.SIGKILL)
            killed[victim] = time.monotonic()

    written = []
    report = render_frames(job, frames, pattern, client=client, progress=kill_the_other,
                           on_written=written.append)
    assert killed, "the kill never happened"
    victim = next(iter(killed))
    with pytest.raises(ProcessLookupError):
        os.kill(pids[victim], 0)  # it is really dead
    assert len(written) == 12 and len(set(written)) == 12
    assert sorted(r.unit.index for r in report.results) == list(range(12))
    for k, changes in enumerate(frames):
        expect = single_process(scene_path, width=160, height=120, samples=3, **changes)
        assert same_bits(image_io.read_image(frame_path(pattern, k), float_pixels=True), expect), k


def test_a_sequence_without_a_cluster_renders_here_and_resumes(scene_path, tmp_path, capsys):
    from sdfc.cli.main import main

    seq = str(tmp_path / "h_##.exr")
    args = ["render", str(scene_path), "-o", seq, "--width", "24", "--height", "16", "--vary",
            "background=(0, 0, 0),(0.5, 0.5, 0.5),(1, 1, 1)"]
    assert main(args) == 0
    assert "rendered 3 frames on 1 worker(s)" in capsys.readouterr().out
    for k, g in enumerate((0.0, 0.5, 1.0)):
        expect = single_process(scene_path, width=24, height=16, background=(g, g, g))
        assert same_bits(image_io.read_image(frame_path(seq, k), float_pixels=True), expect), k
    assert main(args + ["--resume"]) == 0
    assert "rendered 0 frames, 3 already on disk" in capsys.readouterr().out
    assert main(["render", str(scene_path), "-o", str(tmp_path / "x.png"), "--vary", "samples=1,2"]) == 1
    assert "one run of '#'" in capsys.readouterr().err


def test_a_worker_killed_during_an_animated_sequence_loses_no_frame(client, anim_path, tmp_path):
    """The same for the frames of an animation: the units of the killed worker run again
    (on the other worker, or on the restarted one, which compiles the sequence anew)."""
    client.wait_for_workers(2, timeout=120)  # the previous test's victim is back
    lib = lib_of(anim_path)
    size = dict(width=160, height=120, samples=2)
    job = SceneJob.from_path(anim_path, include_path=[lib], **size)
    pattern = str(tmp_path / "ka_####.exr")
    pids = client.run(os.getpid)
    killed = {}

    def kill_one(done, total, eta):
        if done == 1 and not killed:
            busy = [addr for addr, tasks in client.processing().items() if tasks]
            victim = busy[0] if busy else next(iter(pids))
            os.kill(pids[victim], signal.SIGKILL)
            killed[victim] = True

    written = []
    report = render_animation(job, pattern, client=client, progress=kill_one, on_written=written.append)
    assert killed, "the kill never happened"
    with pytest.raises(ProcessLookupError):
        os.kill(pids[next(iter(killed))], 0)
    assert len(written) == 12 and len(set(written)) == 12
    assert sorted(r.unit.index for r in report.results) == list(range(12))
    seq = Sequence(anim_path, include_path=[lib], **size)
    for k in range(12):
        got = image_io.read_image(frame_path(pattern, k), float_pixels=True)
        assert same_bits(got, seq.render_frame(k, threads=1).rgb), k


def test_workers_write_their_frames_to_a_shared_folder_when_asked(client, anim_path, tmp_path):
    """--worker-writes: each worker writes its frames itself, atomically (here the folder
    is shared because the cluster is local); no pixels come back, and the files are
    byte-identical to the ones the client writes."""
    import sdfc

    lib = lib_of(anim_path)
    job = SceneJob.from_path(anim_path, include_path=[lib])
    by_workers, by_client = str(tmp_path / "w_####.png"), str(tmp_path / "c_####.png")
    report = render_animation(job, by_workers, frames=range(4), client=client, worker_writes=True)
    assert sorted(r.unit.index for r in report.results) == [0, 1, 2, 3]
    assert all(r.rgb.size == 0 for r in report.results)  # nothing shipped back
    render_animation(job, by_client, frames=range(4), client=client)
    for k in range(4):
        assert Path(frame_path(by_workers, k)).read_bytes() == Path(frame_path(by_client, k)).read_bytes(), k
    # a vary sequence too, through the API
    again = sdfc.render_sequence(str(anim_path), str(tmp_path / "v_#.png"), [{"samples": 1}, {"samples": 2}],
                                 client=client, include_path=[lib], worker_writes=True)
    assert sorted(Path(p).name for p in again.written) == ["v_0.png", "v_1.png"]


def test_worker_writes_needs_a_sequence_on_dask(anim_path, scene_path, tmp_path):
    for args, message in (
        (["render", str(anim_path), "-o", str(tmp_path / "f_####.png"), "--worker-writes"],
         "--worker-writes is for a sequence on Dask"),
        (["render", str(scene_path), "-o", str(tmp_path / "still.png"), "--workers", "1", "--worker-writes"],
         "--worker-writes is for a sequence of frames"),
    ):
        out = subprocess.run([sys.executable, "-m", "sdfc", *args], capture_output=True, text=True, timeout=120)
        assert out.returncode == 1 and message in out.stderr and "Traceback" not in out.stderr, out.stderr
