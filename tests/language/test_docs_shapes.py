"""docs/shapes.md states what compiler/shapes.py's docstrings state, and the docs' links resolve.

Each ``sd_*`` and ``op_*`` function's docstring is split into sentences: the first is the
formula, those that say "exact" or "bound" are its classification (the first of them
starts with "Exact" or "A bound"), the one that starts with "Lipschitz" is its factor,
and a trailing parenthesis is its source. The function's section of docs/shapes.md
(the heading that names it) must quote every sentence, and its "Exact or bound",
"Lipschitz factor" and "Source" fields must hold the matching ones.
"""
from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from sdfc.compiler import shapes
from sdfc.language.blocks import PROPS, SHAPE_PARAMS
from sdfc.language.model import CSG_OPS, KINDS

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
SHAPES_DOC = DOCS / "shapes.md"
LINKED_DOCS = [DOCS / "language.md", SHAPES_DOC]

FUNCTIONS = sorted(
    name for name, f in vars(shapes).items()
    if inspect.isfunction(f) and f.__module__ == shapes.__name__
    and name.startswith(("sd_", "op_"))
)
FIELDS = ("Syntax", "Parameters", "Distance", "Exact or bound", "Lipschitz factor", "Placement", "Bounding ball")


def _plain(text: str) -> str:
    """Markdown text as the words it shows: no code or bold markers, single spaces."""
    return " ".join(text.replace("`", "").replace("**", "").split())


def _strip_fences(text: str) -> str:
    return re.sub(r"^```.*?^```[^\n]*$", "", text, flags=re.S | re.M)


def _sections(text: str) -> dict:
    """Heading line -> the text up to the next heading of the same or a higher level."""
    lines = _strip_fences(text).splitlines()
    heads = [(i, len(m.group(1))) for i, ln in enumerate(lines) if (m := re.match(r"(#+) ", ln))]
    out = {}
    for k, (i, level) in enumerate(heads):
        end = next((j for j, lv in heads[k + 1:] if lv <= level), len(lines))
        out[lines[i]] = "\n".join(lines[i + 1:end])
    return out


def _section(name: str) -> str:
    found = [body for head, body in _sections(SHAPES_DOC.read_text(encoding="utf-8")).items()
             if f"`{name}`" in head]
    assert len(found) == 1, f"docs/shapes.md needs exactly one heading naming `{name}`, found {len(found)}"
    return found[0]


def _fields(body: str) -> dict:
    """``- **Name:** text`` bullets (text may wrap onto indented lines) -> plain text."""
    fields, current = {}, None
    for line in body.splitlines():
        m = re.match(r"- \*\*(.+?):\*\*(.*)", line)
        if m:
            current = m.group(1)
            fields[current] = m.group(2)
        elif current and line.startswith("  ") and line.strip():
            fields[current] += " " + line
        else:
            current = None
    return {k: _plain(v) for k, v in fields.items()}


def _claims(name: str) -> dict:
    doc = inspect.getdoc(getattr(shapes, name))
    assert doc, f"{name} has no docstring"
    sentences = re.split(r"(?<=\.)\s+|(?<=\.\))\s+", " ".join(doc.split()))
    classification = [s for s in sentences if re.search(r"exact|bound", s, re.I)]
    lipschitz = [s for s in sentences if s.startswith("Lipschitz")]
    source = [_quoted(s) for s in sentences if s.startswith("(") and s.endswith(")")]
    return {"sentences": sentences, "formula": sentences[0], "classification": classification,
            "lipschitz": lipschitz, "source": source}


def _quoted(sentence: str) -> str:
    """What the page must hold of a sentence: a source credit without its parentheses."""
    if sentence.startswith("(") and sentence.endswith(")"):
        return sentence[1:-1].rstrip(".")
    return sentence


def _language_block(name: str) -> str:
    block = name.split("_", 1)[1]
    assert block in KINDS or block in CSG_OPS, f"{name} names no shape or CSG block of the language"
    return block


def test_every_distance_function_is_found():
    kinds = {f"sd_{k}" for k in KINDS}
    ops = {f"op_{o}" for o in CSG_OPS}
    assert kinds | ops <= set(FUNCTIONS), sorted(kinds | ops - set(FUNCTIONS))


@pytest.mark.parametrize("name", FUNCTIONS)
def test_docstring_states_class_and_factor(name):
    c = _claims(name)
    assert c["classification"], f"{name}: the docstring does not say whether it is exact or a bound"
    assert c["classification"][0].startswith(("Exact", "A bound")), c["classification"][0]
    assert len(c["lipschitz"]) == 1, f"{name}: the docstring needs one 'Lipschitz ...' sentence"


@pytest.mark.parametrize("name", FUNCTIONS)
def test_section_quotes_the_docstring(name):
    plain = _plain(_section(name))
    missing = [s for s in _claims(name)["sentences"] if _quoted(s) not in plain]
    assert not missing, f"the `{name}` section of docs/shapes.md does not state: {missing}"


@pytest.mark.parametrize("name", FUNCTIONS)
def test_section_fields_match_the_docstring(name):
    fields = _fields(_section(name))
    c = _claims(name)
    missing = [f for f in FIELDS if f not in fields]
    assert not missing, f"the `{name}` section has no {missing} field"
    assert c["formula"] in fields["Distance"], f"{name}: Distance should quote {c['formula']!r}"
    # The class comes first: the field starts "Exact..." or "A bound..." as the docstring does.
    stated = fields["Exact or bound"]
    first = c["classification"][0]
    assert stated.startswith(first), f"{name}: {stated!r} should start {first!r}"
    for s in c["classification"]:
        assert s in stated, f"{name}: Exact or bound should state {s!r}"
    factor = fields["Lipschitz factor"]
    assert factor.startswith(c["lipschitz"][0]), f"{name}: {factor!r} should start {c['lipschitz'][0]!r}"
    for src in c["source"]:
        assert src in fields.get("Source", ""), f"{name}: source {src!r} not credited"


@pytest.mark.parametrize("name", FUNCTIONS)
def test_section_uses_the_language_names(name):
    block = _language_block(name)
    fields = _fields(_section(name))
    assert fields["Syntax"].startswith(f"{block} {{"), fields["Syntax"]
    own = SHAPE_PARAMS.get(block) or {p: t for p, t in PROPS[block].items() if p not in PROPS["group"]}
    raw = _section(name)
    for prop in own:
        assert f"`{prop}`" in raw, f"`{name}` section does not name the property `{prop}`"
        assert re.search(rf"\b{prop}\b", fields["Syntax"]), f"{prop} missing from the syntax of {block}"


def test_no_section_names_a_missing_function():
    heads = _sections(SHAPES_DOC.read_text(encoding="utf-8"))
    named = {m for h in heads for m in re.findall(r"`((?:sd|op)_\w+)`", h)}
    assert named <= set(FUNCTIONS), sorted(named - set(FUNCTIONS))


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading."""
    text = heading.lstrip("#").strip().replace("`", "").lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set:
    seen, out = {}, set()
    for head in _sections(path.read_text(encoding="utf-8")):
        slug = _slug(head)
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def _links(path: Path):
    text = re.sub(r"`[^`\n]*`", "", _strip_fences(path.read_text(encoding="utf-8")))
    return re.findall(r"\[[^\]]*\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("doc", LINKED_DOCS, ids=[d.name for d in LINKED_DOCS])
def test_relative_links_resolve(doc):
    links = [t for t in _links(doc) if not re.match(r"[a-z]+:", t)]
    assert links, f"no relative links found in {doc.name}"
    broken = []
    for target in links:
        file, _, anchor = target.partition("#")
        dest = (doc.parent / file).resolve() if file else doc
        if not dest.exists():
            broken.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(target)
    assert not broken, f"{doc.name}: links to nothing: {broken}"
