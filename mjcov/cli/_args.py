"""Build argparse options from frozen config dataclasses and their field docstrings.

Each field becomes ``--kebab-case-name`` with its attribute docstring as help, so a
config's documentation and its ``--help`` can never drift apart. Nested dataclass
fields (EnvConfig.world, ...) are flattened: ``--grid-size``, not ``--world.grid-size``.
A field's ``metadata={"metavar": "DIR"}`` names its value in ``--help``.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import signal
import textwrap
import types
import typing
from collections.abc import Callable
from typing import Any

EXIT_USAGE = 2
"""Exit status of every expected failure (bad settings or files; argparse's own)."""


def exit_status(sig: signal.Signals) -> int:
    """Exit status of a command stopped by ``sig``, as a shell reports it: 128 + its number."""
    return 128 + sig.value


EXIT_INTERRUPTED = exit_status(signal.SIGINT)
"""Exit status after Ctrl-C (130)."""


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """Attribute docstrings of a dataclass: the string literal right after each field."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def _leaves(cls: type) -> list[tuple[tuple[str, ...], dataclasses.Field, Any]]:
    """(path, field, type) of every non-dataclass field, depth first."""
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out += [((f.name, *p), g, t) for p, g, t in _leaves(hints[f.name])]
        else:
            out.append(((f.name,), f, hints[f.name]))
    return out


def _parser_kwargs(tp: Any, default: Any) -> dict[str, Any]:
    """argparse keyword arguments for one field type."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is bool:
        return {"action": argparse.BooleanOptionalAction}
    if origin is typing.Literal:
        return {"choices": list(args), "type": type(args[0])}
    if origin in (types.UnionType, typing.Union):  # "int | None": "none" means None
        return {"type": _or_none(next(a for a in args if a is not type(None)))}
    if origin is tuple:  # an empty default may be given empty: "--train-grid-sizes"
        return {"type": args[0], "nargs": "*" if default == () else "+"}
    return {"type": tp}


KINDS = {int: "an integer", float: "a number", str: "a string"}
"""How a bad value's message names the type it must have."""


def _or_none(inner: type) -> Callable[[str], Any]:
    """An argparse type for "X | None": "none" is None, else an X; a bad value's message
    says what is accepted (argparse alone names the function: "invalid <lambda> value")."""
    def parse(text: str) -> Any:
        if text.lower() == "none":
            return None
        try:
            return inner(text)
        except ValueError:
            kind = KINDS.get(inner, inner.__name__)
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: expected {kind} or "
                                             "'none'") from None
    return parse


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type for a script's count: an integer in [lo, hi], or a message that
    names the bad value and the range."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid value {text!r}: expected an integer "
                                             f"in [{lo}, {hi}]") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{value} is out of range: accepted [{lo}, {hi}]")
        return value
    return parse


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()  # type: ignore[misc]


def add_config_args(parser: argparse.ArgumentParser, cls: type, title: str,
                    skip: tuple[str, ...] = ()) -> None:
    """Add one option per leaf field of ``cls`` to an argument group named ``title``."""
    group = parser.add_argument_group(title, (cls.__doc__ or "").strip().splitlines()[0])
    for path, f, tp in _leaves(cls):
        if f.name in skip:
            continue
        owner = _owner(cls, path)
        default = _default(f)
        help_text = field_docs(owner).get(f.name, "")
        shown = " ".join(map(str, default)) if isinstance(default, tuple) else default
        kwargs = _parser_kwargs(tp, default) | ({"metavar": f.metadata["metavar"]}
                                                if "metavar" in f.metadata else {})
        group.add_argument("--" + f.name.replace("_", "-"), dest=f.name, default=default,
                           help=f"{help_text} (default: {shown})".replace("%", "%%"),
                           **kwargs)  # argparse %-formats help: a docstring's % is text


def _owner(cls: type, path: tuple[str, ...]) -> type:
    """The dataclass that declares the last field of ``path``."""
    for name in path[:-1]:
        cls = typing.get_type_hints(cls)[name]
    return cls


def build_config(cls: type, args: argparse.Namespace) -> Any:
    """Instantiate ``cls`` (and its nested configs) from parsed options."""
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            kwargs[f.name] = build_config(hints[f.name], args)
        elif hasattr(args, f.name):
            value = getattr(args, f.name)
            kwargs[f.name] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)
