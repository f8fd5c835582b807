"""Extra outputs (AOVs) of ``sdfc render --aov depth,normal,object,steps``.

All come from the primary hits (sdfc_render_aov in runtime/sdfc_abi.h): of a pixel's
samples, the one whose primary ray hit nearest. In an EXR they are extra float channels
named the way compositing tools look for them:

    Z               depth: t of the hit, the distance from the camera along the unit
                    ray (world units); +inf where nothing was hit
    N.X N.Y N.Z     the unit surface normal there (world axes); 0 where nothing was hit
    id              the object's index in the scene (source order); -1 where nothing
    steps           the primary march steps, summed over the pixel's samples

Beside an 8-bit image each becomes its own picture, ``OUT.<name>.<ext>`` in the image's
format, made to be looked at (data that must stay exact wants EXR): depth as grey, near
white to far dark; normals as ``0.5 + 0.5 n``; objects in distinct colours; steps as
grey scaled to the image's maximum.
"""
from __future__ import annotations

import os
from typing import TYPE_CHECKING, Dict, Sequence, Tuple

from sdfc.language.errors import SdfcError, did_you_mean

if TYPE_CHECKING:
    import numpy as np

NAMES = ("depth", "normal", "object", "steps")
CHANNELS = {"depth": ("Z",), "normal": ("N.X", "N.Y", "N.Z"), "object": ("id",), "steps": ("steps",)}


def parse_list(text: str) -> Tuple[str, ...]:
    out = []
    for part in text.split(","):
        name = part.strip()
        if not name:
            continue
        if name not in NAMES:
            raise SdfcError(f"--aov: unknown output '{name}'{did_you_mean(name, NAMES)}; "
                            f"choose from {', '.join(NAMES)}")
        if name not in out:
            out.append(name)
    if not out:
        raise SdfcError(f"--aov: name at least one of {', '.join(NAMES)}")
    return tuple(out)


def output_paths(output: str, wanted: Sequence[str]) -> Dict[str, str]:
    """Where each AOV goes when it is a separate file (empty for an EXR, which holds them)."""
    from sdfc.image_io import FORMATS, check_writable

    if not wanted:
        return {}
    target = check_writable(output)
    if target.special:
        raise SdfcError(f"--aov needs a file to name its outputs after, not '{output}'")
    stem, ext = os.path.splitext(output)
    ext_l = ext.lower()
    if ext_l == ".exr":
        return {}
    if FORMATS[ext_l][1]:  # .hdr holds three channels only
        return {name: f"{stem}.{name}.exr" for name in wanted}
    return {name: f"{stem}.{name}{ext}" for name in wanted}


def channels(res, wanted: Sequence[str]) -> Dict[str, np.ndarray]:
    """The float channels of the EXR, by channel name."""
    import numpy as np

    out: Dict[str, np.ndarray] = {}
    for name in wanted:
        if name == "steps":
            out["steps"] = res.steps.astype(np.float32)
        elif name == "normal":
            for i, ch in enumerate(CHANNELS["normal"]):
                out[ch] = res.aov["normal"][..., i]
        elif name == "depth":
            out["Z"] = res.aov["depth"]
        else:
            out["id"] = res.aov["object"].astype(np.float32)
    return out


def picture(name: str, res) -> np.ndarray:
    """An AOV as an H x W x 3 float picture in [0, 1] (shown with the linear transform)."""
    import numpy as np

    if name == "depth":
        z = res.aov["depth"]
        hit = np.isfinite(z)
        img = np.zeros(z.shape, np.float32)
        if hit.any():
            near, far = float(z[hit].min()), float(z[hit].max())
            img[hit] = 1.0 - 0.85 * (z[hit] - near) / max(far - near, 1e-12)
        return np.repeat(img[..., None], 3, axis=2)
    if name == "normal":
        n = res.aov["normal"]
        hit = np.any(n != 0, axis=2, keepdims=True)
        return np.where(hit, 0.5 + 0.5 * n, 0.0).astype(np.float32)
    if name == "object":
        ids = res.aov["object"].astype(np.int64)
        k = ids + 1
        # a fixed, well-spread colour per id (golden-ratio hues); background black
        hue = (k * 0.618033988749895) % 1.0
        rgb = np.stack([np.abs(((hue * 6 + off) % 6) - 3) - 1 for off in (0.0, 4.0, 2.0)], axis=2)
        rgb = 0.25 + 0.7 * np.clip(rgb, 0.0, 1.0)
        return np.where((ids >= 0)[..., None], rgb, 0.0).astype(np.float32)
    steps = res.steps.astype(np.float32)
    top = float(steps.max()) if steps.size else 0.0
    img = steps / top if top > 0 else steps
    return np.repeat(img[..., None], 3, axis=2)


def write_outputs(output: str, res, wanted: Sequence[str], display: str, exposure: float,
                  paths: Dict[str, str], codes=None) -> None:
    """The image and its AOVs: one EXR with extra channels, or the image plus one file per AOV.
    ``codes``: the image's 8-bit codes if already encoded (image_io.encode_8bit)."""
    from sdfc import image_io

    if wanted and not paths:
        image_io.write_image(output, res.rgb, extra=channels(res, wanted))
        return
    image_io.write_image(output, codes if codes is not None else res.pixels, display, exposure)
    for name in wanted:
        path = paths[name]
        if path.lower().endswith(".exr"):
            data = channels(res, [name])
            image_io.write_channels(path, list(data.values()), list(data), float_pixels=True,
                                    colour=image_io.LINEAR_SPACE)
        else:
            image_io.write_image(path, picture(name, res), "linear")
