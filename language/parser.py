"""Recursive-descent parser: tokens of one ``.sdf`` file -> a list of statements.

Hand-written for speed (a 1,000-object script parses in a few milliseconds) and for
messages that say what was expected where. The parser knows which names are properties
of which block (``blocks.PROPS``), so a misspelt property is reported here with a
suggestion; types, ranges and names of variables are the evaluator's business.

Grammar (newlines are not significant; ``#`` starts a comment)::

    script    := statement*
    statement := 'let' NAME '=' expr
               | 'for' NAME 'in' expr '..' expr '{' statement* '}'
               | 'include' STRING
               | BLOCK [NAME] '{' (property | statement)* '}'
    property  := NAME (expr | NAME | '{' property* '}')
    expr      := term (('+' | '-') term)*
    term      := unary (('*' | '/') unary)*
    unary     := '-' unary | postfix
    postfix   := primary ('.' NAME)*
    primary   := NUMBER | 'true' | 'false' | NAME | NAME '(' [expr (',' expr)*] ')'
               | '(' expr ')' | '(' expr ',' expr ',' expr ')'

Only groups and CSG blocks hold statements; the other blocks hold properties only.
"""
from __future__ import annotations

import re
from typing import List, Optional

from . import blocks
from .blocks import INT, MATERIAL, NUM, PROPS, REQUIRED, SHAPE_PARAMS, VEC, WORD
from .checks import MAX_MAGNITUDE
from .errors import SdfcError, did_you_mean
from .lexer import ROWS_TEXT, Source, tokenize
from .syntax import (Binary, Block, Call, Const, For, Include, Let, LineShape, Member, Node, Rows, Statements, Unary,
                     Var, Vector, Word)

MAX_DEPTH = 100  # nesting of parentheses or blocks; far beyond any real script
_CONTINUES = frozenset(("+", "-", "*", "/", "."))
_INF = float("inf")

# The fast path for generated scripts: a top-level shape statement alone on its line, its
# values literal numbers, vectors of them and a material's name (``_Parser.line_shape``).
# A number as the lexer reads it, maybe negated; a name; no comment, string or brace
# inside; any line that is not exactly this takes the ordinary path. The line's head is
# one match, its properties matched one after another, each anchored where the last
# ended, so a line is read in time linear in its length.
_NUMBER = r"-?(?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_PROP = (rf"[ \t]*([A-Za-z_][A-Za-z0-9_]*)[ \t]+(?:({_NUMBER})|\([ \t]*({_NUMBER})[ \t]*,[ \t]*({_NUMBER})"
         rf"[ \t]*,[ \t]*({_NUMBER})[ \t]*\)|([A-Za-z_][A-Za-z0-9_]*))")
_LINE = (rf"[ \t]*({'|'.join(sorted(SHAPE_PARAMS, key=len, reverse=True))})(?:[ \t]+([A-Za-z_][A-Za-z0-9_]*))?"
         r"[ \t]*\{([^{}#\"\n]*)\}[ \t]*")
_FAST: list = []  # (line pattern, property pattern), compiled on first use: ~4 ms no start-up should pay


def _fast_patterns():
    if not _FAST:
        _FAST.extend((re.compile(_LINE).fullmatch, re.compile(_PROP).match))
    return _FAST


def _literal(text: str) -> Optional[float]:
    """A literal number of the fast path (maybe negated) as ``number`` and ``unary`` make
    it, or None when the ordinary path would refuse it (too large, infinite)."""
    v = float(text)
    return v if -MAX_MAGNITUDE <= v <= MAX_MAGNITUDE else None


def parse(src: Source, rows: bool = False) -> List[Node]:
    """Parse a whole file; raises ``SdfcError`` at the first syntax error. ``rows``:
    runs of top-level shape lines become ``Rows`` statements (language/batch.py) when
    the file has enough of them; a syntax error anywhere is then reported by the
    ordinary parse, so its message and place never depend on them."""
    if rows:
        from .batch import scan

        found = scan(src._lines)
        if found is not None:
            try:
                return _Parser(src, found).script()
            except SdfcError:
                pass
    return _Parser(src).script()


def parse_expression(src: Source):
    """One expression that is the whole text (a ``--set`` value); raises ``SdfcError``."""
    p = _Parser(src)
    node = p.expr()
    if p.kinds[p.i] != "eof":
        raise p.error_here(f"expected the end of the value, found {p.found()}")
    return node


def _what(what) -> str:
    return what if isinstance(what, str) else what[0].format(what[1])


def _describe(kind: str, text: str) -> str:
    if kind == "eof":
        return "end of file"
    if kind == "str":
        return f"string {text}"
    return f"'{text}'"


class _Parser:
    def __init__(self, src: Source, rows=None):
        self.src = src
        toks = tokenize(src, rows)
        self.kinds, self.texts = toks.kinds, toks.texts
        self.rows = rows
        self.i = 0
        self.depth = 0

    # -- helpers ---------------------------------------------------------------------

    def error_here(self, message: str) -> SdfcError:
        i = self.i
        return self.src.error(message, i, i + 1)

    def found(self) -> str:
        return _describe(self.kinds[self.i], self.texts[self.i])

    def expect(self, kind: str, context: str) -> int:
        """Consume a token of ``kind``; returns its index."""
        i = self.i
        if self.kinds[i] != kind:
            shown = {"name": "a name", "str": "a quoted file name"}.get(kind, f"'{kind}'")
            raise self.error_here(f"expected {shown} {context}, found {self.found()}")
        self.i = i + 1
        return i

    def enter(self):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error_here(f"nesting is too deep (more than {MAX_DEPTH} levels)")

    # -- statements ------------------------------------------------------------------

    def script(self) -> List[Node]:
        out = Statements()
        kinds, texts, shapes = self.kinds, self.texts, SHAPE_PARAMS
        while kinds[self.i] != "eof":
            if texts[self.i] in shapes and kinds[self.i] == "name":
                fast = self.line_shape(self.i)
                if fast is not None:
                    out.append(fast)
                    continue
            if kinds[self.i] == "rows":
                run = self.rows.runs[int(texts[self.i][len(ROWS_TEXT):])]
                out.append(Rows(run, self.i))
                out.rows_extra += run.n - 1
                self.i += 1
                continue
            out.append(self.statement(None))
        return out

    def line_shape(self, i: int) -> Optional[LineShape]:
        """The shape statement at token i as a LineShape when it is alone on its line and
        its values are literals of the right types (what ``block`` would parse and the
        evaluator's ``props`` accept without a word); else None, and the ordinary path
        parses it, errors and all."""
        toks = self.src.tokens
        line = toks.lines[i]
        text = self.src.plain_line(line) if toks.line_first[line] == i else None
        if text is None:  # not the line's first token, or the line was lexed precisely
            return None
        whole_line, match = _fast_patterns()
        m = whole_line(text)
        if m is None:
            return None
        kind, name, body = m.groups()
        types = PROPS[kind]
        values = {}
        at = 0
        while True:
            pm = match(body, at)  # anchored where the last property ended
            if pm is None:
                break
            at = pm.end()
            prop, num, x, y, z, word = pm.groups()
            typ = types.get(prop)
            if typ is None or prop in values:
                return None
            if num:
                if typ != NUM and typ != INT:
                    return None
                v = _literal(num)
                if v is None or typ == INT and v != int(v):
                    return None
                values[prop] = int(v) if typ == INT else v
            elif x:
                vec = (_literal(x), _literal(y), _literal(z))
                if typ != VEC or None in vec:
                    return None
                values[prop] = vec
            elif typ == MATERIAL:
                values[prop] = word
            else:
                return None
        if body[at:].strip(" \t"):
            return None
        for prop in REQUIRED[kind]:
            if prop not in values:
                return None
        self.i = toks.line_first[line + 1]
        return LineShape(kind, name, values, i, self)

    def reparse(self, start: int) -> Block:
        """The ordinary parse of the block statement at token ``start`` (a LineShape's props)."""
        keep, depth = self.i, self.depth
        self.i, self.depth = start, 0
        try:
            return self.block()
        finally:
            self.i, self.depth = keep, depth

    def statement(self, parent: Block | None) -> Node:
        i = self.i
        if self.kinds[i] == "}" and parent is None:
            raise self.error_here("unexpected '}': there is no open block to close")
        if self.kinds[i] != "name":
            where = f"in this {parent.kind}" if parent else "at the top level"
            raise self.error_here(f"expected a statement {where}, found {self.found()}")
        word = self.texts[i]
        if word == "let":
            return self.let()
        if word == "for":
            return self.for_loop()
        if word == "include":
            self.i += 1
            j = self.expect("str", "after 'include'")
            return Include(self.texts[j][1:-1], j, j + 1)
        if word in blocks.BLOCKS:
            return self.block()
        if parent is not None:
            hint = did_you_mean(word, blocks.STATEMENTS + tuple(PROPS[parent.kind]))
            raise self.error_here(f"unknown property or statement '{word}' in this {parent.kind}{hint}")
        raise self.error_here(f"unknown statement '{word}'{did_you_mean(word, blocks.STATEMENTS)}")

    def let(self) -> Let:
        self.i += 1
        j = self.expect("name", "after 'let'")
        name = self.texts[j]
        if name in blocks.KEYWORDS:
            raise self.src.error(f"'{name}' is a keyword and cannot be a name", j, j + 1)
        self.expect("=", f"after 'let {name}'")
        value = self.expr(("a value for '{}'", name))
        return Let(name, value, j, j + 1)

    def for_loop(self) -> For:
        start = self.i
        self.i += 1
        j = self.expect("name", "after 'for' (the loop variable)")
        var = self.texts[j]
        if var in blocks.KEYWORDS:
            raise self.src.error(f"'{var}' is a keyword and cannot be a name", j, j + 1)
        if self.kinds[self.i] != "name" or self.texts[self.i] != "in":
            raise self.error_here(f"expected 'in' after 'for {var}', found {self.found()}")
        self.i += 1
        low = self.expr("the start of the range (for i in 0..N)")
        self.expect("..", "in the range (write it as start..end)")
        high = self.expr("the end of the range (for i in 0..N)")
        loop = For(var, low, high, start, j + 1, j, j + 1)
        open_i = self.expect("{", "to start the loop body")
        self.enter()
        while self.kinds[self.i] != "}":
            if self.kinds[self.i] == "eof":
                raise self.unclosed("loop", open_i)
            loop.body.append(self.statement(None))
        self.depth -= 1
        self.i += 1
        return loop

    def unclosed(self, what: str, open_i: int) -> SdfcError:
        line = self.src.span(open_i, open_i + 1).line
        return self.error_here(f"expected '}}' to close the {what} opened at line {line}, found end of file")

    def block(self) -> Block:
        i = self.i
        kind = self.texts[i]
        self.i += 1
        block = Block(kind, None, i, i + 1)
        if self.kinds[self.i] == "name" and kind not in ("camera", "render", "light"):
            j = self.i
            block.name, block.name_start, block.name_end = self.texts[j], j, j + 1
            self.i += 1
        elif kind == "material":
            raise self.error_here(f"expected a material name after 'material', found {self.found()}")
        open_i = self.i
        if self.kinds[open_i] != "{":
            raise self.error_here(f"expected '{{' to open the {kind} block, found {self.found()}")
        self.i += 1
        self.block_body(block, open_i)
        return block

    def block_body(self, block: Block, open_i: int):
        """Everything up to and including the closing brace."""
        props = PROPS[block.kind]
        holds_statements = block.kind in blocks.CONTAINERS
        kinds, texts = self.kinds, self.texts
        self.enter()
        while True:
            i = self.i
            kind = kinds[i]
            if kind == "}":
                break
            if kind == "eof":
                raise self.unclosed(f"{block.kind} block", open_i)
            name = texts[i]
            if kind == "name" and name == "frames" and block.kind == "render":
                self.frames(block)
            elif kind == "name" and name in props and not (
                holds_statements and name == "material" and kinds[i + 1] == "name" and kinds[i + 2] == "{"
            ):
                self.prop(block, props[name])
            elif holds_statements:
                block.body.append(self.statement(block))
            else:
                raise self.bad_property(block)
        self.depth -= 1
        self.i += 1

    def bad_property(self, block: Block) -> SdfcError:
        i = self.i
        props = PROPS[block.kind]
        if self.kinds[i] != "name":
            return self.error_here(f"expected a property of {block.kind} or '}}', found {self.found()}")
        name = self.texts[i]
        if name in blocks.SHAPES + blocks.CONTAINERS:
            return self.error_here(f"a {name} cannot go inside a {block.kind}; put both in a group")
        if name in blocks.STATEMENTS:
            return self.error_here(f"'{name}' cannot go inside a {block.kind} block")
        hint = did_you_mean(name, props) or f" (it has: {', '.join(props)})"
        return self.error_here(f"{block.kind} has no property '{name}'{hint}")

    def frames(self, block: Block):
        """``frames FIRST..LAST`` in a render block: the settings frame_first and frame_last."""
        for name in ("frame_first", "frame_last"):
            if name in block.props:
                first = self.src.span(block.props[name].start, block.props[name].end)
                raise self.error_here(f"the frame range is given twice in this render block (first at line {first.line})")
        self.i += 1
        block.props["frame_first"] = self.expr("the first frame (frames 0..119)")
        self.expect("..", "in the frame range (write it as first..last, both included)")
        block.props["frame_last"] = self.expr("the last frame (frames 0..119)")

    def prop(self, block: Block, typ: str):
        i = self.i
        name = self.texts[i]
        if name in block.props:
            first = self.src.span(block.props[name].start, block.props[name].end)  # its value
            raise self.error_here(f"'{name}' is given twice in this {block.kind} (first at line {first.line})")
        self.i += 1
        j = self.i
        if typ == MATERIAL and self.kinds[j] == "{":
            inline = Block("material", None, j, j + 1)
            self.i += 1
            self.block_body(inline, j)
            value: Node = inline
        elif typ in (MATERIAL, WORD):
            if self.kinds[j] != "name":
                wanted = "a material name or '{'" if typ == MATERIAL else "a name"
                raise self.error_here(f"expected {wanted} after '{name}', found {self.found()}")
            self.i += 1
            value = Word(self.texts[j], j, j + 1)
        elif self.kinds[j] == "num" and self.kinds[j + 1] not in _CONTINUES:  # the common case
            self.i = j + 1
            value = self.number(j)
        else:
            value = self.expr(("a value for '{}'", name))
        block.props[name] = value

    # -- expressions -----------------------------------------------------------------

    def expr(self, what="a value") -> Node:
        """An expression; ``what`` (text, or a format string and argument) names it in errors."""
        kinds, i = self.kinds, self.i
        # Fast paths for literals, by far the most common values.
        kind = kinds[i]
        if kind == "num" and kinds[i + 1] not in _CONTINUES:
            self.i = i + 1
            return self.number(i)
        if kind == "(":
            const = self.literal_vector(i)
            if const is not None:
                return const
        left = self.term(what)
        while kinds[self.i] in ("+", "-"):
            op_i = self.i
            self.i += 1
            right = self.term(("a value after '{}'", kinds[op_i]))
            left = Binary(kinds[op_i], left, right)
        return left

    def term(self, what) -> Node:
        left = self.unary(what)
        kinds = self.kinds
        while kinds[self.i] in ("*", "/"):
            op_i = self.i
            self.i += 1
            right = self.unary(("a value after '{}'", kinds[op_i]))
            left = Binary(kinds[op_i], left, right)
        return left

    def unary(self, what) -> Node:
        i = self.i
        if self.kinds[i] == "-":
            self.i += 1
            self.enter()
            operand = self.unary("a value after '-'")
            self.depth -= 1
            if type(operand) is Const and type(operand.value) is float:
                return Const(-operand.value, i, operand.end)
            return Unary("-", operand, i)
        node = self.primary(what)
        while self.kinds[self.i] == ".":
            self.i += 1
            j = self.expect("name", "after '.' (a vector component x, y or z)")
            node = Member(node, self.texts[j], j, j + 1)
        return node

    def literal_vector(self, i: int):
        """``(a, b, c)`` of plain (possibly negated) numbers as one Const, else None."""
        kinds, texts = self.kinds, self.texts
        values = []
        j = i + 1
        for sep in (",", ",", ")"):
            negate = kinds[j] == "-"
            if negate:
                j += 1
            if kinds[j] != "num" or kinds[j + 1] != sep:
                return None
            v = float(texts[j])
            values.append(-v if negate else v)
            j += 2
        if kinds[j] in _CONTINUES or _INF in values or -_INF in values:
            return None
        self.i = j
        return Const((values[0], values[1], values[2]), i, j)

    def number(self, i: int) -> Const:
        value = float(self.texts[i])
        if value == _INF:
            raise self.src.error("number is too large", i, i + 1)
        return Const(value, i, i + 1)

    def primary(self, what) -> Node:
        i = self.i
        kind = self.kinds[i]
        start, end = i, i + 1
        if kind == "num":
            self.i += 1
            return self.number(i)
        if kind == "name":
            name = self.texts[i]
            self.i += 1
            if name in ("true", "false"):
                return Const(name == "true", start, end)
            if name in blocks.KEYWORDS:
                self.i -= 1
                raise self.missing_operand(what, f"keyword '{name}'")
            if self.kinds[self.i] == "(":
                return self.call(name, start, end)
            return Var(name, start, end)
        if kind == "(":
            return self.parenthesized()
        raise self.missing_operand(what, self.found())

    def missing_operand(self, what, found: str) -> SdfcError:
        """A missing value; after an operator that ends its line (``let a = 1 +``), the
        error is placed at the operator, not at whatever starts the next line."""
        i = self.i
        lines = self.src.tokens.lines
        if i > 0 and self.kinds[i - 1] in ("+", "-", "*", "/") and (
                self.kinds[i] == "eof" or lines[i - 1] != lines[i]):
            return self.src.error(f"'{self.kinds[i - 1]}' at the end of the line has no value after it "
                                  f"(the next line starts with {found})", i - 1, i)
        return self.error_here(f"expected {_what(what)}, found {found}")

    def call(self, name: str, start: int, name_end: int) -> Call:
        self.i += 1
        self.enter()
        args = []
        if self.kinds[self.i] != ")":
            args.append(self.expr(("an argument of {}()", name)))
            while self.kinds[self.i] == ",":
                self.i += 1
                args.append(self.expr(("an argument of {}()", name)))
        if self.kinds[self.i] != ")":
            raise self.error_here(f"expected ',' or ')' in the call of {name}(), found {self.found()}")
        self.depth -= 1
        self.i += 1
        return Call(name, args, start, name_end, self.i)

    def parenthesized(self) -> Node:
        open_i = self.i
        self.i += 1
        self.enter()
        items = [self.expr("a value after '('")]
        while self.kinds[self.i] == ",":
            self.i += 1
            items.append(self.expr("a vector component"))
        if self.kinds[self.i] != ")":
            if len(items) == 1:
                context = "to close '('"
            else:
                context = "to close the vector"
            raise self.error_here(f"expected ',' or ')' {context}, found {self.found()}")
        self.depth -= 1
        self.i += 1
        start, end = open_i, self.i
        if len(items) == 1:
            return items[0]
        if len(items) != 3:
            raise self.src.error(f"a vector has 3 components, found {len(items)}", start, end)
        if all(type(it) is Const and type(it.value) is float for it in items):
            return Const((items[0].value, items[1].value, items[2].value), start, end)
        return Vector(items, start, end)
