"""Options shared by the commands that compile a scene (render, plan, ir, asm, compile).

``--set name=value`` reaches every render setting by its model name; the named flags
(--width, --samples, ...) are spellings of the same overrides, so there is one name per
knob everywhere (language, CLI, docs).
"""
from __future__ import annotations

import argparse
import math

from sdfc.compiler import layouts
from sdfc.compiler.plan import DECIDE_MODES, TABLES_MAX_SAMPLES, TABLES_MIN_OBJECTS, TARGET_CHOICES, Plan
from sdfc.language.errors import SdfcError
from sdfc.language.model import SETTING_NAMES
from sdfc.language.quality import QUALITY_NAMES, preset



def add_scene_options(p: argparse.ArgumentParser, *, image: bool = True) -> None:
    p.add_argument("scene", metavar="SCENE", help=".sdf script or the paper's .json scene")
    if image:
        p.add_argument("--width", type=int, help="image width in pixels")
        p.add_argument("--height", type=int, help="image height in pixels")
        p.add_argument("--spp", type=int, help="samples per pixel, a square number (1, 4, 9, 16, ...)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help=f"override a render setting ({', '.join(SETTING_NAMES)}), written as in a "
                        "render block: --set background=(0.2,0.3,0.5)")
    add_include_option(p)
    p.add_argument("--quality", choices=QUALITY_NAMES,
                   help="a preset of accuracy settings (docs/accuracy.md), applied before --set")
    p.add_argument("--mode", choices=(*layouts.NAMES, "auto"), default="auto",
                   help="vectorization layout (default: the decider's choice): "
                        + "; ".join(f"{name}: {layout.describe(Plan())}" for name, layout in layouts.LAYOUTS.items()))
    p.add_argument("--decide", choices=DECIDE_MODES, default="static",
                   help="how --mode auto chooses: static rules, or time a micro-image in each layout "
                        "(the choice is cached per scene under the cache's decide/ folder)")
    p.add_argument("--target", choices=TARGET_CHOICES, default="auto",
                   help="instruction set (default auto: the decider's choice for this host, avx512 where "
                        "the host has it and it measured faster for the scene, else avx2, the baseline; "
                        "'sdfc plan' says which and why; native: the widest this host has). "
                        "'sdfc compile' and Dask renders take avx2 for auto: their code may run elsewhere")
    p.add_argument("--tables", choices=("auto", "on", "off"), default="auto",
                   help="big kinds of objects as constant tables walked by loops instead of code: "
                        "compiles in a fraction of the time, renders 1.6-3.4x slower (default: the "
                        "decider's choice, on from %d such objects in frames of at most %d samples)"
                        % (TABLES_MIN_OBJECTS, TABLES_MAX_SAMPLES))
    p.add_argument("--cone", choices=("on", "off"), default="off",
                   help="cone-marched starts for primary rays: each 2x2-pixel block's cone is marched "
                        "once and its rays start where it stopped (ray layout; conservative: no hit "
                        "changes, hits move within the hit threshold; default off)")
    p.add_argument("--skip-origin", choices=("on", "off"), default="on",
                   help="mirror and shadow rays leave the object they are cast from out of their "
                        "distance when it is convex (a ray leaving a convex solid outwards "
                        "never meets it again, so no hit changes beyond the hit threshold; default on)")
    p.add_argument("--segments", choices=("on", "off"), default=None,
                   help="before a packet of rays marches, leave out of each ray's distance the objects "
                        "whose bound its segment cannot come near (every layout; conservative: "
                        "no hit changes, hits move within the hit threshold; default on)")
    p.add_argument("--plane-steps", choices=("on", "off"), default=None,
                   help="with segment culling, a ray steps to a plane by its exact distance along the ray "
                        "(the plane's value over -(n . d)) instead of sphere tracing down to it "
                        "(hits move within the hit threshold; default on where the scene has a plane)")
    p.add_argument("--relax", type=_relax_factor, default=None, metavar="FACTOR",
                   help="over-relaxed sphere tracing: march and shadow steps of FACTOR x the distance "
                        "(1-1.95) while consecutive unbounding spheres overlap, plain steps after the "
                        "first that do not (Keinert et al. 2014; hits move within the hit threshold; "
                        "default off: fewer steps, but slower per step on the paper's scenes, "
                        "bench/results/relax.md)")
    p.add_argument("--no-specialize", action="store_true",
                   help="compile every effect in and disable unused ones by data (for comparison)")
    p.add_argument("--no-cache", action="store_true",
                   help="compile afresh: neither read nor write the kernel cache (see 'sdfc cache info')")


def add_include_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--include-path", action="append", default=[], metavar="DIR",
                   help="also allow 'include' of files under DIR (by default only files under the "
                        "script's own folder can be included; see docs/language.md)")


def parse_value(name: str, text: str):
    """A ``--set`` value, read as a ``render`` block reads it (language.parse_setting_value)."""
    from sdfc.language import parse_setting_value

    try:
        return parse_setting_value(name, text)
    except SdfcError as err:
        raise SdfcError(f"--set {err.message}") from None


def overrides_from(args) -> dict:
    quality = getattr(args, "quality", None)
    out = preset(quality) if quality else {}
    for item in getattr(args, "set", []) or []:
        if "=" not in item:
            raise SdfcError(f"--set expects NAME=VALUE, got '{item}'")
        name, _, value = item.partition("=")
        name = name.strip()
        if name not in SETTING_NAMES:
            import difflib

            close = difflib.get_close_matches(name, SETTING_NAMES, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise SdfcError(f"--set: unknown setting '{name}'{hint}")
        out[name] = parse_value(name, value.strip())
    for flag in ("width", "height", "display", "exposure"):
        v = getattr(args, flag, None)
        if v is not None:
            out[flag] = v
    spp = getattr(args, "spp", None)
    if spp is not None:
        n = math.isqrt(spp) if spp > 0 else 0
        if spp < 1 or n * n != spp:
            raise SdfcError(f"--spp must be a square number of samples per pixel (1, 4, 9, 16, ...), got {spp}")
        out["samples"] = n
    return out


def apply_cache_option(args) -> None:
    if getattr(args, "no_cache", False):
        from sdfc.compiler import cache

        cache.set_enabled(False)


def load_scene(args):
    from sdfc.language import load

    apply_cache_option(args)  # every command that compiles loads its scene first
    return load(args.scene, include_path=getattr(args, "include_path", ()) or (), **overrides_from(args))


def _relax_factor(text: str) -> float:
    """--relax FACTOR: 0 (off) or a step factor in plan.RELAX_RANGE."""
    from sdfc.compiler.plan import RELAX_RANGE

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value == 0 or RELAX_RANGE[0] <= value <= RELAX_RANGE[1]):
        raise argparse.ArgumentTypeError(f"expected 0 (off) or a factor from {RELAX_RANGE[0]:g} to "
                                         f"{RELAX_RANGE[1]:g}, got {text}")
    return value


def plan_overrides(args) -> dict:
    tables = getattr(args, "tables", "auto")
    return {"mode": None if args.mode == "auto" else args.mode, "target": args.target,
            "decide": getattr(args, "decide", "static"), "tables": None if tables == "auto" else tables == "on",
            **({"cone": True} if getattr(args, "cone", "off") == "on" else {}),
            **({"skip_origin": False} if getattr(args, "skip_origin", "on") == "off" else {}),
            **({"segments": args.segments == "on"} if getattr(args, "segments", None) else {}),
            **({"plane_steps": args.plane_steps == "on"} if getattr(args, "plane_steps", None) else {}),
            **({"relax": args.relax} if getattr(args, "relax", None) is not None else {})}
