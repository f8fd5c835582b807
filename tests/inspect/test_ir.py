"""`sdfc ir`: one named function per kernel, the script's objects visible by label."""
from __future__ import annotations

import re

import llvmlite.binding as llvm
import pytest

DEFINE = re.compile(r'^define\b.*@"?(\w+)"?\(', re.M)


@pytest.mark.parametrize("stage", ["raw", "opt"])
def test_one_function_per_kernel_and_it_parses(sdfc, scene_file, tmp_path, stage):
    r = sdfc("ir", scene_file, "--stage", stage, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(DEFINE.findall(r.stdout)) == ["sdfc_march", "sdfc_normal", "sdfc_shadow"]
    llvm.parse_assembly(r.stdout).verify()


@pytest.mark.parametrize("stage", ["raw", "opt"])
def test_objects_are_named_by_label(sdfc, scene_file, labels, tmp_path, stage):
    out = sdfc("ir", scene_file, "--stage", stage, cwd=tmp_path).stdout
    for label in labels:  # every object has its normal-kernel case block
        assert f'"obj.{label}"' in out, label
    march = sdfc("ir", scene_file, "--stage", stage, "--kernel", "march", cwd=tmp_path).stdout
    assert '%"sphere1@scene.sdf:5"' in march
    assert '%"id.sphere1@scene.sdf:5"' in march


def test_every_object_is_named_in_the_march_loop(sdfc, scene_file, labels, tmp_path):
    out = sdfc("ir", scene_file, "--stage", "opt", "--kernel", "march", cwd=tmp_path).stdout
    for label in labels:
        assert f'%"{label}"' in out, label


def test_kernel_filter_and_timings_on_stderr(sdfc, scene_file, tmp_path):
    r = sdfc("ir", scene_file, "--kernel", "shadow", "--timings", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert DEFINE.findall(r.stdout) == ["sdfc_shadow"]
    for stage in ("parse+check", "plan", "IR build", "verify", "optimize", "total"):
        assert stage in r.stderr, stage
    assert "IR build" not in r.stdout


def test_raw_and_opt_differ(sdfc, scene_file, tmp_path):
    raw = sdfc("ir", scene_file, "--stage", "raw", cwd=tmp_path).stdout
    opt = sdfc("ir", scene_file, "--stage", "opt", cwd=tmp_path).stdout
    assert raw != opt and len(opt) < len(raw)
