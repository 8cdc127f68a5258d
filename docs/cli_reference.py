"""Writes ``cli_reference.md``: every command's ``--help``, from the app itself (called by ``conf.py``)."""

from __future__ import annotations

from pathlib import Path


def write(path: Path) -> None:
    import click
    import typer

    from hopfcochlea.cli.main import app

    group = typer.main.get_command(app)
    ctx = click.Context(group, info_name="hopfcochlea", terminal_width=100, max_content_width=100)
    parts = ["# Command reference", "", "Every command's `--help`, generated from the command line itself when the",
             "site is built. The conventions (ranges, exit codes) are in [the command line](cli.md).", "",
             "```text", group.get_help(ctx), "```", ""]
    for name in group.list_commands(ctx):
        cmd = group.get_command(ctx, name)
        sub = click.Context(cmd, info_name=f"hopfcochlea {name}", parent=None, terminal_width=100,
                            max_content_width=100)
        parts += [f"## hopfcochlea {name}", "", "```text", cmd.get_help(sub), "```", ""]
    text = "\n".join(parts)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
