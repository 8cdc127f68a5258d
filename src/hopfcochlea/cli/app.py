"""The command line's application: the typer app, exit codes, and what every command shares (strict JSON, the
one-line errors, tables that never cut a number, the writable-folder check).

Every failure the user can cause ends with one line on stderr and a non-zero exit code: 2 for input the
package refuses (its :class:`InputError`, and usage errors), 3 for a solve that did not converge (whatever was
computed is still printed or written), 1 for anything else (a bug; ``HOPFCOCHLEA_DEBUG=1`` shows the traceback).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Annotated

import typer

from .._version import __version__
from ..errors import InputError, NotConvergedError

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False, rich_markup_mode=None,
                  help="Feed-forward Hopf cochlea (Ouchi & Nakao): steady states, theory, the paper's figures, "
                  "sounds, the physiologist's protocols, sweeps.")

EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3


class CliError(Exception):
    """A one-line error with an exit code."""

    def __init__(self, message: str, code: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.code = code


def _version(value: bool) -> None:
    if value:
        typer.echo(f"hopfcochlea {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                                help="print the version and exit")] = False) -> None:
    """Feed-forward Hopf cochlea (Ouchi & Nakao): steady states, theory, the paper's figures."""


def json_text(record: dict) -> str:
    """Strict JSON: NaN and infinities (failed points, a -inf level) become null."""
    def clean(v):
        if isinstance(v, float):
            return v if v == v and abs(v) != float("inf") else None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(record), allow_nan=False)


def fmt(x: float, spec: str) -> str:
    return "nan" if x != x else format(x, spec)


def check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"--out: cannot write to folder {str(out)!r}: {exc.strerror or exc}") from None


def one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def run(argv: list[str] | None = None) -> None:
    """Run the app (every command registered: :func:`hopfcochlea.cli.main`); every expected failure becomes one
    stderr line and an exit code."""
    code = 0
    # a warning is one line too (no source line of the package under it)
    warnings.formatwarning = lambda message, category, *args, **kwargs: f"hopfcochlea: warning: {message}\n"
    try:
        app(args=argv, prog_name="hopfcochlea", standalone_mode=False)
    except typer.Exit as exc:
        code = exc.exit_code
    except (typer.Abort, KeyboardInterrupt):
        print("hopfcochlea: aborted", file=sys.stderr)
        code = 130
    except CliError as exc:
        print(f"hopfcochlea: error: {one_line(exc)}", file=sys.stderr)
        code = exc.code
    except NotConvergedError as exc:
        print(f"hopfcochlea: error: {one_line(exc)}", file=sys.stderr)
        code = EXIT_NOT_CONVERGED
    except InputError as exc:
        print(f"hopfcochlea: error: {one_line(exc)}", file=sys.stderr)
        code = EXIT_USAGE
    except Exception as exc:
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            # click's usage errors: unknown option, bad type, bad choice, missing command (typer vendors click,
            # so match by interface, not by class)
            lines = str(exc.format_message()).strip().splitlines() or [type(exc).__name__]
            print(f"hopfcochlea: error: {lines[0]}", file=sys.stderr)
            sys.exit(EXIT_USAGE)
        if os.environ.get("HOPFCOCHLEA_DEBUG"):
            raise
        print(f"hopfcochlea: internal error: {type(exc).__name__}: {one_line(exc)} "
              "(set HOPFCOCHLEA_DEBUG=1 for the traceback; please report it)", file=sys.stderr)
        code = EXIT_INTERNAL
    sys.exit(code)


def show(table) -> None:
    """Print a rich ``table`` without cutting a number: each column is at least as wide as the longest word of
    its header and cells (a number is one word; text wraps between words), and a table that still does not fit
    the terminal (80 columns when the output is piped) is printed wider than it rather than cut."""
    from rich.console import Console

    for col in table.columns:
        # the longest word of the header and of every cell: a number is one word, so it is never cut; text wraps
        words = [len(w) for text in [str(col.header), *map(str, col.cells)] for w in text.split()]
        col.min_width = max(words, default=0)
        col.overflow = "fold"
    console = Console()
    # widened until rich's layout gives every column its longest word (its own collapse can squeeze columns
    # below their min_width when the total is tight)
    width = console.width
    while width < 2000 and not _fits(table, console, width):
        width += 1
    if width > console.width:
        console = Console(width=width)
    console.print(table)


def _fits(table, console, width: int) -> bool:
    """Whether rich lays ``table`` out within ``width`` with every column at least its ``min_width`` (the
    column widths as its own rendering computes them: with the padding, within the width less the rules)."""
    extra = table._extra_width
    widths = table._calculate_column_widths(console, console.options.update(width=width - extra))
    pad = table.padding[1] + table.padding[3]
    return (sum(widths) + extra <= width
            and all(w - pad >= c.min_width for w, c in zip(widths, table.columns, strict=True)))
