"""Reading rating exports as labs produce them: one entry point, one module per platform.

:func:`~hlstudy.cohorts.formats.read.read_export` takes a file (``.csv``, ``.tsv``, ``.txt``, ``.json``, ``.xlsx``) or a
folder of per-participant files of one format, detects the format (or takes the one it
is told) and returns an :class:`Export`: tidy ratings and questionnaire answers, what was
excluded and why, and the personal data found (by column name and by content).

======================  ==========================================================
format                  module
======================  ==========================================================
``long``, ``wide``      :mod:`~hlstudy.cohorts.formats.tabular`
``qualtrics``           :mod:`~hlstudy.cohorts.formats.qualtrics`
``jspsych``             :mod:`~hlstudy.cohorts.formats.jspsych`
``psychopy``            :mod:`~hlstudy.cohorts.formats.psychopy`
``gforms``              :mod:`~hlstudy.cohorts.formats.gforms`
======================  ==========================================================

Shared parts: :mod:`~hlstudy.cohorts.formats.common` (the frames every format returns,
:class:`ReadOptions`), :mod:`~hlstudy.cohorts.formats.text` (text files, grids, numbers),
:mod:`~hlstudy.cohorts.formats.naming` (character names and map files).

Detection order: Qualtrics (``StartDate`` + ``EndDate``, or ImportId rows), jsPsych
(``trial_type`` + ``trial_index``, or JSON), PsychoPy (``psychopyVersion``), Google Forms
(first column ``Timestamp``), long (a character and a value column), wide.
"""

from hlstudy.cohorts.formats.common import ANSWER_COLUMNS, RATER_ALIASES, RATING_COLUMNS, ReadOptions
from hlstudy.cohorts.formats.naming import NameMap, read_map
from hlstudy.cohorts.formats.read import FORMATS, Export, detect_format, read_export, source_files
from hlstudy.cohorts.formats.text import column_key, parse_number

__all__ = ["ANSWER_COLUMNS", "FORMATS", "RATER_ALIASES", "RATING_COLUMNS", "Export", "NameMap", "ReadOptions",
           "column_key", "detect_format", "parse_number", "read_export", "read_map", "source_files"]
