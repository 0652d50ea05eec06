"""The ``hlstudy`` command line, one module per command group:

- :mod:`~hlstudy.cli.main`: the entry point and the one error boundary;
- :mod:`~hlstudy.cli.registry`: every command's name, help and module (imported lazily);
- :mod:`~hlstudy.cli.options`: argparse types and the option groups commands share;
- :mod:`~hlstudy.cli.data`, :mod:`~hlstudy.cli.cohort`, :mod:`~hlstudy.cli.model`,
  :mod:`~hlstudy.cli.trajectory`, :mod:`~hlstudy.cli.experiment`, :mod:`~hlstudy.cli.output`:
  each command's options beside its handler.

Handlers compute through the capabilities of :mod:`hlstudy.products` (the same code the
report's steps call) and only the ``report`` command imports :mod:`hlstudy.report`.
"""

from hlstudy.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
