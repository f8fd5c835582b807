"""Display transforms (linear = the paper's conversion, srgb and filmic through
OpenImageIO's colour management, exposure in stops) and the colour tags each written
format carries, read back with OpenImageIO."""
from __future__ import annotations

import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from paths import seed_scene
from sdfc import image_io
from sdfc.language import load, parse_string
from sdfc.language.errors import SdfcError

SCENE = """camera { position (0, 1, 6) look_at (0, 0.8, 0) fov 50 }
light { position (4, 6, 5) emission (3000, 3000, 3000) }
plane { normal (0, 1, 0) material { color (0.8, 0.8, 0.8) } }
sphere { radius 1 position (0, 1, 0) material { color (1, 0.2, 0.2) } }
"""


def sdfc(*args, cwd):
    return subprocess.run([sys.executable, "-m", "sdfc", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


def px(v):
    return np.full((1, 1, 3), v, dtype=np.float32)


def srgb_reference(v):
    """The sRGB transfer function as IEC 61966-2-1 defines it, for checking OIIO's."""
    v = np.clip(v, 0.0, 1.0)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)


def test_known_linear_values_map_to_their_srgb_codes():
    assert image_io.to_8bit(px(0.18), "srgb")[0, 0, 0] == 118  # mid-grey: sRGB 0.4614
    assert image_io.to_8bit(px(0.5), "srgb")[0, 0, 0] == 188
    assert image_io.to_8bit(px(0.0), "srgb")[0, 0, 0] == 0
    assert image_io.to_8bit(px(1.0), "srgb")[0, 0, 0] == 255
    assert image_io.to_8bit(px(7.0), "srgb")[0, 0, 0] == 255
    ramp = np.linspace(0, 1, 1001, dtype=np.float32).reshape(1, -1, 1).repeat(3, axis=2)
    got = image_io.display_values(ramp, "srgb")
    assert np.abs(got - srgb_reference(ramp)).max() < 2e-4


def test_linear_is_the_papers_conversion():
    rng = np.random.default_rng(3)
    rgb = rng.random((20, 30, 3), dtype=np.float32) * 1.5
    assert np.array_equal(image_io.to_8bit(rgb, "linear"), image_io.quantize(rgb))
    assert image_io.to_8bit(px(0.5), "linear")[0, 0, 0] == 127  # truncated, no gamma
    from sdfc.runtime.library import to_rgb8

    assert np.array_equal(image_io.to_8bit(rgb, "linear"), to_rgb8(rgb))


def test_exposure_is_in_stops():
    assert image_io.to_8bit(px(0.09), "srgb", 1.0)[0, 0, 0] == image_io.to_8bit(px(0.18), "srgb")[0, 0, 0]
    assert image_io.to_8bit(px(0.5), "linear", -1.0)[0, 0, 0] == 63


def test_exposure_past_the_float_range_is_white_without_a_warning():
    import warnings

    rgb = np.array([[[3e38, 1.0, 0.0]]], dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        codes = image_io.to_8bit(rgb, "linear", exposure=4.0)
    assert codes.tolist() == [[[255, 255, 0]]]


def test_filmic_rolls_highlights_off():
    x = np.array([0.0, 0.01, 0.18, 1.0, 4.0, 16.0, 1e6], dtype=np.float32)
    y = image_io.filmic_curve(x)
    assert y[0] == 0.0 and np.all(np.diff(y) >= 0) and y[-1] == 1.0
    assert abs(y[2] - 0.267) < 0.002 and 0.79 < y[3] < 0.81 and y[4] < 1.0
    codes = image_io.to_8bit(x.reshape(1, -1, 1).repeat(3, axis=2), "filmic")[0, :, 0]
    assert codes[2] == round(float(srgb_reference(y[2])) * 255)
    assert codes[3] < 255  # 1.0 is not clipped, unlike linear and srgb


def test_display_is_a_setting_of_the_language():
    s = parse_string(SCENE + "render { display srgb  exposure 1.5 }\n")
    assert (s.settings.display, s.settings.exposure) == ("srgb", 1.5)
    assert parse_string(SCENE).settings.display == "filmic"  # scripts' default
    assert load(seed_scene("sphere_scene")).settings.display == "linear"  # the paper's scenes
    with pytest.raises(SdfcError, match="unknown display 'srbg'; did you mean 'srgb'"):
        parse_string(SCENE + "render { display srbg }\n")
    with pytest.raises(SdfcError, match="exposure must be between"):
        parse_string(SCENE + "render { exposure 100 }\n")


def png_chunks(path):
    data = open(path, "rb").read()
    out, i = {}, 8
    while i < len(data):
        (n,) = struct.unpack(">I", data[i:i + 4])
        out[data[i + 4:i + 8].decode()] = data[i + 8:i + 8 + n]
        i += 12 + n
    return out


def colour_space(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    try:
        return inp.spec().get_string_attribute("oiio:ColorSpace")
    finally:
        inp.close()


def test_files_are_tagged_with_what_they_hold(tmp_path):
    rgb = np.random.default_rng(5).random((12, 16, 3), dtype=np.float32)
    lin, srgb = tmp_path / "lin.png", tmp_path / "srgb.png"
    image_io.write_image(str(lin), rgb, "linear")
    image_io.write_image(str(srgb), rgb, "srgb")
    chunks = png_chunks(lin)
    assert "sRGB" not in chunks and "iCCP" not in chunks  # no sRGB claim
    assert struct.unpack(">I", chunks["gAMA"])[0] == 100000  # gamma 1.0: linear
    assert colour_space(lin) == "lin_rec709_scene"
    assert "sRGB" in png_chunks(srgb) and colour_space(srgb) == "srgb_rec709_scene"
    exr = tmp_path / "a.exr"
    image_io.write_image(str(exr), rgb * 4, "srgb")  # float files hold radiance, display or not
    assert colour_space(exr) == "lin_rec709_scene"
    assert np.array_equal(image_io.read_image(str(exr), float_pixels=True), rgb * 4)
    for ext in (".tif", ".jpg"):
        path = tmp_path / f"s{ext}"
        image_io.write_image(str(path), rgb, "filmic")
        assert colour_space(path) == "srgb_rec709_scene", ext
    tif = tmp_path / "l.tif"
    image_io.write_image(str(tif), rgb, "linear")
    assert colour_space(tif) != "srgb_rec709_scene"


def png_row_filters(path):
    """The filter type byte of every row of an 8-bit RGB PNG (its IDAT chunks, inflated)."""
    import zlib

    data = open(path, "rb").read()
    idat, i = b"", 8
    while i < len(data):
        (n,) = struct.unpack(">I", data[i:i + 4])
        if data[i + 4:i + 8] == b"IDAT":
            idat += data[i + 8:i + 8 + n]
        i += 12 + n
    width, height = struct.unpack(">II", png_chunks(path)["IHDR"][:8])
    raw = zlib.decompress(idat)
    stride = 1 + 3 * width
    assert len(raw) == stride * height
    return {raw[r * stride] for r in range(height)}


def test_png_rows_are_sub_filtered_and_read_back_exactly(tmp_path):
    # image_io.PNG_FILTER_SUB: one filter for every row instead of libpng's five-way
    # trial per row (the write takes about 0.6x the time at about the same size).
    rgb = np.random.default_rng(7).random((24, 32, 3), dtype=np.float32)
    path = tmp_path / "a.png"
    image_io.write_image(str(path), rgb, "srgb")
    assert png_row_filters(path) == {1}  # PNG filter type 1: Sub
    assert np.array_equal(image_io.read_image(str(path)), image_io.to_8bit(rgb, "srgb"))
    render = tmp_path / "r.png"
    (tmp_path / "s.sdf").write_text(SCENE)
    r = sdfc("render", tmp_path / "s.sdf", "-o", render, "--width", 40, "--height", 30, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert png_row_filters(render) == {1}


def test_every_listed_format_writes_and_help_lists_it(tmp_path):
    (tmp_path / "s.sdf").write_text(SCENE)
    helptext = sdfc("render", "--help", cwd=tmp_path).stdout
    for ext, (_, is_float, lossless) in image_io.FORMATS.items():
        assert ext in helptext or ext in (".jpeg", ".tiff"), ext
        out = tmp_path / f"img{ext}"
        r = sdfc("render", tmp_path / "s.sdf", "-o", out, "--width", 24, "--height", 16, "--spp", 1, "--quiet",
                 cwd=tmp_path)
        assert r.returncode == 0, (ext, r.stderr)
        img = image_io.read_image(str(out), float_pixels=True)
        assert img.shape == (16, 24, 3) and img.max() > 0.1, ext
    r = sdfc("render", tmp_path / "s.sdf", "-o", tmp_path / "x.xyz", cwd=tmp_path)
    assert r.returncode == 1 and ".png" in r.stderr and ".exr" in r.stderr and "Traceback" not in r.stderr


def test_cli_display_flags_and_json_default(tmp_path):
    (tmp_path / "s.sdf").write_text(SCENE)
    size = ("--width", 40, "--height", 30)
    exr = tmp_path / "a.exr"
    assert sdfc("render", tmp_path / "s.sdf", "-o", exr, *size, "--quiet", cwd=tmp_path).returncode == 0
    hdr = image_io.read_image(str(exr), float_pixels=True)
    for flags, display, ev in ((("--display", "srgb"), "srgb", 0.0),
                               (("--display", "linear", "--exposure", "-1"), "linear", -1.0),
                               (("--set", "display=filmic", "--exposure", "0.5"), "filmic", 0.5)):
        png = tmp_path / "a.png"
        r = sdfc("render", tmp_path / "s.sdf", "-o", png, *size, "--quiet", *flags, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert np.array_equal(image_io.read_image(str(png)), image_io.to_8bit(hdr, display, ev)), flags
    # the paper's JSON scenes keep the paper's conversion
    scene = seed_scene("sphere_scene")
    assert sdfc("render", scene, "-o", exr, *size, "--quiet", cwd=tmp_path).returncode == 0
    png = tmp_path / "j.png"
    assert sdfc("render", scene, "-o", png, *size, "--quiet", cwd=tmp_path).returncode == 0
    assert np.array_equal(image_io.read_image(str(png)),
                          image_io.quantize(image_io.read_image(str(exr), float_pixels=True)))
    r = sdfc("render", tmp_path / "s.sdf", "-o", png, "--display", "gamma", cwd=tmp_path)
    assert r.returncode == 2 or (r.returncode == 1 and "display" in r.stderr)
    assert "Traceback" not in r.stderr


def test_display_settings_share_the_compiled_kernels(tmp_path):
    from sdfc.api import kernel_scene

    a = parse_string(SCENE + "render { display srgb  exposure 2 }\n")
    b = parse_string(SCENE + "render { display linear }\n")
    from sdfc.language import strip_spans

    assert strip_spans(kernel_scene(a)) == strip_spans(kernel_scene(b))


@pytest.mark.parametrize("text,needle", [
    ("camera { position (0, 0, 0) fov 50 }\nlight { position (0, 5, 0) emission (100, 100, 100) }\n"
     "sphere { radius 3 material { color (1, 1, 1) } }\n", "black"),
    ("camera { position (0, 0, 5) fov 50 }\nlight { position (0, 0, 4) emission (1e6, 1e6, 1e6) }\n"
     "render { display linear }\nsphere { radius 3 material { color (1, 1, 1) } }\n", "clipped"),
])
def test_mostly_black_or_clipped_images_get_a_hint(tmp_path, text, needle):
    (tmp_path / "s.sdf").write_text(text)
    r = sdfc("render", tmp_path / "s.sdf", "-o", tmp_path / "a.png", "--width", 32, "--height", 24, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    hints = [ln for ln in r.stderr.splitlines() if ln.startswith("hint:")]
    assert len(hints) == 1 and needle in hints[0], r.stderr
    r = sdfc("render", tmp_path / "s.sdf", "-o", tmp_path / "a.png", "--width", 32, "--height", 24, "--quiet",
             cwd=tmp_path)
    assert r.stderr == ""
