"""Split ``.sdf`` text into tokens, and map tokens back to line and column.

Speed matters here (a 1,000-object script must parse and check in well under 50 ms),
and a regular expression match per token costs more than the rest of the front end.
So lines are lexed the cheap way when they can be: punctuation is padded with spaces
(``str.replace``) and each line split on whitespace, both in C. Each distinct piece is
then checked to be exactly one token of the precise lexer (pieces repeat, so this is a
few hundred checks); lines with comments, strings, unusual characters or a piece that is
not one token (``v.x``, ``1e-5``) are lexed precisely, with the regular expression
``_TOKEN``. tests/language/test_parser.py checks that both ways agree.

Tokens are parallel lists (kind, text, line). Syntax nodes refer to tokens by index, and
a column is computed only when a ``Span`` needs it: for the first token of a line from
its indentation, otherwise by lexing that one line precisely (cached). No token spans
two lines, so a token's columns are ``col .. col + len(text)``.

Token kinds: ``num``, ``name``, ``str``, ``eof``, and each punctuation mark as itself
(``{ } ( ) , + - * / = . ..``).
"""
from __future__ import annotations

import re
from typing import Dict, List, Optional

from .errors import SdfcError
from .model import Span

_BLANK = " \t\r\f\v"

# The precise lexer: (skipped whitespace and comments, one token) per match. The token
# alternatives cover every character the skip part cannot take, plus the end of the line.
_TOKEN = re.compile(
    r"""([ \t\r\f\v]*(?:\#[^\n]*)?)
    ( [A-Za-z_][A-Za-z0-9_]*
    | [{}(),]
    | (?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][+-]?\d+)?
    | \.\.
    | "[^"\n]*"?
    | [^ \t\r\f\v]
    | \Z )""",
    re.VERBOSE,
)

# The cheap lexer pads these with spaces and splits. '.' is not padded (numbers), '..'
# is; a piece that is not exactly one precise token sends its lines to the precise lexer.
_PADDED = "{}(),+-*/="
_ONE_TOKEN = re.compile(
    r'[A-Za-z_][A-Za-z0-9_]*|(?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][+-]?\d+)?|\.\.?|[{}(),+\-*/=]|"[^"\n]*"'
).fullmatch
# Characters that str.split and the precise lexer would treat differently.
_ODD_CHAR = re.compile(r"[^\t\n\v\f\r -~]").search


def _pad(text: str) -> str:
    for c in _PADDED:
        text = text.replace(c, f" {c} ")
    return text.replace("..", " .. ")


_KIND_OF = {c: "name" for c in "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_"}
_KIND_OF.update({c: "num" for c in "0123456789"})
_KIND_OF.update({c: c for c in "{}(),+-*/="})
_KIND_OF.update({".": ".", '"': "str", "": "eof"})


class Tokens:
    """Parallel token lists; the last token is always ``eof``."""

    __slots__ = ("kinds", "texts", "lines", "line_first")

    def __init__(self):
        self.kinds: List[str] = []
        self.texts: List[str] = []
        self.lines: List[int] = []  # 1-based line of each token
        self.line_first: List[int] = [0]  # index of the first token of each line (1-based)


class Source:
    """One file's text and tokens, with token -> Span conversion for every diagnostic."""

    __slots__ = ("path", "text", "tokens", "_lines", "_cols")

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text
        self.tokens: Optional[Tokens] = None
        self._lines = text.split("\n")
        self._cols: Dict[int, List[int]] = {}  # line -> 0-based start column of each token

    def span(self, start: int, end: int) -> Span:
        """The span of tokens ``start .. end - 1``, clipped to the first line it touches."""
        toks = self.tokens
        if toks.kinds[start] == "eof":
            if start == 0:
                return Span(self.path, 1, 1, 2)
            line, col = toks.lines[start - 1], self._col(start - 1) + len(toks.texts[start - 1])
            return Span(self.path, line, col + 1, col + 2)
        line = toks.lines[start]
        col = self._col(start)
        last = max(start, end - 1)
        if last > start and toks.lines[last] == line and toks.kinds[last] != "eof":
            plain = self.plain_line(line) if toks.line_first[line + 1] == last + 1 else None
            if plain is not None:
                # the last token of a line split the cheap way (no comment, no string):
                # it ends where the line's trailing blanks begin, no precise lexing
                end_col = len(plain.rstrip(_BLANK))
            else:
                end_col = self._col(last) + len(toks.texts[last])
        else:
            end_col = col + max(1, len(toks.texts[start]))
        return Span(self.path, line, col + 1, end_col + 1)

    def plain_line(self, line: int) -> Optional[str]:
        """The text of line ``line`` (1-based) when the lexer split it the cheap way (no
        comment, string or piece it had to lex precisely), else None."""
        return None if line in self._cols else self._lines[line - 1]

    def error(self, message: str, start: int, end: int) -> SdfcError:
        return SdfcError(message, self.span(start, end), self.text)

    def _col(self, k: int) -> int:
        toks = self.tokens
        line = toks.lines[k]
        first = toks.line_first[line]
        cols = self._cols.get(line)
        if cols is None:
            raw = self._lines[line - 1]
            if k == first:
                return len(raw) - len(raw.lstrip(_BLANK))
            cols = self._cols[line] = [c for c, _ in _precise(raw)]
        return cols[k - first]


def _precise(raw: str):
    """(column, text) of each token of one line, by the precise lexer."""
    out = []
    col = 0
    for skip, text in _TOKEN.findall(raw):
        col += len(skip)
        if not text:
            break
        out.append((col, text))
        col += len(text)
    return out


#: The text of the token that stands in for a run of rows (language/batch.py), before
#: the run's number; its kind is ``rows``.
ROWS_TEXT = "\x00rows"


def tokenize(src: Source, rows=None) -> Tokens:
    """``rows``: a language/batch.py Scan; its rows' lines are skipped, one ``rows``
    token standing in for each run of them."""
    if rows is None:
        padded = _pad(src.text).split("\n")
        odd = _ODD_CHAR(src.text) is not None
    else:  # padded line by line, the rows' lines not at all (their characters are plain)
        padded = ["" if skip else _pad(raw) for raw, skip in zip(src._lines, rows.skipped)]
        odd = _ODD_CHAR("\n".join(padded)) is not None

    def needs_precise(raw: str, number: int) -> bool:
        return "#" in raw or '"' in raw or (odd and _ODD_CHAR(raw) is not None)

    toks, trouble = _lex_lines(src, padded, needs_precise, raise_errors=False, rows=rows)
    distinct = set(toks.texts)
    runs = {t for t in distinct if t.startswith(ROWS_TEXT)} if rows is not None else set()
    distinct -= runs
    bad = {t for t in distinct if not _ONE_TOKEN(t)}
    if bad or trouble:
        # Some cheap piece is not one token (or a precise line has an error): lex those
        # lines precisely too, in order, so the first problem in the file is reported.
        def needs_precise_too(raw: str, number: int) -> bool:
            return needs_precise(raw, number) or not bad.isdisjoint(padded[number - 1].split())

        toks, _ = _lex_lines(src, padded, needs_precise_too, raise_errors=True, rows=rows)
        distinct = set(toks.texts) - runs
    # a kind per distinct text, then one dict look-up per token (texts repeat: a 10^5-line
    # script has millions of tokens and a few hundred thousand distinct texts at most)
    kind_of = {t: _KIND_OF.get(t[:1]) for t in distinct}
    kind_of.update((t, "rows") for t in runs)
    kinds = toks.kinds = list(map(kind_of.__getitem__, toks.texts))
    if "." in kinds:
        texts = toks.texts
        for k in [k for k, kind in enumerate(kinds) if kind == "."]:
            kinds[k] = texts[k] if texts[k] in (".", "..") else "num"
    kinds.append("eof")
    toks.texts.append("")
    toks.lines.append(toks.lines[-1] if toks.lines else 1)
    src.tokens = toks
    return toks


def _lex_lines(src: Source, padded, needs_precise, raise_errors: bool, rows=None):
    toks = Tokens()
    texts, lines, line_first = toks.texts, toks.lines, toks.line_first
    trouble = False
    src._cols.clear()
    skipped = rows.skipped if rows is not None else None
    for number, raw in enumerate(src._lines, 1):
        line_first.append(len(texts))
        if skipped is not None and skipped[number - 1]:
            run = rows.starts.get(number - 1)
            if run is not None:
                texts.append(f"{ROWS_TEXT}{run}")
                lines.append(number)
            continue
        if needs_precise(raw, number):
            found = _precise(raw)
            err = _line_error(src, number, found)
            if err is not None:
                if raise_errors:
                    raise err
                trouble = True
            src._cols[number] = [c for c, _ in found]
            pieces = [t for _, t in found]
        else:
            pieces = padded[number - 1].split()
        if pieces:
            texts.extend(pieces)
            lines.extend([number] * len(pieces))
    line_first.append(len(texts))
    return toks, trouble


def _line_error(src: Source, number: int, found) -> Optional[SdfcError]:
    """The first bad character or unterminated string on a precisely lexed line, if any."""
    for col, text in found:
        c = text[0]
        if c in _KIND_OF and c != '"':
            continue
        if c == '"':
            if len(text) > 1 and text[-1] == '"':
                continue
            message = "unterminated string; add the closing '\"' on this line"
        else:
            shown = c if c.isprintable() else repr(c)[1:-1]
            message = f"unexpected character '{shown}'"
        return SdfcError(message, Span(src.path, number, col + 1, col + 1 + len(text)), src.text)
    return None
