"""One module per step of ``hlstudy report`` (their order: :mod:`hlstudy.report.plan`).

Each computes and writes its files through :mod:`hlstudy.products` (the same code as the
matching command) and renders its section of the report (``STEP``, a
:class:`~hlstudy.report.context.Step`).
"""
