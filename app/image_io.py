"""Every image sdfc reads or writes goes through OpenImageIO, here.

**Display transforms** (``display`` / ``exposure`` render settings, ``--display``,
``--exposure``) turn the renderer's linear, unclamped radiance into 8-bit codes:

- ``linear``: the paper's conversion, ``trunc(min(1, v * 2^EV) * 255)``, no gamma. The
  default for the paper's JSON scenes, and what the accuracy study and the reference
  checks compare. Files are tagged linear (an 8-bit PNG gets ``gAMA`` 1.0 and no
  ``sRGB`` chunk), so they claim nothing they do not hold.
- ``srgb``: ``v * 2^EV`` clamped to [0, 1], then OpenImageIO's colour management
  (``ImageBufAlgo.colorconvert`` from ``lin_rec709_scene`` to ``srgb_rec709_scene``),
  rounded; tagged sRGB.
- ``filmic`` (the default for ``.sdf`` scripts): a filmic tone curve with a soft toe and
  a shoulder that rolls highlights off instead of clipping them (``x (2.51 x + 0.03) /
  (x (2.43 x + 0.59) + 0.14)``, a published fit of the ACES reference rendering), then
  the same sRGB encoding; tagged sRGB.

Float formats (``.exr``, ``.hdr``) always hold the linear radiance, unexposed and
unclamped, tagged ``lin_rec709_scene``; the display transform is for 8-bit files.

**Writes** go through ``sdfc.language.files.atomic_write`` (umask, kept mode, symlinks,
read-only targets, devices) and are verified before the old file is replaced: every
OpenImageIO result is checked, the temporary file is read back (pixel for pixel for
lossless formats), and there must be room for the uncompressed image before an encoder
starts (libjpeg ends the process on a full disk instead of reporting it).
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import resource
from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, Optional, Sequence, Tuple

# numpy is imported where arrays are made: a render to an 8-bit file with the linear
# display encodes in C (sdfc_encode_linear8) and writes and verifies the bytes as they
# are, so `sdfc render scene.json -o out.png` on a cache hit loads no numpy.
if TYPE_CHECKING:
    import numpy as np

# The formats and displays by name (what the command line offers) live in sdfc.formats,
# apart from the pixel work, so building the command line's parser loads no numpy.
from sdfc.formats import DEVICE_FORMAT, DISPLAYS, FLOAT_FORMATS, FORMATS, format_list  # noqa: F401 - re-exported
from sdfc.language import files
from sdfc.language.errors import SdfcError

LINEAR_SPACE = "lin_rec709_scene"
SRGB_SPACE = "srgb_rec709_scene"


def _oiio():
    import OpenImageIO as oiio

    return oiio


def _extension(path: str, target: Optional[files.Target] = None) -> str:
    ext = os.path.splitext(path)[1].lower()
    if not ext and target is not None and target.special:
        return DEVICE_FORMAT
    return ext


def check_writable(path: str, force: Optional[bool] = None) -> files.Target:
    """An error before any rendering when ``path`` cannot take an image."""
    target = files.check_target(path, force)
    ext = _extension(path, target)
    if not ext:
        raise SdfcError(f"output '{path}' has no extension; use one of {format_list()}")
    if ext not in FORMATS:
        raise SdfcError(f"cannot write '{path}': no image format for extension '{ext}'; use one of {format_list()}")
    return target


# -- display transforms --------------------------------------------------------------


def quantize(rgb: np.ndarray) -> np.ndarray:
    """The paper's 8-bit conversion: min(1, v) * 255 truncated (negatives and NaN to 0)."""
    import numpy as np

    v = np.nan_to_num(np.asarray(rgb, dtype=np.float32), nan=0.0, posinf=1.0, neginf=0.0)
    return (np.clip(v, 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)


def filmic_curve(x: np.ndarray) -> np.ndarray:
    """The filmic tone curve on linear values (>= 0): 0 -> 0, 0.18 -> 0.267, 1 -> 0.80,
    approaching 1 (reached at about 10 and clamped there)."""
    import numpy as np

    x = np.maximum(np.asarray(x, dtype=np.float32), 0.0)
    y = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14)
    return np.clip(y, 0.0, 1.0).astype(np.float32)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1], by OpenImageIO's colour management."""
    import numpy as np

    oiio = _oiio()
    px = np.ascontiguousarray(np.clip(linear, 0.0, 1.0), dtype=np.float32)
    h, w = px.shape[:2]
    channels = px.shape[2] if px.ndim == 3 else 1
    src = oiio.ImageBuf(oiio.ImageSpec(w, h, channels, oiio.FLOAT))
    src.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, channels), px)
    dst = oiio.ImageBufAlgo.colorconvert(src, LINEAR_SPACE, SRGB_SPACE)
    if dst.has_error:
        raise SdfcError(f"colour conversion to sRGB failed: {dst.geterror()}")
    out = np.asarray(dst.get_pixels(oiio.FLOAT)).reshape(px.shape)
    return np.clip(out, 0.0, 1.0)


def display_values(rgb: np.ndarray, display: str, exposure: float = 0.0) -> np.ndarray:
    """Display-encoded values in [0, 1] (float), as the 8-bit file will hold them."""
    import numpy as np

    if display not in DISPLAYS:
        raise SdfcError(f"unknown display '{display}'; expected linear, srgb or filmic")
    v = np.nan_to_num(np.asarray(rgb, dtype=np.float32), nan=0.0, posinf=1e30, neginf=0.0)
    if exposure:
        v = v * np.float32(2.0 ** exposure)
    if display == "linear":
        return np.clip(v, 0.0, 1.0)
    if display == "filmic":
        v = filmic_curve(v)
    return srgb_encode(v)


def to_8bit(rgb: np.ndarray, display: str = "linear", exposure: float = 0.0) -> np.ndarray:
    """8-bit codes: ``linear`` truncates as the paper; the sRGB transforms round."""
    import numpy as np

    if display == "linear":
        v = np.asarray(rgb, dtype=np.float32)
        if exposure:
            with np.errstate(over="ignore"):  # a radiance past f32 times 2^EV is +inf: white, as in C
                v = v * np.float32(2.0 ** exposure)
        return quantize(v)
    return (display_values(rgb, display, exposure) * np.float32(255.0) + np.float32(0.5)).astype(np.uint8)


def colour_space(ext: str, display: str) -> str:
    """The tag a file of this format and transform carries."""
    if FORMATS[ext][1] or display == "linear":
        return LINEAR_SPACE
    return SRGB_SPACE


# -- writing -------------------------------------------------------------------------


def _room_for(path: str, directory: str, nbytes: int) -> None:
    """Refuse before encoding when the uncompressed image cannot fit (file size limit or
    free space): a full disk makes some encoders end the process."""
    need = nbytes + 65536
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY and soft < need:
        raise SdfcError(f"cannot write '{path}': the file size limit ({soft} bytes) is below the "
                        f"{need} bytes the image may need; the old file, if any, is unchanged")
    try:
        st = os.statvfs(directory)
    except OSError:
        return
    free = st.f_bavail * st.f_frsize
    if free < need:
        raise SdfcError(f"cannot write '{path}': {free} bytes free on the disk, the image may need "
                        f"{need}; the old file, if any, is unchanged")


def _one_line(why: str, tmp: str, path: str) -> str:
    """An OpenImageIO message as one line, naming the target rather than the temporary."""
    return " ".join(why.replace(tmp, path).split())


@contextlib.contextmanager
def _quiet_stderr():
    """Codec libraries print their own complaints about a damaged file to fd 2; the
    message that matters comes back through OIIO's error, so they are dropped."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


def _channels_array(channels: Sequence[np.ndarray]) -> np.ndarray:
    import numpy as np

    return np.ascontiguousarray(np.concatenate([c.reshape(c.shape[0], c.shape[1], -1) for c in channels], axis=2))


def _write_with_oiio(tmp: str, path: str, pixels, shape: Tuple[int, int, int], names: Sequence[str],
                     fmt, attributes: Dict[str, object]) -> None:
    """``pixels``: a C-contiguous H x W x n buffer (a numpy array, or a memoryview)."""
    oiio = _oiio()
    h, w, n = shape
    spec = oiio.ImageSpec(w, h, n, fmt)
    spec.channelnames = tuple(names)
    for key, value in attributes.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(tmp)
    if out is None:
        raise SdfcError(f"cannot write '{path}': {oiio.geterror() or 'no writer for this format'}")
    if not out.open(tmp, spec):
        raise SdfcError(f"cannot write '{path}': {out.geterror() or oiio.geterror() or 'the file did not open'}")
    ok = out.write_image(pixels)
    why = out.geterror() if not ok else ""
    closed = out.close()
    why = why or (out.geterror() if not closed else "")
    if not ok or not closed:
        why = _one_line(why or oiio.geterror() or "the encoder failed", tmp, path)
        raise SdfcError(f"cannot write '{path}': {why}; the old file, if any, is unchanged")


def _verify(tmp: str, path: str, expected: np.ndarray, names: Sequence[str], lossless: bool) -> None:
    """Read the written file back: complete, the right size, the same pixels if lossless."""
    import numpy as np

    oiio = _oiio()
    size = os.path.getsize(tmp)
    with _quiet_stderr():
        inp = oiio.ImageInput.open(tmp)
        if inp is None or size == 0:
            oiio.geterror()
            raise SdfcError(f"cannot write '{path}': the written file ({size} bytes) does not read back; "
                            f"the disk may be full; the old file, if any, is unchanged")
        try:
            spec = inp.spec()
            px = inp.read_image(0, 0, 0, spec.nchannels,
                                oiio.FLOAT if expected.dtype == np.float32 else oiio.UINT8)
            why = _one_line(inp.geterror(), tmp, path) if px is None else ""
        finally:
            inp.close()
    h, w, n = expected.shape
    if px is None or (spec.width, spec.height) != (w, h) or spec.nchannels < min(n, 3):
        raise SdfcError(f"cannot write '{path}': the written file is incomplete ({size} bytes"
                        f"{': ' + why if why else ''}); the disk may be full; the old file, if any, is unchanged")
    if lossless:
        got = np.asarray(px).reshape(h, w, -1)
        order = list(spec.channelnames)
        if len(names) == n and all(name in order for name in names):
            got = got[..., [order.index(name) for name in names]]  # EXR stores channels sorted
        else:
            got = got[..., :n]
        if got.shape != expected.shape or not np.array_equal(got, expected, equal_nan=expected.dtype == np.float32):
            raise SdfcError(f"cannot write '{path}': the written file does not hold the image; "
                            f"the old file, if any, is unchanged")


def write_channels(path: str, channels: Sequence[np.ndarray], names: Sequence[str], *,
                   float_pixels: bool, colour: str, force: Optional[bool] = None) -> None:
    """Write H x W (x k) arrays as one image with the given channel names, atomically
    and verified. 8-bit channels must already be uint8."""
    import numpy as np

    oiio = _oiio()
    target = check_writable(path, force)
    ext = _extension(path, target)
    _, _, lossless = FORMATS[ext]
    dtype = np.float32 if float_pixels else np.uint8
    expected = _channels_array([np.asarray(c, dtype=dtype) for c in channels])
    _room_for(path, _folder_of(target), expected.nbytes)
    fmt = oiio.FLOAT if float_pixels else oiio.UINT8
    attributes = _attributes(ext, colour)
    files.atomic_write(
        path,
        lambda tmp: _write_with_oiio(tmp, path, expected, expected.shape, names, fmt, attributes),
        ext=ext,
        verify=lambda tmp: _verify(tmp, path, expected, names, lossless),
        force=force,
    )


def _folder_of(target: files.Target) -> str:
    if target.special:
        import tempfile

        return tempfile.gettempdir()
    return os.path.dirname(target.real)


#: PNG rows are filtered with Sub alone (libpng's PNG_FILTER_SUB) at zlib's default level,
#: not libpng's default of trying all five filters on every row: on the paper's and the
#: showcase images at 640x480 that writes in 0.55-0.8x the time, in files 0.9-1.05x
#: the size (bench/results/latency.md, "PNG filters").
PNG_FILTER_SUB = 16


def _attributes(ext: str, colour: str) -> Dict[str, object]:
    attributes: Dict[str, object] = {"oiio:ColorSpace": colour}
    if ext in (".tif", ".tiff", ".exr"):
        attributes["Software"] = "sdfc"
    if ext == ".png":
        attributes["png:filter"] = PNG_FILTER_SUB
    return attributes


@dataclass
class Codes:
    """A rendered image through its display transform: 8-bit RGB codes, row-major
    H x W x 3 (``data``: bytes-like, or a numpy uint8 array), with the fractions of its
    pixels that are black (all three codes 0) and that have a clipped (255) channel."""

    data: object
    width: int
    height: int
    display: str
    black: float
    clipped: float

    def buffer(self) -> memoryview:
        """The codes as a C-contiguous H x W x 3 memoryview of bytes."""
        data = self.data
        if not isinstance(data, (bytes, bytearray, memoryview)):
            import numpy as np

            data = np.ascontiguousarray(data, dtype=np.uint8)
        return memoryview(data).cast("B").cast("B", (self.height, self.width, 3))

    def array(self) -> np.ndarray:
        import numpy as np

        if isinstance(self.data, np.ndarray):
            return self.data
        return np.frombuffer(self.data, dtype=np.uint8).reshape(self.height, self.width, 3)


def encode_8bit(pixels, display: str = "linear", exposure: float = 0.0) -> Codes:
    """``to_8bit`` of a render's image (a runtime ``Pixels`` or a float array), once, for
    both the file and the CLI's exposure hint. The linear display of a ``Pixels`` is the
    C runtime's (sdfc_encode_linear8: the same truncation as ``quantize``, no numpy)."""
    from sdfc.runtime.library import Pixels, Runtime, as_array

    if display not in DISPLAYS:
        raise SdfcError(f"unknown display '{display}'; expected linear, srgb or filmic")
    if isinstance(pixels, Pixels) and display == "linear":
        h, w, _ = pixels.shape
        data, black, clipped = Runtime.load().encode_linear8(pixels, 2.0 ** exposure if exposure else 1.0)
        n = max(1, w * h)
        return Codes(data, w, h, display, black / n, clipped / n)
    px = to_8bit(as_array(pixels), display, exposure)
    h, w = px.shape[:2]
    top = px.max(axis=2)
    n = max(1, w * h)
    return Codes(px, w, h, display, float((top == 0).sum()) / n, float((top == 255).sum()) / n)


def _verify_codes(tmp: str, path: str, codes: Codes, lossless: bool) -> None:
    """``_verify`` for 8-bit codes, without numpy: the file reads back whole at the right
    size, and (lossless formats) its pixels' SHA-1 is that of the codes."""
    oiio = _oiio()
    size = os.path.getsize(tmp)
    with _quiet_stderr():
        buf = oiio.ImageBuf(tmp)
        ok = size > 0 and buf.read(0, 0, True, oiio.UINT8)
        spec = buf.spec()
        why = _one_line(buf.geterror(), tmp, path) if not ok else ""
        digest = oiio.ImageBufAlgo.computePixelHashSHA1(buf) if ok and lossless else ""
    if not ok or (spec.width, spec.height) != (codes.width, codes.height) or spec.nchannels < 3:
        raise SdfcError(f"cannot write '{path}': the written file is incomplete ({size} bytes"
                        f"{': ' + why if why else ''}); the disk may be full; the old file, if any, is unchanged")
    if lossless and (spec.nchannels != 3 or digest.upper() != hashlib.sha1(codes.buffer()).hexdigest().upper()):
        raise SdfcError(f"cannot write '{path}': the written file does not hold the image; "
                        f"the old file, if any, is unchanged")


def write_codes(path: str, codes: Codes, *, force: Optional[bool] = None) -> None:
    """8-bit codes (``encode_8bit``) to an 8-bit format, atomically and verified, tagged
    with their display's colour space."""
    oiio = _oiio()
    target = check_writable(path, force)
    ext = _extension(path, target)
    _, floats, lossless = FORMATS[ext]
    if floats:
        raise SdfcError(f"'{path}' holds float radiance; 8-bit codes cannot be written to it")
    pixels = codes.buffer()
    _room_for(path, _folder_of(target), pixels.nbytes)
    shape = (codes.height, codes.width, 3)
    attributes = _attributes(ext, colour_space(ext, codes.display))
    files.atomic_write(
        path,
        lambda tmp: _write_with_oiio(tmp, path, pixels, shape, ["R", "G", "B"], oiio.UINT8, attributes),
        ext=ext,
        verify=lambda tmp: _verify_codes(tmp, path, codes, lossless),
        force=force,
    )


def warm_up() -> None:
    """Load what every write needs (OpenImageIO, and its colour configuration, which
    the colour-space tag of any format reads), to be done while the render runs
    (api.render_scene's ``while_rendering``): the ~0.1 s they take is then hidden behind
    the render instead of added after it."""
    oiio = _oiio()
    oiio.equivalent_colorspace(LINEAR_SPACE, SRGB_SPACE)


def holds_floats(path: str) -> bool:
    """The file at ``path`` (by its extension; a device: PNG) stores float radiance, not
    8-bit codes (``write_image`` accepts either for it: codes are ``to_8bit``'s)."""
    return FORMATS[_extension(path, check_writable(path))][1]


def write_image(path: str, rgb: np.ndarray, display: str = "linear", exposure: float = 0.0, *,
                extra: Optional[Dict[str, np.ndarray]] = None, force: Optional[bool] = None) -> None:
    """The rendered ``rgb`` (float32 H x W x 3, linear) to ``path``: float formats hold it
    as is (tagged linear), 8-bit formats through the display transform (or ``rgb`` is
    already its 8-bit codes, uint8 from ``to_8bit``: a Dask worker ships those). ``extra`` adds
    float channels by name (AOVs) to a float image."""
    target = check_writable(path, force)
    ext = _extension(path, target)
    if isinstance(rgb, Codes):
        if extra:
            raise SdfcError(f"'{path}' holds 8 bits per channel; extra channels need a float format (.exr)")
        write_codes(path, rgb, force=force)
        return
    if not FORMATS[ext][1] and not extra:
        from sdfc.runtime.library import Pixels

        if isinstance(rgb, Pixels):
            write_codes(path, encode_8bit(rgb, display, exposure), force=force)
            return
    import numpy as np

    from sdfc.runtime.library import as_array

    rgb = as_array(rgb)
    codes = np.asarray(rgb).dtype == np.uint8  # already through the display transform (to_8bit)
    if FORMATS[ext][1]:
        if codes:
            raise SdfcError(f"'{path}' holds float radiance; 8-bit codes cannot be written to it")
        channels, names = [np.asarray(rgb, dtype=np.float32)], ["R", "G", "B"]
        for name, values in (extra or {}).items():
            channels.append(np.asarray(values, dtype=np.float32))
            names.append(name)
        write_channels(path, channels, names, float_pixels=True, colour=LINEAR_SPACE, force=force)
    else:
        if extra:
            raise SdfcError(f"'{path}' holds 8 bits per channel; extra channels need a float format (.exr)")
        write_channels(path, [rgb if codes else to_8bit(rgb, display, exposure)], ["R", "G", "B"], float_pixels=False,
                       colour=colour_space(ext, display), force=force)


def read_image(path: str, float_pixels: bool = False) -> np.ndarray:
    import numpy as np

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


def read_channels(path: str) -> Tuple[Dict[str, np.ndarray], Dict[str, str]]:
    """Every channel of an image by name (float), and its string attributes."""
    import numpy as np

    oiio = _oiio()
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise SdfcError(f"cannot read image '{path}': {oiio.geterror()}")
    try:
        spec = inp.spec()
        px = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
    finally:
        inp.close()
    if px is None:
        raise SdfcError(f"cannot read image '{path}'")
    px = np.asarray(px).reshape(spec.height, spec.width, spec.nchannels)
    attrs = {a.name: str(a.value) for a in spec.extra_attribs}
    return {name: px[..., i] for i, name in enumerate(spec.channelnames)}, attrs
