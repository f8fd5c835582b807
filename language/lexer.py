"""Split ``.sdf`` text into tokens, and map byte offsets back to line and column.

The lexer is one compiled regular expression; tokens are kept as parallel lists
(kind, text, start, end offsets) because the parser only ever indexes them, and a
1,000-object script must lex in a few milliseconds. Line and column are computed only
when a ``Span`` is needed (``Source.span``), by bisecting the line starts.

Token kinds: ``num``, ``name``, ``str``, ``eof``, and each punctuation mark as itself
(``{ } ( ) , + - * / = . ..``). Whitespace and ``#`` comments are skipped.
"""
from __future__ import annotations

import re
from bisect import bisect_right
from itertools import accumulate, chain
from operator import itemgetter
from typing import List

from .errors import SdfcError
from .model import Span

# Each match is (skipped whitespace and comments, one token). The token alternatives
# cover every character that the skip part cannot take, plus the end of the text, so
# the skip part never gives characters back and the lengths add up to the offsets.
_TOKEN = re.compile(
    r"""([ \t\r\n\f\v]*(?:\#[^\n]*[ \t\r\n\f\v]*)*)
    ( [A-Za-z_][A-Za-z0-9_]*
    | [{}(),]
    | (?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][+-]?\d+)?
    | \.\.
    | "[^"\n]*"?
    | [^ \t\r\n\f\v]
    | \Z )""",
    re.VERBOSE,
)
# Kind by first character; '.' (also '..' and '.5'), '"' and unknown ones are fixed up.
_KIND_OF = {c: "name" for c in "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_"}
_KIND_OF.update({c: "num" for c in "0123456789"})
_KIND_OF.update({c: c for c in "{}(),+-*/="})
_KIND_OF.update({".": ".", '"': "str", "": "eof"})
_first_char = itemgetter(slice(0, 1))


class Source:
    """One file's text, with offset -> Span conversion for every diagnostic."""

    __slots__ = ("path", "text", "_line_starts")

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text
        starts = [0]
        find = text.find
        i = find("\n")
        while i >= 0:
            starts.append(i + 1)
            i = find("\n", i + 1)
        self._line_starts = starts

    def span(self, start: int, end: int) -> Span:
        """The span of ``text[start:end]``, clipped to the first line it touches."""
        line = bisect_right(self._line_starts, start)
        line_start = self._line_starts[line - 1]
        if line < len(self._line_starts):
            end = min(end, self._line_starts[line] - 1)
        end = max(end, start + 1)
        return Span(self.path, line, start - line_start + 1, end - line_start + 1)

    def error(self, message: str, start: int, end: int) -> SdfcError:
        return SdfcError(message, self.span(start, end), self.text)


class Tokens:
    """The token lists of one source; index ``len - 1`` is always ``eof``."""

    __slots__ = ("kinds", "texts", "starts", "ends")

    kinds: List[str]
    texts: List[str]
    starts: List[int]
    ends: List[int]


def tokenize(src: Source) -> Tokens:
    # Everything per token runs in C (findall, map, accumulate); only rare tokens
    # ('.', strings, bad characters) are looked at one by one.
    pairs = _TOKEN.findall(src.text)
    if len(pairs) > 1 and pairs[-2][1] == "":  # findall's extra empty match at the very end
        pairs.pop()
    offsets = list(accumulate(map(len, chain.from_iterable(pairs))))
    toks = Tokens()
    toks.starts = offsets[0::2]
    toks.ends = ends = offsets[1::2]
    toks.texts = texts = list(map(itemgetter(1), pairs))
    toks.kinds = kinds = list(map(_KIND_OF.get, map(_first_char, texts)))
    if None in kinds:
        k = kinds.index(None)
        c = texts[k]
        shown = c if c.isprintable() else repr(c)[1:-1]
        raise src.error(f"unexpected character '{shown}'", toks.starts[k], ends[k])
    if "str" in kinds:
        for k in (k for k, kind in enumerate(kinds) if kind == "str"):
            if len(texts[k]) == 1 or texts[k][-1] != '"':
                raise src.error("unterminated string; add the closing '\"' on this line", toks.starts[k], ends[k])
    if "." in kinds:
        for k in (k for k, kind in enumerate(kinds) if kind == "."):
            kinds[k] = texts[k] if texts[k] in (".", "..") else "num"
    # End of file is reported just after the last token, where a missing '}' belongs.
    at = ends[-2] if len(ends) > 1 else 0
    toks.starts[-1], ends[-1] = at, at + 1
    return toks
