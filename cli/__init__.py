"""The command line: argument parsing, exit codes and one-line messages; each command a thin shell over
the layers below (`hybridlab.cli.main` parses, dispatches and turns library errors into exit codes)."""

from hybridlab.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
