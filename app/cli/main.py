"""Entry point of the ``sdfc`` command: dispatches to one module per subcommand.

Each ``sdfc.cli.cmd_<name>`` module defines ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``. Every user error is an ``SdfcError`` and prints as one
positioned message with exit status 1; an unexpected exception prints one line
(``SDFC_DEBUG=1`` shows the traceback) with status 2. No traceback reaches a user.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from sdfc.language.errors import SdfcError

COMMANDS = ("render", "watch", "check", "import", "plan", "dump", "ir", "asm", "compile", "cache", "tradeoff")


def _columns() -> int:
    """The terminal's width as shutil.get_terminal_size reads it (COLUMNS, else the
    terminal on stdout, else 80), without importing shutil."""
    try:
        return int(os.environ["COLUMNS"])
    except (KeyError, ValueError):
        pass
    try:
        return os.get_terminal_size(sys.__stdout__.fileno()).columns or 80
    except (AttributeError, ValueError, OSError):
        return 80


class _Formatter(argparse.HelpFormatter):
    """argparse's help formatter, given the terminal's width: its own asks shutil, whose
    import (bz2 and lzma with it) cost every command ~7 ms of start-up, help or not
    (argparse makes a formatter in each add_argument)."""

    def __init__(self, prog, indent_increment=2, max_help_position=24, width=None):
        super().__init__(prog, indent_increment, max_help_position, _columns() - 2 if width is None else width)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, status 1, like every other user error (no usage dump)
        print(f"sdfc: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        sys.exit(1)


def _load(name):
    try:
        return importlib.import_module(f"sdfc.cli.cmd_{name}")
    except ModuleNotFoundError as exc:
        if exc.name == f"sdfc.cli.cmd_{name}":
            return None
        raise


def build_parser(only=None) -> argparse.ArgumentParser:
    """The whole command line; ``only``: just that subcommand's (what a run of it needs:
    loading and building all eleven costs ~80 ms, and ``sdfc --help`` still lists them)."""
    parser = _Parser(prog="sdfc", description="Compile and render signed-distance scenes.")
    from sdfc import __version__

    parser.add_argument("--version", action="version", version=f"sdfc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS if only is None else (only,):
        mod = _load(name)
        if mod is None:
            continue
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C before a command ran (start-up, argument parsing)
        print("sdfc: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The ``sdfc`` command (the console script, ``python -m sdfc``): ``main``, then out
    of the process without the interpreter's teardown once the command is done. That
    teardown frees every module and runs the C++ libraries' static destructors
    (OpenImageIO's after a write: ~40 ms of a ~0.25 s cache-hit render, bench/latency.py),
    work with no effect a user can see: every file sdfc writes is closed by then (and
    renamed into place, language/files.atomic_write). The standard streams are flushed
    and the atexit handlers run first; while any other thread still runs (a Dask client,
    ``watch``), or when flushing fails, the process ends the ordinary way."""
    code = main()
    import threading

    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed or broken stream: let the interpreter report it
        sys.exit(code)
    if threading.active_count() > 1:
        sys.exit(code)
    import atexit

    atexit._run_exitfuncs()
    os._exit(code)


def _main(argv) -> int:
    if (sys.argv[1:] if argv is None else list(argv)) == ["--version"]:  # no parser, no scene modules
        from sdfc.language.version import __version__

        print(f"sdfc {__version__}")
        return 0
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(only=words[0] if words and words[0] in COMMANDS else None)
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except SdfcError as err:
        print(str(err), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("sdfc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 1
    except OSError as exc:  # the file system said no (permissions, a full disk, /proc): not a bug
        where = f" '{exc.filename}'" if exc.filename else ""
        print(f"sdfc: error: cannot access{where}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # noqa: BLE001 - the one place that turns bugs into one line
        if os.environ.get("SDFC_DEBUG"):
            raise
        print(f"sdfc: internal error: {type(exc).__name__}: {exc} (set SDFC_DEBUG=1 for a traceback)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    entry()
