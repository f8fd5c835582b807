"""Small scenes for the effect tests: one base, with each effect added or taken away."""
from __future__ import annotations

import re

from sdfc.compiler import decider, pipeline
from sdfc.language import parse_string

CAMERA = "camera { position (0, 2, 9)  look_at (0, 1, 0)  fov 50 }\nrender { width 48  height 36 }\n"
LIGHT = "light { position (5, 10, 5)  emission (4000, 4000, 4000){shadows} }\n"
MATTE = "material { color (0.8, 0.3, 0.2)  shininess 20 }"
SHINY = "material { color (0.8, 0.8, 0.9)  reflection 0.5  shininess 40 }"


def scene(body: str, *, shadows: bool = True, lights: int = 1, name: str = "effects.sdf"):
    """CAMERA, ``lights`` lights (all with ``shadows``), a floor and ``body``."""
    light = LIGHT.replace("{shadows}", "" if shadows else "  shadows false")
    text = CAMERA + light * lights + f"plane {{ normal (0, 1, 0)  {MATTE} }}\n" + body
    return parse_string(text, name)


def ball(material: str = MATTE) -> str:
    return f"sphere {{ radius 1  position (0, 1, 0)  {material} }}\n"


def ir_of(sc, **plan_fields) -> str:
    plan = decider.plan_layout(sc).with_(**plan_fields)
    return pipeline.build_ir(sc, plan).text


def function(ir: str, name: str) -> str:
    """One function of an IR module and the internal functions it calls (``sdfc ir
    --kernel``'s text: sdfc_march and sdfc_shadow may be entries of one body)."""
    from sdfc.cli.cmd_ir import function_text

    text = function_text(ir, name)
    assert text, f"{name} not in the module"
    return text


def multiplies(body: str) -> int:
    """fmul instructions plus llvm.fma calls."""
    return len(re.findall(r"= fmul ", body)) + len(re.findall(r"call [^\n]*@\"?llvm\.fma\.", body))
