"""Lexer and parser units: tokens, offsets, precedence, folding, block structure."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sdfc.language import SdfcError
from sdfc.language.lexer import Source, _precise, tokenize
from sdfc.language.parser import parse
from sdfc.language.syntax import Binary, Block, Call, For, Include, Let, Member, Unary, Var, Vector, Word


def tokens(text):
    t = tokenize(Source("t.sdf", text))
    return list(zip(t.kinds, t.texts))


def parse_text(text):
    return parse(Source("t.sdf", text))


def expr(text):
    (let,) = parse_text(f"let x = {text}")
    return let.value


def test_tokens_and_kinds():
    assert tokens("sphere { radius 1.5e-3 } # note") == [
        ("name", "sphere"), ("{", "{"), ("name", "radius"), ("num", "1.5e-3"), ("}", "}"), ("eof", "")]


def test_range_dots_are_not_a_decimal_point():
    assert tokens("0..10 .5 v.x 2.") == [
        ("num", "0"), ("..", ".."), ("num", "10"), ("num", ".5"), ("name", "v"), (".", "."),
        ("name", "x"), ("num", "2."), ("eof", "")]


def test_token_positions_survive_comments_and_blank_lines():
    src = Source("t.sdf", "# a comment\n\n  let   x = 1 # tail\n\tsphere")
    t = tokenize(src)
    spans = [src.span(k, k + 1) for k in range(len(t.kinds))]
    assert [(sp.line, sp.col, sp.end_col) for sp in spans[:4]] == [(3, 3, 6), (3, 9, 10), (3, 11, 12), (3, 13, 14)]
    assert (spans[4].line, spans[4].col) == (4, 2)
    assert (spans[-1].line, spans[-1].col) == (4, 8)  # end of file: just after the last token


@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(["a", "b1", "_", "0", "12", "3.5", ".5", "2.", "1e5", "1e-5", "1E+2", "e", "..",
                                 ".", "-", "+", "*", "/", "=", "(", ")", "{", "}", ",", " ", "  ", "\t", "\n",
                                 "\r\n", "# c", '"s"', "x.y", "\f"]), max_size=40))
def test_cheap_and_precise_lexing_agree(pieces):
    """Whatever path a line takes, tokens and columns are those of the precise lexer."""
    text = "".join(pieces)
    src = Source("t.sdf", text)
    t = tokenize(src)
    want = []
    for number, raw in enumerate(text.split("\n"), 1):
        want += [(number, col + 1, tok) for col, tok in _precise(raw)]
    got = [(src.span(k, k + 1).line, src.span(k, k + 1).col, t.texts[k]) for k in range(len(t.kinds) - 1)]
    assert got == want
    # a span of several tokens ends where its last token ends when that is on the first
    # token's line (a block's span: the last token of a cheaply split line is placed by
    # the line's trailing blanks), else where the first token ends
    ends = [col + len(tok) for _, col, tok in want]
    for k in range(len(t.kinds) - 1):
        for last in range(k + 1, len(t.kinds)):
            same = t.lines[last] == t.lines[k] and t.kinds[last] != "eof"
            assert src.span(k, last + 1).end_col == (ends[last] if same else ends[k]), (k, last, text)


def test_empty_and_blank_sources():
    assert tokens("") == [("eof", "")]
    assert tokens("  \n # only a comment\n") == [("eof", "")]
    assert parse_text("\n\n") == []


def test_precedence_and_associativity():
    e = expr("1 - 2 - 3 * 4 / x")
    assert isinstance(e, Binary) and e.op == "-"
    assert isinstance(e.left, Binary) and e.left.op == "-"
    right = e.right
    assert right.op == "/" and right.left.op == "*" and isinstance(right.right, Var)


def test_unary_minus_binds_tighter_than_multiply():
    e = expr("-a * b")
    assert isinstance(e, Binary) and e.op == "*" and isinstance(e.left, Unary)


def test_literals_fold_to_constants():
    assert expr("-2.5").value == -2.5
    assert expr("(1, -2, 3e2)").value == (1.0, -2.0, 300.0)
    assert expr("true").value is True
    v = expr("(1, a, 3)")
    assert isinstance(v, Vector) and isinstance(v.items[1], Var)


def test_parentheses_group_and_vectors_nest_expressions():
    e = expr("(1 + 2) * 3")
    assert isinstance(e, Binary) and e.op == "*" and isinstance(e.left, Binary)
    v = expr("(1 + 2, -x, sin(y))")
    assert isinstance(v, Vector) and isinstance(v.items[2], Call)


def test_calls_and_members():
    e = expr("max(1, 2, 3).x")
    assert isinstance(e, Member) and e.field == "x" and isinstance(e.base, Call)
    assert len(e.base.args) == 3


def test_blocks_properties_and_bodies():
    (group,) = parse_text("group g { translate (1, 2, 3)  material red\n sphere { radius 1 }\n let k = 2 }")
    assert isinstance(group, Block) and group.kind == "group" and group.name == "g"
    assert list(group.props) == ["translate", "material"]
    assert isinstance(group.props["material"], Word)
    assert [type(s) for s in group.body] == [Block, Let]


def test_material_in_a_group_is_a_property_or_a_declaration():
    (group,) = parse_text("group { material red\n material blue { color (0, 0, 1) } }")
    assert isinstance(group.props["material"], Word) and group.props["material"].name == "red"
    (decl,) = group.body
    assert isinstance(decl, Block) and decl.kind == "material" and decl.name == "blue"


def test_inline_material_is_a_block_value():
    (sphere,) = parse_text("sphere { radius 1  material { color (1, 0, 0)  shininess 5 } }")
    inline = sphere.props["material"]
    assert isinstance(inline, Block) and inline.kind == "material" and list(inline.props) == ["color", "shininess"]


def test_for_and_include():
    loop, inc = parse_text('for i in 0..n + 1 { sphere { radius 1 } }\ninclude "other.sdf"')
    assert isinstance(loop, For) and loop.var == "i" and isinstance(loop.high, Binary)
    assert isinstance(inc, Include) and inc.path == "other.sdf"


def test_newlines_do_not_matter():
    one = parse_text("sphere { radius 1 position (0, 1, 0) }")[0]
    many = parse_text("sphere\n{\nradius\n1\nposition\n(0,\n1,\n0)\n}")[0]
    assert list(one.props) == list(many.props) == ["radius", "position"]


def test_deep_nesting_is_an_error_not_a_crash():
    with pytest.raises(SdfcError, match="nesting is too deep"):
        parse_text("let x = " + "(" * 500 + "1" + ")" * 500)
    with pytest.raises(SdfcError, match="nesting is too deep"):
        parse_text("let x = " + "-" * 500 + "1")


@pytest.mark.parametrize("text, message", [
    ("sphere { radius 1", "expected '}' to close the sphere block opened at line 1, found end of file"),
    ("for i in 0..3 {", "expected '}' to close the loop opened at line 1, found end of file"),
    ("let = 3", "expected a name after 'let', found '='"),
    ("sphere { radius 1 + }", "expected a value after '+', found '}'"),
    ("let x = (1, 2, 3", "expected ',' or ')' to close the vector, found end of file"),
    ("let x = (1 2)", "expected ',' or ')' to close '(', found '2'"),
    ("group { translate (0, 0, 0) wobble 3 }", "unknown property or statement 'wobble' in this group"),
    ("camera { pos (0, 0, 0) }", "camera has no property 'pos'; did you mean 'position'?"),
    ("render { precision 32 }", "expected a name after 'precision', found '32'"),
    ("sphere { radius 1 material 3 }", "expected a material name or '{' after 'material', found '3'"),
    ("include other.sdf", "expected a quoted file name after 'include', found 'other'"),
    ("3", "expected a statement at the top level, found '3'"),
])
def test_syntax_errors(text, message):
    with pytest.raises(SdfcError) as info:
        parse_text(text)
    assert info.value.message == message
    assert info.value.span is not None and info.value.span.file == "t.sdf"


_NUMS = st.sampled_from(["1", "0.4", "2.5", "12", "2.", ".5", "1e3", "0.35"])
_ODD_NUMS = st.sampled_from(["-2.5", "-0", "0", "1e13", "- 3", "2 + 1", "r", "true", "1e-3", "-.5", "7 # note"])
_VECS = st.sampled_from(["(1, 2, 3)", "(-1,0.5 ,2)", "( 1 , 2 , 3 )", "(0, 1, 0)", "(0.3, 0.2, 0.4)"])
_ODD_VECS = st.sampled_from(["(1, 2)", "(1, 2, 3, 4)", "(1, 2, x)", "(1e20, 0, 0)", "(0, 0, 0)", "(1, -0, 2)",
                             "(- 1, 2, 3)", "(1, 2, 3).x", "0.5"])
_MATS = st.sampled_from(["m", "n"])
_ODD_MATS = st.sampled_from(["q", "{ color (1, 0, 0) }", "1", "later"])
_TYPES = {"a number": (_NUMS, _ODD_NUMS), "a vector": (_VECS, _ODD_VECS), "a material": (_MATS, _ODD_MATS)}


@st.composite
def shape_lines(draw):
    """A shape statement on one line, valid most of the time (so the fast path is taken),
    with odd values, misspelt or repeated properties, comments and neighbours now and then."""
    from sdfc.language.blocks import PROPS

    from sdfc.language.blocks import REQUIRED

    kind = draw(st.sampled_from(["sphere", "box", "torus", "boxframe", "plane", "capsule"]))
    optional = [n for n in PROPS[kind] if n not in REQUIRED[kind] and n != "material"]
    chosen = list(REQUIRED[kind]) + ["material"] + draw(st.lists(st.sampled_from(optional), unique=True))
    chosen = draw(st.permutations(chosen))
    odd = draw(st.integers(0, 3)) == 0  # one line in four has something wrong or unusual
    if odd and draw(st.booleans()):
        chosen = draw(st.sampled_from([chosen[1:], chosen + chosen[:1], chosen + ["radiu"], chosen + ["scale"]]))
    props = []
    for name in chosen:
        usual, unusual = _TYPES.get(PROPS[kind].get(name), (_NUMS, _ODD_NUMS))
        props.append((name, draw(unusual if odd and draw(st.integers(0, 2)) == 0 else usual)))
    gap = draw(st.sampled_from([" ", "  ", "\t", " "]))
    body = gap.join(f"{n} {v}" for n, v in props)
    name = draw(st.sampled_from(["", "", "", " ball"]))
    end = draw(st.sampled_from([" }", "}", " } ", " }", " } # c", " } sphere { radius 1 material m }"])
               if odd else st.sampled_from([" }", "}", " } "]))
    return f"{draw(st.sampled_from(['', '  ', chr(9)]))}{kind}{name} {{{gap}{body}{end}"


@settings(max_examples=300, deadline=None)
@given(st.lists(shape_lines(), min_size=1, max_size=4), st.booleans())
def test_the_fast_path_for_literal_shape_lines_is_the_ordinary_parse(lines, in_group):
    """A shape statement alone on its line with literal values skips the expression parse
    (parser.py ``line_shape``): whatever the line, the scene, its warnings and spans, or the
    error and its place, are those of the ordinary path."""
    from sdfc.language import parse_string
    from sdfc.language import parser as parser_mod

    head = "material m { color (1, 1, 1) }\nmaterial n { color (0, 1, 0) }\nlight { position (0, 5, 0) emission (1, 1, 1) }\n"
    text = (head + ("group { material n\n" if in_group else "") + "\n".join(lines) + ("\n}\n" if in_group else "\n")
            + "material later { color (1, 1, 0) }\n")

    def run():
        try:
            return parse_string(text, "fast.sdf")
        except SdfcError as err:
            return str(err)

    fast = run()
    ordinary = parser_mod._Parser.line_shape
    try:
        parser_mod._Parser.line_shape = lambda self, i: None
        slow = run()
    finally:
        parser_mod._Parser.line_shape = ordinary
    assert fast == slow


def test_literal_shape_lines_take_the_fast_path():
    """The fast path is taken for the lines it is for (so the test above compares two paths)."""
    src = Source("t.sdf", "material m { color (1, 1, 1) }\nsphere { radius 0.4 position (-1, 0.4, 2.5) material m }\n"
                          "  box b {extents (1, 2, 3)\trotation (0, 45, 0) material m} \nsphere { radius r material m }\n")
    kinds = [type(node).__name__ for node in parse(src)]
    assert kinds == ["Block", "LineShape", "LineShape", "Block"]
