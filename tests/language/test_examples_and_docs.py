"""examples/ all check cleanly, and the docs: every ```sdf block of docs/language.md and
docs/shapes.md parses, every block, property, setting and function of the language is
documented (a primitive kind and its own parameters in docs/shapes.md, the one page a
new kind adds to; everything else in docs/language.md), and every block has an example."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from sdfc.language import load, parse_string
from sdfc.language.blocks import BLOCKS, CHOICES, KEYWORDS, PROPS
from sdfc.language.expressions import CONSTANTS, FUNCTIONS
from sdfc.language.model import Csg
from sdfc.language.shapes import SHAPES

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("*.sdf"))
DOC = ROOT / "docs" / "language.md"
DOC_TEXT = DOC.read_text(encoding="utf-8")
SHAPES_DOC_TEXT = (ROOT / "docs" / "shapes.md").read_text(encoding="utf-8")
DOC_BLOCKS = re.findall(r"```sdf\n(.*?)```", DOC_TEXT, re.S) + re.findall(r"```sdf\n(.*?)```", SHAPES_DOC_TEXT, re.S)


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_checks(path):
    scene = load(path)
    assert scene.objects and scene.lights
    assert scene.warnings == (), scene.warnings  # the paper's room walls (length 0.999864) included


def test_showcases_use_loops_groups_and_csg():
    showcases = [p for p in EXAMPLES if p.stem.startswith("showcase_")]
    assert len(showcases) >= 3
    ops = set()
    for path in showcases:
        text = path.read_text()
        assert "for " in text and "group" in text
        scene = load(path)
        assert scene.settings.width == 640 and scene.settings.height == 480

        def walk(node):
            if isinstance(node, Csg):
                ops.add(node.op)
                for c in node.children:
                    walk(c)
        for obj in scene.objects:
            walk(obj.node)
    assert ops == {"union", "intersect", "subtract", "smooth_union"}


def test_docs_have_many_examples():
    assert len(DOC_BLOCKS) >= 15


@pytest.mark.parametrize("index", range(len(DOC_BLOCKS)))
def test_doc_example_parses(index):
    scene = parse_string(DOC_BLOCKS[index], str(DOC))
    assert scene.objects


def test_every_construct_is_documented():
    shape_words = set(SHAPES) | {p.name for shape in SHAPES.values() for p in shape.params}
    words = set(BLOCKS) | set(KEYWORDS) | set(FUNCTIONS) | set(CONSTANTS)
    for block, props in PROPS.items():
        words |= set(props) - (shape_words if block in SHAPES else set())
    for choices in CHOICES.values():
        words |= set(choices)
    words -= set(SHAPES)
    missing = sorted(w for w in words if f"`{w}" not in DOC_TEXT)
    assert not missing, f"not in docs/language.md: {missing}"
    missing = sorted(w for w in shape_words if f"`{w}" not in SHAPES_DOC_TEXT)
    assert not missing, f"not in docs/shapes.md: {missing}"


def test_every_block_has_an_example():
    used = set()
    for block in DOC_BLOCKS:
        used |= set(re.findall(r"\b([a-z_]+)\b\s*(?:[a-z_]+\s*)?\{", block))
    assert set(BLOCKS) <= used, sorted(set(BLOCKS) - used)
