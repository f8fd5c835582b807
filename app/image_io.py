"""Every image sdfc reads or writes goes through OpenImageIO, here.

Writes are atomic: the image goes to a temporary file beside the target (same
extension, so OIIO picks the same format) and is renamed over it only when complete,
so a failed or interrupted render never leaves a half-written file. ``check_writable``
runs before any rendering, so a bad path costs no render time.
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

from sdfc.language.errors import SdfcError, check_output_path

FLOAT_FORMATS = (".exr", ".hdr")


def _oiio():
    import OpenImageIO as oiio

    return oiio


def check_writable(path: str) -> None:
    ext = os.path.splitext(path)[1].lower()
    if not ext:
        raise SdfcError(f"output '{path}' has no extension; use .png, .exr, .tif, .jpg or .ppm")
    oiio = _oiio()
    out = oiio.ImageOutput.create(path)
    if out is None:
        oiio.geterror()
        raise SdfcError(f"cannot write '{path}': no image format for extension '{ext}'")
    check_output_path(path)


def quantize(rgb: np.ndarray) -> np.ndarray:
    """The paper's 8-bit conversion: min(1, v) * 255 truncated (negatives clamp to 0)."""
    return (np.clip(rgb, 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)


def write_image(path: str, rgb: np.ndarray) -> None:
    oiio = _oiio()
    ext = os.path.splitext(path)[1].lower()
    if ext in FLOAT_FORMATS:
        pixels, fmt = np.ascontiguousarray(rgb, dtype=np.float32), oiio.FLOAT
    else:
        pixels, fmt = quantize(rgb), oiio.UINT8
    h, w = pixels.shape[:2]
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".sdfc-", suffix=ext, dir=directory)
    os.close(fd)
    try:
        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, oiio.ImageSpec(w, h, 3, fmt)):
            raise SdfcError(f"cannot write '{path}': {oiio.geterror()}")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise SdfcError(f"cannot write '{path}': {oiio.geterror()}")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_image(path: str, float_pixels: bool = False) -> np.ndarray:
    oiio = _oiio()
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise SdfcError(f"cannot read image '{path}': {oiio.geterror()}")
    try:
        px = inp.read_image(oiio.FLOAT if float_pixels else oiio.UINT8)
    finally:
        inp.close()
    if px is None:
        raise SdfcError(f"cannot read image '{path}'")
    return np.asarray(px)[..., :3]
