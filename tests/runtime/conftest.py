"""Fixtures for the runtime tests: the C runtime, hand-written kernels, paper scenes.

The kernels (c_kernels.c, easy_scene only) are compiled once per session into a
temporary folder; scenes and reference images come from ../shared/seed-scenes, and the
tests that need them are skipped when that folder is absent. Helpers are handed out as
fixtures (never imported from here), so this folder needs no package name.
"""
from __future__ import annotations

import ctypes
import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sdfc.runtime
from sdfc.runtime import abi
from sdfc.runtime.library import FrameSpec, Runtime

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SHARED = REPO.parent / "shared"
SEED = SHARED / "seed-scenes"
HEADER_DIR = Path(sdfc.runtime.__file__).resolve().parent
DEG = 0.0174532925199


def compile_c(source: Path, out: Path, *flags: str) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    cmd = [cc, *flags, f"-I{HEADER_DIR}", str(source), "-o", str(out), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stderr}"
    return out


class Kernels:
    """The compiled c_kernels.c: its library and the ABI functions' addresses."""

    def __init__(self, path: Path):
        self.lib = ctypes.CDLL(str(path))
        self.march = self.address("sdfc_march")
        self.shadow = self.address("sdfc_shadow")
        self.normal = self.address("sdfc_normal")
        self.march_record = self.address("sdfc_march_record")

    def address(self, name: str) -> int:
        return ctypes.cast(getattr(self.lib, name), ctypes.c_void_p).value


@pytest.fixture(scope="session")
def kernels(tmp_path_factory) -> Kernels:
    out = tmp_path_factory.mktemp("kernels") / "c_kernels.so"
    return Kernels(compile_c(HERE / "c_kernels.c", out, "-O2", "-shared", "-fPIC"))


@pytest.fixture(scope="session")
def runtime() -> Runtime:
    return Runtime.load()


def _rotation(deg):
    rx, ry, rz = (a * DEG for a in deg)
    mx = np.array([[1, 0, 0], [0, math.cos(rx), -math.sin(rx)], [0, math.sin(rx), math.cos(rx)]])
    my = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]])
    mz = np.array([[math.cos(rz), -math.sin(rz), 0], [math.sin(rz), math.cos(rz), 0], [0, 0, 1]])
    return (mz @ my @ mx).reshape(-1).tolist()


def _xyz(d):
    return (float(d["x"]), float(d["y"]), float(d["z"]))


def _paper_frame(name: str, kernels: Kernels, width=640, height=480, **changes) -> FrameSpec:
    """A FrameSpec for a paper scene rendered with the C test kernels (easy_scene geometry)."""
    path = SEED / "scenes" / f"{name}.json"
    if not path.exists():
        pytest.skip(f"{path} not found (the shared folder sits beside the repository)")
    scene = json.loads(path.read_text())
    cam = scene["camera"]
    eye = np.array(_xyz(cam["position"]))
    lights = [
        (tuple((np.array(_xyz(l["position"])) - eye).tolist()), _xyz(l["emission"]), True)
        for l in scene["pointlights"]
    ]
    materials = [
        (_xyz(o["color"]), 1.0 - float(o["reflection"]), float(o["reflection"]), float(o["shininess"]))
        for o in scene["objects"]
    ]
    reflective = any(ks > 0 for _, _, ks, _ in materials)
    effects = abi.FX_SHADOWS | ((abi.FX_SPECULAR | abi.FX_REFLECT) if reflective else 0)
    spec = FrameSpec(
        width=width, height=height, samples=2,
        camera=_rotation(_xyz(cam["rotation"])),
        tan_half_fov=math.tan(float(cam["fov"]) * 0.5 * DEG),
        materials=materials, lights=lights, effects=effects,
        march=kernels.march, shadow=kernels.shadow, normal=kernels.normal,
    )
    for key, value in changes.items():
        setattr(spec, key, value)
    return spec


def _reference_rgb8(name: str) -> np.ndarray:
    import OpenImageIO as oiio

    path = SEED / "reference" / f"{name}.png"
    if not path.exists():
        pytest.skip(f"{path} not found")
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    px = inp.read_image(oiio.UINT8)
    inp.close()
    return np.asarray(px)[..., :3]


@pytest.fixture(scope="session")
def paper_frame(kernels):
    """paper_frame(name, width=640, height=480, **FrameSpec changes) -> FrameSpec."""
    return lambda name, **kw: _paper_frame(name, kernels, **kw)


@pytest.fixture(scope="session")
def reference_rgb8():
    """reference_rgb8(name) -> uint8 H x W x 3 reference image of a paper scene."""
    return _reference_rgb8


@pytest.fixture(scope="session")
def c_compiler():
    """c_compiler(source, out, *flags) -> out, compiled against sdfc_abi.h."""
    return compile_c


@pytest.fixture(scope="session")
def header_path() -> Path:
    """sdfc_abi.h as installed with the sdfc.runtime package."""
    path = HEADER_DIR / "sdfc_abi.h"
    assert path.exists(), f"{path} missing: the package data should ship the header"
    return path
