"""One module per capability, shared by the command line and the report: each computes
through the public analyses and turns the result into tables, JSON and files (written
through :class:`hlstudy.outputs.OutputFolder`).  ``hlstudy CMD`` and the report's step of
the same name are both thin callers of it.

- :mod:`~hlstudy.products.dataset_tables` (``tables``), :mod:`~hlstudy.products.ratings`
  (``ratings describe``), :mod:`~hlstudy.products.model` (``model``),
  :mod:`~hlstudy.products.features` (``features``), :mod:`~hlstudy.products.link` (``link``),
  :mod:`~hlstudy.products.learner` (``learn``), :mod:`~hlstudy.products.power` (``power``),
  :mod:`~hlstudy.products.figures` (``figure``);
- :mod:`~hlstudy.products.paper`: every printed number of the paper beside the reproduced one.
"""
