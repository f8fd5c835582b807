"""The image formats sdfc writes and the display transforms, by name: what the command
line offers and checks (``sdfc.image_io`` does the pixel work). No numpy, no OpenImageIO,
so building the command line's parser stays light."""
from __future__ import annotations

from typing import Dict, Tuple

DISPLAYS = ("linear", "srgb", "filmic")

#: Every output format sdfc writes: extension -> (name, float pixels, lossless).
FORMATS: Dict[str, Tuple[str, bool, bool]] = {
    ".png": ("PNG", False, True),
    ".jpg": ("JPEG", False, False),
    ".jpeg": ("JPEG", False, False),
    ".tif": ("TIFF", False, True),
    ".tiff": ("TIFF", False, True),
    ".ppm": ("binary PPM", False, True),
    ".bmp": ("BMP", False, True),
    ".tga": ("Targa", False, True),
    ".webp": ("WebP", False, False),
    ".gif": ("GIF", False, False),
    ".exr": ("OpenEXR, float", True, True),
    ".hdr": ("Radiance HDR, float", True, False),
}
FLOAT_FORMATS = tuple(e for e, (_, flt, _) in FORMATS.items() if flt)
#: The format a device or pipe without an extension (``-o /dev/null``) receives.
DEVICE_FORMAT = ".png"


def format_list() -> str:
    """``.png, .jpg, ...`` for help texts and messages."""
    return ", ".join(e for e in FORMATS if e not in (".jpeg", ".tiff"))
