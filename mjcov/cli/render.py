"""mjcov-render: film a policy's coverage path as an MP4 (and a PNG figure).

Argument parsing only: the options come from mjcov.video.RenderConfig's field
docstrings, the work from mjcov.video.run. Every expected failure (a bad value, a bad
checkpoint, an unwritable output, no OpenGL) is one line on stderr and exit code 2,
with no output file left behind.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import NoReturn

from mjcov.cli._args import EXIT_INTERRUPTED, EXIT_USAGE, add_config_args, build_config
from mjcov.render import RenderError
from mjcov.video import RenderConfig

PROG = "mjcov-render"


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: ``mjcov-render: error: ...``."""

    def error(self, message: str) -> NoReturn:
        _fail(f"{message} (see --help)")


def _fail(message: str) -> NoReturn:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    raise SystemExit(EXIT_USAGE)


def _as_option(message: str) -> str:
    """'max_steps=0 is ...' -> '--max-steps=0 is ...' for RenderConfig's own fields."""
    name, sep, rest = message.partition("=")
    if sep and name in {f.name for f in dataclasses.fields(RenderConfig)}:
        return f"--{name.replace('_', '-')}={rest}"
    return message


def build_parser() -> argparse.ArgumentParser:
    """The command's parser, one option per RenderConfig field."""
    parser = _Parser(prog=PROG, description=(
        "Roll a policy out in generated MjCoverage-v0 worlds and write an MP4 of its "
        "coverage path, rendered offscreen (MUJOCO_GL=egl unless set)."))
    add_config_args(parser, RenderConfig, "render")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Parse, render, print a summary; 0 on success, 2 with one error line otherwise."""
    args = build_parser().parse_args(argv)
    try:
        cfg = build_config(RenderConfig, args)
    except ValueError as exc:
        _fail(_as_option(str(exc)))
    try:
        from mjcov.render import require_gl

        require_gl()
        from mjcov.video import run

        summary = run(cfg, progress=True)
    except (ValueError, OSError, RenderError) as exc:
        _fail(str(exc) or type(exc).__name__)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
