"""Hypothesis strategies for both input formats: the generators of generators.py drawn
through hypothesis, so a failing case shrinks to a small one."""
from __future__ import annotations

from hypothesis import strategies as st

from generators import DrawChooser, include_graph, json_case, sdf_case, vector
from oracle import Case


@st.composite
def sdf_cases(draw) -> Case:
    """Scripts from the grammar (extremes, chains, nesting), sometimes mutated by characters."""
    return sdf_case(DrawChooser(draw))


@st.composite
def json_cases(draw) -> Case:
    """Paper JSON scenes with nodes swapped for other JSON, as text or damaged bytes."""
    return json_case(DrawChooser(draw))


@st.composite
def include_cases(draw) -> Case:
    """A main script including a graph of files (fan-out, cycles, devices, outside names)."""
    c = DrawChooser(draw)
    c.rate = draw(st.sampled_from([0.0, 0.05, 0.3]))
    files = include_graph(c)
    main = 'material m { color (1, 1, 1) }\ninclude "f0.sdf"\n'
    return Case("sdf", main.encode(), {k: v.encode() for k, v in files.items()})


@st.composite
def extreme_vector_cases(draw) -> Case:
    """Numeric extremes and long chains inside vectors, in every placement property."""
    c = DrawChooser(draw)
    c.rate = draw(st.sampled_from([0.1, 0.5, 1.0]))
    prop = draw(st.sampled_from(["position", "rotation", "extents", "emission", "translate", "color"]))
    v = vector(c)
    sep = draw(st.sampled_from(["\n", "\u2028", "\u2029", "\x85", "\0", " "]))
    if prop in ("position", "rotation", "extents"):
        text = f"box {{ extents (1, 1, 1) {prop} {v} material {{ color (1, 1, 1) }} }}"
        text = text.replace(f"extents (1, 1, 1) extents {v}", f"extents {v}")
    elif prop == "emission":
        text = f"light {{ position (0, 1, 0) emission {v} }}"
    elif prop == "translate":
        text = f"group {{ translate {v} scale 1e3 group {{ translate {v} sphere {{ radius 1 material {{ color (1, 1, 1) }} }} }} }}"
    else:
        text = f"sphere {{ radius 1 material {{ color {v} }} }}"
    return Case("sdf", f"# fuzz{sep}{text}\n".encode("utf-8", errors="surrogatepass"))
