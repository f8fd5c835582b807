"""Fuzz case generators for both input formats, written once against a ``Chooser``:
``DrawChooser`` makes them hypothesis strategies (tests/fuzz/strategies.py, shrinkable),
``RandomChooser`` drives the long campaign (bench/fuzz.py) from a seeded ``random``.

What they generate is what found the defects of issue 14: scripts from a grammar with
numeric extremes inside vectors, long operator and ``.x`` chains, deep nesting, NUL and
Unicode line separators, include graphs (fan-out, cycles, devices, files outside the
folder); JSON scene trees with values swapped for other JSON (huge integers, deep
nesting, wrong types), invalid UTF-8, minified or truncated text.
"""
from __future__ import annotations

import json
import random
from typing import Sequence

from oracle import Case


class RandomChooser:
    rate = 0.05  # how often a value is an extreme or a mutation is made (set per case)

    def __init__(self, rng: random.Random):
        self.rng = rng

    def int(self, lo: int, hi: int) -> int:
        return self.rng.randint(lo, hi)

    def choice(self, seq: Sequence):
        return seq[self.rng.randrange(len(seq))]

    def chance(self, p: float) -> bool:
        return self.rng.random() < p


class DrawChooser:
    rate = 0.05

    def __init__(self, draw):
        from hypothesis import strategies as st

        self.draw, self.st = draw, st

    def int(self, lo: int, hi: int) -> int:
        return self.draw(self.st.integers(lo, hi))

    def choice(self, seq: Sequence):
        return seq[self.draw(self.st.integers(0, len(seq) - 1))]

    def chance(self, p: float) -> bool:
        # Shrinks towards False (the plainer case); about p of the time True.
        return self.draw(self.st.integers(0, 999)) >= 1000 - int(p * 1000)


# -- numbers --------------------------------------------------------------------------

EXTREMES = ["1e309", "1e308", "1e200", "1e13", "1e12", "999999999999", "5e-324", "1e-320", "0", "0.0",
            "1" + "0" * 400, "1" + "0" * 4400, "2.5e-7", "1e-7", "1e6", "1e7", "65536", "16385", "100000001"]
PLAIN = ["0", "1", "2", "0.5", "0.25", "3", "10", "45", "90", "0.1", "1.5", "100", "0.001"]


def number(c) -> str:
    if c.chance(c.rate):
        text = c.choice(EXTREMES)
    else:
        text = c.choice(PLAIN)
    return ("-" + text) if c.chance(0.03 + c.rate) else text


def expr(c, depth: int = 0) -> str:
    r = c.int(0, 12)
    if r <= 5 or depth > 3 or not c.chance(0.2 + c.rate):
        return number(c)
    if r == 6:  # a long operator chain
        n = c.choice([300, 600, 3000]) if c.chance(0.3 + c.rate) else c.choice([2, 10])
        return f" {c.choice(['+', '-', '*', '/'])} ".join([number(c) if c.chance(0.1) else "1"] * n)
    if r == 7:  # a long member chain on a vector
        if c.chance(c.rate):
            return "(1, 2, 3)" + ".x" * c.choice([2, 50, 1200])
        return "(1, 2, 3).x" if c.chance(0.5) else "v.y"
    if r == 8:
        return f"{c.choice(['sin', 'cos', 'sqrt', 'abs', 'floor', 'tan'])}({expr(c, depth + 1)})"
    if r == 9:
        return f"{c.choice(['min', 'max'])}({expr(c, depth + 1)}, {expr(c, depth + 1)})"
    if r == 10:
        k = c.choice([99, 101, 300]) if c.chance(c.rate) else c.choice([1, 5])
        return "(" * k + number(c) + ")" * k
    if r == 11:
        return f"{expr(c, depth + 1)} {c.choice(['+', '-', '*', '/'])} {expr(c, depth + 1)}"
    return c.choice(["i", "n", "pi", "s", "unknown_name"]) if c.chance(c.rate) else c.choice(["n", "pi", "s"])


def vector(c) -> str:
    if c.chance(c.rate):
        return expr(c)
    return f"({expr(c)}, {expr(c)}, {expr(c)})"


# -- scripts --------------------------------------------------------------------------

SHAPES = {
    "sphere": [("radius", "num")],
    "box": [("extents", "vec")],
    "boxframe": [("extents", "vec"), ("thickness", "num")],
    "torus": [("major", "num"), ("minor", "num")],
    "plane": [("normal", "vec")],
}
SETTINGS = [("width", "int"), ("height", "int"), ("samples", "int"), ("max_steps", "int"),
            ("reflection_depth", "int"), ("hit_epsilon", "num"), ("max_distance", "num"),
            ("normal_epsilon", "num"), ("background", "vec"), ("precision", "word"), ("t_start", "num")]


def size(c, typ: str) -> str:
    """A shape's own size: mostly plain positive values (boxframe thickness stays thin)."""
    if c.chance(c.rate):
        return value(c, typ)
    one = lambda: c.choice(["0.5", "1", "2", "1.5"])  # noqa: E731
    return f"({one()}, {one()}, {one()})" if typ == "vec" else c.choice(["0.1", "0.2", "0.05"])


def value(c, typ: str) -> str:
    if typ == "vec":
        return vector(c)
    if typ == "int":
        if c.chance(c.rate):
            return c.choice(["0", "-1", "100000", "1e9", "3.5", "65", "100000001"])
        return c.choice(["1", "2", "8", "16", "64", "3"])
    if typ == "word":
        return c.choice(["f32", "f64", "f16", "grid", "1"]) if c.chance(c.rate) else c.choice(["f32", "f64"])
    return expr(c)


def shape(c, material: bool = True) -> str:
    kind = c.choice(list(SHAPES))
    props = [f"{name} {size(c, t) if name != 'major' else c.choice(['1', '2'])}"
             for name, t in SHAPES[kind] if not c.chance(c.rate / 2)]
    if c.chance(0.4):
        props.append(f"position {vector(c)}")
    if c.chance(0.3):
        props.append(f"rotation {vector(c)}")
    if material:
        if c.chance(c.rate):
            props.append(c.choice(["material undeclared", f"material {{ color {vector(c)} }}"]))
        else:
            props.append(c.choice(["material m", "material { color (1, 0.5, 0.2) reflection 0.5 shininess 8 }"]))
    return f"{kind} {{ {'  '.join(props)} }}"


def statement(c, depth: int = 0) -> str:
    r = c.int(0, 9)
    if r <= 3 or depth > 4 or (r in (5, 8) and not c.chance(0.3 + c.rate)):
        return shape(c)
    if r == 4:
        ops = c.choice(["group", "union", "intersect", "subtract", "smooth_union"])
        props = []
        if c.chance(0.5):
            props.append(f"scale {c.choice(['2', '0.5', '1e4', '1e-4', '1e6', '1e7', '1e12', expr(c)])}")
        if c.chance(0.5):
            props.append(f"translate {vector(c)}")
        if c.chance(0.3):
            props.append(f"rotate {vector(c)}")
        if ops == "smooth_union":
            props.append(f"radius {expr(c)}")
        body = " ".join(statement(c, depth + 1) for _ in range(c.int(1, 3)))
        return f"{ops} {{ material m {' '.join(props)} {body} }}"
    if r == 5:
        high = c.choice(['1000', '2000000', '-1', '1e12']) if c.chance(c.rate) else c.choice(['1', '3', '10', 'n'])
        return f"for i in 0..{high} {{ {statement(c, depth + 1)} }}"
    if r == 6:
        return f"let v{c.int(0, 3)} = {vector(c) if c.chance(0.5) else expr(c)}"
    if r == 7:
        emission = vector(c) if c.chance(c.rate) else "(100, 200, 300)"
        return f"light {{ position {vector(c)} emission {emission} }}"
    if r == 8:  # deep nesting
        k = c.choice([5, 60, 99, 101, 250]) if c.chance(c.rate * 4) else c.choice([2, 5])
        return "group { " * k + shape(c) + " }" * k
    return f"render {{ {' '.join(f'{n} {value(c, t)}' for n, t in SETTINGS if c.chance(0.3))} }}"


SPECIALS = ["\0", "\u2028", "\u2029", "\x85", "\r", "\ufeff", "\t", "\x0b", "\x0c", "\x1c", "\u00e9", "\ud7ff",
            '"', "#", "{", "}", "(", ")", ",", "..", "\n", "-", "."]


def mutate_text(c, text: str) -> str:
    for _ in range(c.int(1, 4)):
        if not text:
            break
        at = c.int(0, len(text) - 1)
        r = c.int(0, 5)
        if r == 0:
            text = text[:at] + c.choice(SPECIALS) + text[at:]
        elif r == 1:
            text = text[:at] + text[at + c.int(1, 20):]
        elif r == 2:
            end = min(len(text), at + c.int(1, 60))
            text = text[:end] + text[at:end] + text[end:]
        elif r == 3:
            text = text[:at]
        elif r == 4:
            text = text[:at] + " " + number(c) + " " + text[at:]
        else:
            text = text[:at] + c.choice(["include \"f0.sdf\"", "let", "for", "material m { color (1,1,1) }",
                                         "\u2028\n", "a\0b"]) + text[at:]
    return text


INCLUDE_NAMES = ["f0.sdf", "f1.sdf", "f2.sdf", "missing.sdf", "/dev/zero", "/etc/passwd", "../outside.sdf",
                 "sub/f3.sdf", "a\\0b", "", "fifo.sdf", "zero.sdf", "main.sdf", "/proc/self/status"]


def include_graph(c) -> dict:
    """Files f0..fN that include each other: chains, fan-out (each twice the next), cycles."""
    n = c.int(1, 45)
    fan = c.chance(0.5)
    files = {}
    for k in range(n):
        lines = []
        if k + 1 < n:
            lines += [f'include "f{k + 1}.sdf"'] * (2 if fan else 1)
        if c.chance(0.1):
            lines.append(f'include "{c.choice(INCLUDE_NAMES)}"')
        if c.chance(0.3):
            lines.append(statement(c))
        files[f"f{k}.sdf"] = "\n".join(lines) + "\n"
    if c.chance(0.3):
        files["sub/f3.sdf"] = 'include "../f0.sdf"\n'
    return files


RATES = [0.0, 0.003, 0.01, 0.03, 0.1, 0.3]


def sdf_case(c) -> Case:
    c.rate = c.choice(RATES)
    lines = ["material m { color (0.8, 0.7, 0.6) }", "let n = 3", "let s = 0.5", "let v = (1, 2, 3)"]
    if c.chance(0.7):
        z = c.choice(['1e12', '-1e309', expr(c)]) if c.chance(c.rate) else c.choice(["6", "8", "12"])
        lines.append(f"camera {{ position (0, 1, {z})  fov 50 }}")
    if c.chance(0.8):
        lines.append("light { position (3, 5, 4) emission (500, 500, 500) }")
    for _ in range(c.int(1, 6)):
        lines.append(statement(c))
    files = {}
    if c.chance(0.03 + c.rate / 2):
        files = include_graph(c)
        lines.insert(c.int(0, len(lines)), f'include "{c.choice(INCLUDE_NAMES[:3] + ["f0.sdf"] * 4)}"')
    elif c.chance(c.rate / 2):
        lines.append(f'include "{c.choice(INCLUDE_NAMES)}"')
    text = "\n".join(lines) + "\n"
    if c.chance(0.1 + c.rate):
        text = mutate_text(c, text)
    return Case("sdf", text.encode("utf-8", errors="surrogatepass"),
                {k: v.encode() for k, v in files.items()})


# -- JSON scenes ------------------------------------------------------------------------


def _xyz(c, extreme=None):
    return {k: _jnum(c, extreme) for k in "xyz"}


PLAIN_J = (1, 2, 0.5, 3, 10, 45, 90, 15, 0.25)


def _jnum(c, extreme=None, plain=PLAIN_J):
    if c.chance(c.rate if extreme is None else extreme):
        return c.choice([1e308, -1e308, 1e200, 5e-324, 0, -0.0, 1e13, "__BIG__", "__HUGE__", True, None, "1", [1],
                         -1, 2, -3.5])
    v = c.choice(plain)
    return -v if c.chance(0.2) and plain is PLAIN_J else v


UNIT = (0, 0.25, 0.5, 1)
SIZE = (0.5, 1, 2, 3)
THIN = (0.05, 0.1, 0.2)


def json_object(c) -> dict:
    kind = c.choice(["sphere", "box", "boxframe", "torus", "plane", "blob"] if c.chance(c.rate)
                    else ["sphere", "box", "boxframe", "torus", "plane"])
    size = {k: _jnum(c, plain=SIZE) for k in "xyz"}
    params = {"sphere": lambda: {"radius": _jnum(c, plain=SIZE)}, "box": lambda: {"extents": size},
              "boxframe": lambda: {"extents": size, "thickness": _jnum(c, plain=THIN)},
              "torus": lambda: {"r1": _jnum(c, plain=SIZE), "r2": _jnum(c, plain=THIN)},
              "plane": lambda: {"normal": _xyz(c)},
              "blob": lambda: {}}[kind]()
    return {"kind": kind, "position": _xyz(c), "rotation": _xyz(c),
            "color": {k: _jnum(c, plain=UNIT) for k in "xyz"},
            "reflection": _jnum(c, plain=UNIT), "shininess": _jnum(c, plain=UNIT), "params": params}


def random_json(c, depth: int = 0):
    r = c.int(0, 7)
    if r == 0 or depth > 3:
        return _jnum(c, 0.5)
    if r == 1:
        return c.choice(["x", "", "sphere", "\u2028", "\0"])
    if r == 2:
        return [random_json(c, depth + 1) for _ in range(c.int(0, 3))]
    if r == 3:
        return {c.choice(["x", "y", "kind", "params", "radius"]): random_json(c, depth + 1)}
    if r == 4:
        return "__DEEP__"
    return c.choice([None, True, False, 7, -3.5])


def _paths(tree, prefix=()):
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, prefix + (i,))
    return out


def json_case(c) -> Case:
    c.rate = c.choice(RATES)
    fov = c.choice([0, 180, 1e308]) if c.chance(c.rate) else 60
    scene = {"camera": {"fov": fov, "position": _xyz(c), "rotation": _xyz(c)},
             "pointlights": [{"position": _xyz(c), "emission": {k: _jnum(c, plain=(100, 1000)) for k in "xyz"}}
                             for _ in range(c.int(0, 2))],
             "objects": [json_object(c) for _ in range(c.int(0, 6))]}
    for _ in range(c.int(1, 3) if c.chance(c.rate * 3) else 0):  # swap a node for other JSON, or delete it
        paths = [p for p in _paths(scene) if p]
        path = c.choice(paths)
        parent = scene
        for k in path[:-1]:
            parent = parent[k]
        if c.chance(0.3) and isinstance(parent, dict):
            del parent[path[-1]]
        else:
            parent[path[-1]] = random_json(c)
    text = json.dumps(scene, indent=None if c.chance(0.5) else 1)
    text = text.replace('"__BIG__"', "1" + "0" * 400).replace('"__HUGE__"', "9" * 4400)
    text = text.replace('"__DEEP__"', "[" * 3000 + "]" * 3000)
    data = text.encode()
    for _ in range(c.int(1, 2) if c.chance(c.rate * 2) else 0):
        at = c.int(0, max(0, len(data) - 1))
        r = c.int(0, 3)
        if r == 0:
            data = data[:at] + c.choice([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x00", b"\xe2\x80\xa8"]) + data[at:]
        elif r == 1:
            data = data[:at]
        elif r == 2:
            data = data[:at] + data[at + c.int(1, 10):]
        else:
            data = data[:at] + c.choice([b",", b"}", b"]", b"{", b"\"", b"\n", b"NaN", b"Infinity"]) + data[at:]
    return Case("json", data)


def any_case(c) -> Case:
    return json_case(c) if c.chance(0.35) else sdf_case(c)
