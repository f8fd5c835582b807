"""Each script in bad/ fails with exactly the message, line and column in its header.

The header is ``# expect: [FILE:]LINE:COL: error: MESSAGE``; FILE (relative to bad/)
is given when the error is in an included file.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from sdfc.language import SdfcError, load

BAD = Path(__file__).resolve().parent / "bad"
SCRIPTS = sorted(BAD.glob("*.sdf"))


def expected(path: Path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name} has no '# expect:' header"
    spec = first[len("# expect: "):]
    head, _, message = spec.partition(": error: ")
    parts = head.split(":")
    file = BAD / parts[0] if len(parts) == 3 else path
    return file, int(parts[-2]), int(parts[-1]), message


def test_there_are_enough_bad_scripts():
    assert len(SCRIPTS) >= 30


@pytest.mark.parametrize("path", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_bad_script(path: Path):
    file, line, col, message = expected(path)
    with pytest.raises(SdfcError) as info:
        load(str(path))
    err = info.value
    assert err.message == message
    assert err.span is not None
    assert Path(err.span.file).resolve() == file.resolve()
    assert (err.span.line, err.span.col) == (line, col)
    text = str(err).splitlines()
    assert text[0] == f"{err.span.file}:{line}:{col}: error: {message}"
    # The source line and a caret under the span follow the one-line head; an error in
    # an included file ends with one "included from here" note per including file.
    notes = text[3:]
    assert len(text) >= 3 and text[2].strip("| ").startswith("^")
    assert all(": note: included from here" in note for note in notes)
    assert bool(notes) == (file.resolve() != path.resolve())
    assert text[2].index("^") - text[2].index("|") - 2 == col - 1
