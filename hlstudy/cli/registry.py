"""The commands of ``hlstudy``, found without importing them.

Every module of ``hlstudy/cli/`` but the machinery (``main``, ``options``, ``registry``)
is a command module: it declares its commands as a literal
``COMMANDS = {"name": "one-line help", ...}`` and adds each one's options beside its
handler in ``PARSERS = {"name": add_function}``.  This module reads the ``COMMANDS``
literals from the source (``ast.literal_eval``), so ``hlstudy --help`` lists every command
without importing one; a command's module is imported only when the command runs.  A new
command is a new module here (or two lines in an existing one), nothing else.
"""

from __future__ import annotations

import argparse
import ast
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Command:
    """A top-level command: the module that defines it and its one-line help."""

    module: str
    help: str


#: The order of the command groups in ``hlstudy --help``; a module not named here comes after
#: them, in alphabetical order.
MODULE_ORDER = ("data", "cohort", "model", "trajectory", "experiment", "output")
MACHINERY = {"__init__", "__main__", "main", "options", "registry"}


def _declared(path: Path) -> dict[str, str]:
    """The ``COMMANDS`` literal of a command module's source ({} when it declares none)."""
    for node in ast.parse(path.read_text(encoding="utf-8"), filename=str(path)).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "COMMANDS" for t in node.targets):
            return dict(ast.literal_eval(node.value))
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", None) == "COMMANDS" and node.value:
            return dict(ast.literal_eval(node.value))
    return {}


HERE = Path(__file__).resolve().parent


def discover(folder: Path = HERE) -> dict[str, Command]:
    """Every command of the command modules in ``folder``, in help order.

    >>> list(discover())[:3]
    ['data', 'tables', 'cohort']
    """
    stems = sorted(p.stem for p in folder.glob("*.py") if p.stem not in MACHINERY)
    ordered = [s for s in MODULE_ORDER if s in stems] + [s for s in stems if s not in MODULE_ORDER]
    package = __name__.rsplit(".", 1)[0]
    found: dict[str, Command] = {}
    for stem in ordered:
        for name, text in _declared(folder / f"{stem}.py").items():
            if name in found:
                raise RuntimeError(f"command {name!r} is declared by {found[name].module} and {package}.{stem}")
            found[name] = Command(f"{package}.{stem}", text)
    return found


COMMANDS: dict[str, Command] = discover()

#: The global options that take a value (the word after them is not a command name).
GLOBAL_OPTIONS_WITH_VALUES = ("--root", "--data-dir")

Handler = Callable[[argparse.Namespace, object], int]


class Commands:
    """Adds subcommands with a help text and an example each (the help of a top-level command
    comes from :data:`COMMANDS`)."""

    def __init__(self, sub: argparse._SubParsersAction) -> None:
        self.sub = sub

    def stub(self, name: str) -> None:
        """A command listed in ``hlstudy --help`` whose options are not loaded."""
        self.sub.add_parser(name, help=COMMANDS[name].help)

    def add(self, name: str, handler: Handler, example: str, help_: str | None = None,
            parent: argparse._SubParsersAction | None = None) -> argparse.ArgumentParser:
        """A command (or, with ``parent``, an action of a group) running ``handler(args, paths)``."""
        text = help_ if help_ is not None else COMMANDS[name].help
        p = (parent or self.sub).add_parser(name, help=text, description=text, epilog=f"Example: {example}",
                                            formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(handler=handler)
        return p

    def group(self, name: str, description: str, example: str) -> argparse._SubParsersAction:
        """A command with actions of its own (``hlstudy data fetch``): returns their subparsers."""
        p = self.sub.add_parser(name, help=COMMANDS[name].help, description=description,
                                epilog=f"Example: {example}")
        return p.add_subparsers(dest=f"{name}_command", required=True, metavar="ACTION")


def register(name: str, commands: Commands) -> None:
    """Import the module of command ``name`` and add the command with all its options.

    >>> import argparse
    >>> parser = argparse.ArgumentParser()
    >>> register("report", Commands(parser.add_subparsers(dest="command")))
    >>> parser.parse_args(["report", "--force"]).force
    True
    """
    module = importlib.import_module(COMMANDS[name].module)
    module.PARSERS[name](commands)
