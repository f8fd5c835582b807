"""A sequence compiles its kernels once, and every frame renders what the static scene of
that frame renders (the same layout, PSNR >= 60 dB); threads do not change a frame."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sdfc.animation import Sequence
from sdfc.compiler import codegen, pipeline
from sdfc.compiler.frame import frame_spec
from sdfc.runtime.library import Runtime

from scenes import SCENES, write  # noqa: E402 - tests/animation is on sys.path


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.clip(a, 0, 1), np.clip(b, 0, 1)
    mse = float(np.mean((a - b) ** 2))
    return float("inf") if mse == 0.0 else 10 * np.log10(1.0 / mse)


def static_frame(seq: Sequence, frame: int) -> np.ndarray:
    """The frame's scene with its marks dropped: every constant folded, one build of its own
    (without segment culling, which a sequence's kernels, whose bounds move, do not have)."""
    scene = dataclasses.replace(seq.scene(frame), animation=None)
    cs = pipeline.compile_scene(scene, seq.plan.with_(segments=False))
    assert cs.params is None
    s = scene.settings
    return Runtime.load().render(frame_spec(cs, s.width, s.height), threads=1).rgb


@pytest.mark.parametrize("name", ["moving_camera", "moving_objects"])
def test_a_48_frame_sequence_compiles_once_and_matches_static_frames(tmp_path, name):
    seq = Sequence(write(tmp_path, name), use_cache=False)
    assert len(seq.frames) == 48
    before = pipeline.COMPILES[0]
    images = [seq.render_frame(k, threads=1).rgb for k in seq.frames]
    assert pipeline.COMPILES[0] - before == 1
    assert seq.compiled().params is not None and len(seq.compiled().params) > 0
    # The animation moves: frames differ.
    assert not np.array_equal(images[0], images[24])
    for k in seq.frames:
        assert psnr(images[k], static_frame(seq, k)) >= 60.0, f"frame {k}"


def test_a_camera_far_from_the_origin_keeps_its_accuracy(tmp_path):
    """Camera at 1e5: the block holds camera-relative values computed in f64, so every
    frame is the static build's (which folds the same values)."""
    seq = Sequence(write(tmp_path, "far_camera"))
    for k in range(0, 48, 6):
        assert psnr(seq.render_frame(k, threads=1).rgb, static_frame(seq, k)) >= 60.0, f"frame {k}"


def test_moving_camera_reads_every_offset_and_refits_balls(tmp_path):
    seq = Sequence(write(tmp_path, "moving_camera"))
    layout = seq.compiled().params
    assert len(layout.modes) == len(seq.reference.objects)  # the camera moves: every offset varies
    assert layout.ball_slots  # 9 objects: culled clusters, refitted per frame
    seq2 = Sequence(write(tmp_path, "moving_objects"))
    modes = seq2.compiled().params.modes
    anim = seq2.reference.animation
    assert set(modes) == set(anim.objects) and not anim.camera
    assert len(anim.objects) == 3  # the ball, the turning box, the subtract; not the floor or the row


def test_frames_are_identical_with_one_and_two_threads(tmp_path):
    seq = Sequence(write(tmp_path, "moving_objects"), width=96, height=72)
    for k in (0, 17, 40):
        one = seq.render_frame(k, threads=1).rgb
        two = seq.render_frame(k, threads=2).rgb
        assert np.array_equal(one, two), f"frame {k}"


def test_every_frame_has_one_kernel_key(tmp_path):
    """The key is the reference frame's KernelInputs with slots for what varies: a
    Sequence built anywhere, for any frame, compiles the same module."""
    path = write(tmp_path, "moving_camera")
    a, b = Sequence(path), Sequence(path, frame_first=0)
    ka = codegen.kernel_inputs(a.reference, a.plan)
    kb = codegen.kernel_inputs(b.reference, b.plan)
    assert ka == kb and ka.animated is not None
    # The values of frame 30 are not in it: they come from the block.
    spec = frame_spec(a.compiled(), 48, 36, scene=a.scene(30))
    assert spec.params != frame_spec(a.compiled(), 48, 36, scene=a.scene(0)).params


def test_time_and_frame_agree(tmp_path):
    seq = Sequence(write(tmp_path, "moving_objects"))
    by_frame = seq.render_frame(12, threads=1)
    by_time = seq.render_frame(time=0.5, threads=1)
    assert by_time.frame == 12 and by_time.time == 0.5
    assert np.array_equal(by_frame.rgb, by_time.rgb)


def test_a_still_script_is_a_sequence_of_equal_frames(tmp_path):
    path = tmp_path / "still.sdf"
    path.write_text(SCENES["moving_objects"].replace("time", "0.25"), encoding="utf-8")
    seq = Sequence(path)
    assert not seq.animated and seq.compiled().params is None
    assert np.array_equal(seq.render_frame(0, threads=1).rgb, seq.render_frame(5, threads=1).rgb)


def test_a_loop_variable_named_frame_hides_the_built_in(tmp_path):
    path = tmp_path / "loopvar.sdf"
    path.write_text("for frame in 0..3 { sphere { radius 0.2  position (frame, 0, 0)  material { color (1, 1, 1) } } }",
                    encoding="utf-8")
    seq = Sequence(path)
    assert not seq.animated
    assert [o.node.transform.offset[0] for o in seq.reference.objects] == [0.0, 1.0, 2.0]


def test_a_local_sequence_plans_for_this_host(tmp_path, monkeypatch):
    """--target auto: a Sequence this process renders gets the decider's choice for the
    host (moving_objects has boxes: avx512 on an AVX-512 host), a Dask job the baseline."""
    from sdfc.compiler import jit
    from sdfc.distributed import SceneJob

    monkeypatch.setattr(jit, "host_features", lambda: frozenset({"avx2", "fma", "avx512f", "avx512vl",
                                                                 "avx512bw", "avx512dq"}))
    path = write(tmp_path, "moving_objects")
    assert Sequence(path).plan.target == "avx512"
    assert Sequence(path, target="avx2").plan.target == "avx2"
    assert dict(SceneJob.from_path(path).plan_options)["target"] == "avx2"
