"""Files as cells of text: encodings, delimiters, spreadsheets, and strict numbers.

Nothing here interprets a layout; it only turns a file into rows of strings exactly as a
spreadsheet would show them, so that every platform reader starts from the same place.

* Text files (``.csv``, ``.tsv``, ``.txt``): UTF-8 (with or without a byte order mark),
  UTF-16 with a byte order mark (Qualtrics' TSV export), else Windows-1252 (said); delimiter
  ``,`` ``;`` or tab sniffed from the first line; with ``;`` or tab, decimal commas are read
  as numbers.  A file that cannot be read is named with how it was read.
* Excel ``.xlsx`` (first sheet or a named one), through pandas + openpyxl.
"""

from __future__ import annotations

import datetime
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hlstudy.errors import InputFileError


def stripped_text(values: pd.Series) -> pd.Series:
    """``values.astype(str).str.strip()``, stripped once per distinct value: the cells of an
    export repeat (ids, character names, the same ratings on many rows), and pandas strips
    cell by cell in Python.

    >>> stripped_text(pd.Series([" R1", "R2 ", " R1"])).tolist()
    ['R1', 'R2', 'R1']
    """
    text = values.astype(str)
    codes, uniques = pd.factorize(text)
    if (codes < 0).any():  # a missing cell: the plain way keeps it missing
        return text.str.strip()
    return pd.Series(pd.Series(uniques, dtype=text.dtype).str.strip().to_numpy()[codes], index=text.index,
                     dtype=text.dtype, name=text.name)

TEXT_SUFFIXES = (".csv", ".tsv", ".txt")
SHEET_SUFFIXES = (".xlsx",)
JSON_SUFFIXES = (".json",)
SUPPORTED_SUFFIXES = TEXT_SUFFIXES + SHEET_SUFFIXES + JSON_SUFFIXES
MISSING_WORDS = frozenset({"", "nan", "na", "n/a", "null", "none"})
_NUMBER = re.compile(r"^[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?$")


def column_key(column: str) -> str:
    """A column name folded for matching: lower case, spaces and dashes as underscores.

    >>> column_key(" Participant ID")
    'participant_id'
    """
    return re.sub(r"[\s\-]+", "_", str(column).strip().lower())


def sniff_delimiter(header: str) -> str:
    """The delimiter of a header line: tab, ``;`` or ``,`` (whichever splits it most).

    >>> sniff_delimiter("rater;character;value")
    ';'
    """
    counts = {d: header.count(d) for d in ("\t", ";", ",")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] else ","


def parse_number(text: str, decimal_comma: bool) -> float:
    """A cell as a finite float; empty or ``NA`` -> NaN; ``"0,75"`` with ``decimal_comma``.

    Anything else (words, ``inf``, a number too large for a float such as ``1e400``) is
    a ``ValueError``: a value is never silently turned into a missing one.

    >>> parse_number("0,75", decimal_comma=True)
    0.75
    >>> parse_number("1e400", decimal_comma=False)
    Traceback (most recent call last):
    ValueError: 1e400 is too large for a number
    """
    text = str(text).strip()
    if text.lower() in MISSING_WORDS:
        return float("nan")
    if not _NUMBER.match(text):
        raise ValueError(text)
    if "," in text:
        if not decimal_comma:
            raise ValueError(text)
        text = text.replace(",", ".")
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text} is too large for a number")
    return value


def _plain_numbers(values: pd.Series) -> np.ndarray | None:
    """The floats when every cell is a plain finite number in ASCII (the common case: one C pass
    instead of the string checks, ten times faster on 100,000 cells); None otherwise, and
    :func:`parse_numbers` decides cell by cell.  What Python's float() accepts beyond
    ``_NUMBER`` (underscores, other scripts' digits, inf, nan) is excluded here, and surrounding
    whitespace gives the value the stripped text does, so the two paths give the same floats.

    >>> _plain_numbers(pd.Series(["1.5", " 2", "3e2"])).tolist(), _plain_numbers(pd.Series(["1_0"]))
    ([1.5, 2.0, 300.0], None)
    """
    cells = values.to_numpy(dtype=object)
    try:
        joined = "".join(cells)
    except TypeError:  # a cell that is not text (a number from a spreadsheet)
        return None
    if "_" in joined or not joined.isascii():
        return None
    try:
        out = cells.astype(float)
    except ValueError:  # a missing word, a comma, something else: the detailed path says which
        return None
    return out if np.isfinite(out).all() else None


def parse_numbers(values: pd.Series, decimal_comma: bool) -> tuple[np.ndarray, int | None]:
    """Vectorised :func:`parse_number`: the floats and the position of the first bad cell.

    >>> parse_numbers(pd.Series(["1", "", "x"]), False)[1]
    2
    """
    plain = _plain_numbers(values) if len(values) else None
    if plain is not None:
        return plain, None
    text = stripped_text(values)
    missing = text.str.lower().isin(MISSING_WORDS)
    shaped = text.str.fullmatch(_NUMBER.pattern)
    if not decimal_comma:
        shaped &= ~text.str.contains(",", regex=False)
    bad = ~missing & ~shaped
    out = np.full(len(text), np.nan)
    good = (~missing & shaped).to_numpy()
    if good.any():
        with np.errstate(over="ignore"):
            out[good] = text[good].str.replace(",", ".", regex=False).astype(float).to_numpy()
    overflow = good & ~np.isfinite(out)
    bad_positions = np.flatnonzero(bad.to_numpy() | overflow)
    return out, (int(bad_positions[0]) if bad_positions.size else None)


def numbers_or_error(path: Path, values: pd.Series, column: str, decimal_comma: bool,
                     rows: np.ndarray | None = None, lines: np.ndarray | None = None) -> np.ndarray:
    """:func:`parse_numbers`, raising an error that names file, row and column."""
    out, first_bad = parse_numbers(values, decimal_comma)
    if first_bad is not None:
        text = str(values.iloc[first_bad]).strip()
        reason = (f"{text} is too large for a number" if _NUMBER.match(text.replace(",", "."))
                  else f"not a number: {text!r}")
        row = int(rows[first_bad]) if rows is not None else first_bad + 1
        line = int(lines[first_bad]) if lines is not None else None
        raise InputFileError(path, reason, row=row, column=column, line=line)
    return out


def is_numeric_column(values: pd.Series, decimal_comma: bool) -> bool:
    """True if every non-empty cell is a number (and at least one cell is not empty)."""
    text = stripped_text(values)
    present = ~text.str.lower().isin(MISSING_WORDS)
    if not present.any():
        return False
    return parse_numbers(text[present], decimal_comma)[1] is None


@dataclass(frozen=True)
class ReadLimits:
    """How much of an input hlstudy reads before it stops with an error naming the file and
    the limit (``cohort add --max-mb``, ``--max-cells``, ``--max-columns`` raise them): bytes of a
    file (of an ``.xlsx``, unpacked), cells of a sheet, nesting depth of JSON, digits of one
    number, columns of a header.

    >>> ReadLimits().max_bytes // 2**20, ReadLimits().max_cells
    (256, 5000000)
    """

    max_bytes: int = 256 * 2**20
    max_cells: int = 5_000_000
    max_json_depth: int = 64
    max_number_digits: int = 100
    max_columns: int = 10_000

    def check_columns(self, path: Path, count: int) -> None:
        """Refuse a header of more than :attr:`max_columns` columns (before it is parsed)."""
        if count > self.max_columns:
            raise InputFileError(path, f"the header has {count:,} columns, over the limit of {self.max_columns:,} "
                                       "(raise it with --max-columns)")

    def check_size(self, path: Path, size: int, what: str = "the file") -> None:
        """Refuse ``size`` bytes over :attr:`max_bytes`."""
        if size > self.max_bytes:
            raise InputFileError(path, f"{what} is {size / 2**20:.1f} MB, over the limit of "
                                       f"{self.max_bytes / 2**20:.0f} MB (raise it with --max-mb)")


ENCODING_NAMES = {"utf-8": "UTF-8", "utf-8-sig": "UTF-8", "utf-16": "UTF-16", "utf-32": "UTF-32",
                  "cp1252": "Windows-1252 (not UTF-8)"}


def read_text(path: Path, limits: ReadLimits = ReadLimits()) -> str:
    """A text file's contents (see :func:`read_text_detected`)."""
    return read_text_detected(path, limits)[0]


def special_kind(mode: int) -> str:
    """What a path that is neither a file nor a folder is, from its ``st_mode``.

    >>> import os; special_kind(os.stat("/dev/null").st_mode)
    'a device'
    """
    import stat

    return "a pipe" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device"


def read_bytes_bounded(path: Path, limits: ReadLimits = ReadLimits()) -> bytes:
    """The bytes of a regular file, at most ``limits.max_bytes`` of them: a device (``/dev/zero``),
    a pipe (which would wait for a writer) or a socket is refused before it is opened.

    >>> read_bytes_bounded(Path("/dev/zero"))
    Traceback (most recent call last):
    ...
    hlstudy.errors.InputFileError: /dev/zero: is a device, not a file of data; give the path of a file
    """
    import os
    import stat

    try:
        info = os.stat(path)
    except OSError as exc:
        raise InputFileError(path, f"cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(path, "is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(path, f"is {special_kind(info.st_mode)}, not a file of data; give the path of a file")
    limits.check_size(path, info.st_size)
    try:
        with open(path, "rb") as handle:
            data = handle.read(limits.max_bytes + 1)  # a file that grows while it is read stops at the limit too
    except OSError as exc:
        raise InputFileError(path, f"cannot read: {exc.strerror or exc}") from None
    limits.check_size(path, len(data))
    return data


def read_text_detected(path: Path, limits: ReadLimits = ReadLimits()) -> tuple[str, str, str]:
    """A text file's contents, its encoding and a note on how it was decoded: UTF-8 (BOM
    optional), UTF-16/32 with a BOM, or, when the bytes are not UTF-8, Windows-1252 (what Excel
    on Windows saves as "CSV" in Western Europe), at most ``limits.max_bytes`` long.  The note
    (empty for UTF-8) names the first byte that is not UTF-8 and its line (never the file's
    name, which may be a person's); a file that holds
    UTF-8 text *and* such bytes mixes encodings and is refused (decoding it as Windows-1252
    would garble every UTF-8 letter in it).

    Line endings are normalised to ``\\n``.

    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "x.csv"
    >>> _ = p.write_bytes("rater;Qualität\\n".encode("cp1252"))
    >>> read_text_detected(p)
    ('rater;Qualität\\n', 'cp1252', 'byte 0xE4 on line 1 is not UTF-8')
    """
    data = read_bytes_bounded(path, limits)
    boms = ((b"\xef\xbb\xbf", "utf-8-sig"), (b"\xff\xfe\x00\x00", "utf-32"), (b"\x00\x00\xfe\xff", "utf-32"),
            (b"\xff\xfe", "utf-16"), (b"\xfe\xff", "utf-16"))
    encoding = next((name for bom, name in boms if data.startswith(bom)), "utf-8")
    if b"\x00" in data[:4096] and encoding == "utf-8":
        raise InputFileError(path, "looks like a binary file, not text; export the ratings as CSV (UTF-8)")
    note = ""
    try:
        text = data.decode(encoding)
    except UnicodeDecodeError as exc:
        if encoding != "utf-8":
            raise InputFileError(path, f"not {ENCODING_NAMES[encoding]} text although it starts with that byte order "
                                       f"mark ({exc.reason} at byte {exc.start})") from None
        line = data.count(b"\n", 0, exc.start) + 1
        where = f"byte 0x{data[exc.start]:02X} on line {line}"
        if re.search("[^\x00-\x7f\ufffd]", data.decode("utf-8", errors="replace")):
            raise InputFileError(path, f"mixes encodings: it holds UTF-8 text, but {where} is not UTF-8 (a file "
                                       "pasted together from two programs?); save it again as UTF-8") from None
        try:
            text, encoding = data.decode("cp1252"), "cp1252"
        except UnicodeDecodeError:
            raise InputFileError(path, f"neither UTF-8 nor Windows-1252 text ({exc.reason} at byte {exc.start}); "
                                       "export the file as UTF-8 CSV") from None
        note = f"{where} is not UTF-8"
    return text.replace("\r\n", "\n").replace("\r", "\n"), encoding, note


@dataclass(frozen=True)
class Grid:
    """A file as rows of text cells, as a spreadsheet shows them.

    ``cells``: a frame of ``str`` with positional columns 0..n-1 and one row per line of
    the file (header lines included); ``lines``: the 1-based file line (or sheet row) of
    each row.  ``decimal_comma``: whether ``0,5`` is a number here.
    """

    path: Path
    cells: pd.DataFrame
    lines: np.ndarray
    delimiter: str | None
    decimal_comma: bool
    kind: str  # "text" or "xlsx"
    encoding: str = "utf-8"
    encoding_note: str = ""  # how a file that is not UTF-8 was decoded (see read_text_detected)


def read_grid(path: Path, sheet: str | None = None, limits: ReadLimits = ReadLimits()) -> Grid:
    """Read a ``.csv``/``.tsv``/``.txt`` or ``.xlsx`` file into a :class:`Grid`."""
    suffix = path.suffix.lower()
    if suffix in SHEET_SUFFIXES:
        return _read_xlsx(path, sheet, limits)
    if suffix == ".xls":
        raise InputFileError(path, "old Excel .xls files are not read; save it as .xlsx or CSV")
    if suffix in (".ods", ".numbers"):
        raise InputFileError(path, f"{suffix} spreadsheets are not read; save it as .xlsx or CSV")
    if sheet is not None:
        raise InputFileError(path, "--sheet applies to .xlsx files only")
    text, encoding, note = read_text_detected(path, limits)
    if not text.strip():
        raise InputFileError(path, "the file is empty")
    lines = text.split("\n")
    first = next(line for line in lines if line.strip())
    delimiter = "\t" if suffix == ".tsv" else sniff_delimiter(first)
    limits.check_columns(path, first.count(delimiter) + 1)
    try:
        cells = pd.read_csv(io.StringIO(text), sep=delimiter, header=None, dtype=str, keep_default_na=False,
                            skip_blank_lines=False, quotechar='"')
    except (pd.errors.ParserError, csv_errors()) as exc:
        raise InputFileError(path, f"not a readable file ({reading_as(encoding, delimiter)}): {exc}") from None
    # pandas keeps blank lines as rows of empty cells; drop them but remember the line numbers.
    # With quoted newlines a row can span lines: count the newlines inside each row's cells.
    if '"' in text:
        spans = cells.apply(lambda col: col.str.count("\n")).sum(axis=1).to_numpy() + 1
    else:  # without a quote no cell holds a newline: one line per row
        spans = np.ones(len(cells), dtype=int)
    line_numbers = np.cumsum(np.concatenate([[1], spans[:-1]]))
    blank = (cells == "").all(axis=1).to_numpy()
    cells = cells[~blank].reset_index(drop=True)
    return Grid(path, cells, line_numbers[~blank], delimiter, delimiter != ",", "text", encoding, note)


def reading_as(encoding: str, delimiter: str) -> str:
    """How a text file was read, for messages.

    >>> reading_as("utf-8", ",")
    'read as UTF-8, comma-separated (sniffed from the header line), decimal point'
    """
    decimal = "decimal comma or point" if delimiter != "," else "decimal point"
    return (f"read as {ENCODING_NAMES.get(encoding, encoding)}, {_delimiter_name(delimiter)}-separated (sniffed "
            f"from the header line), {decimal}")


def csv_errors() -> type[Exception]:
    import csv

    return csv.Error


def _delimiter_name(delimiter: str) -> str:
    return {"\t": "tab", ";": "semicolon", ",": "comma"}.get(delimiter, repr(delimiter))


def _read_xlsx(path: Path, sheet: str | None, limits: ReadLimits = ReadLimits()) -> Grid:
    import zipfile

    try:
        import openpyxl
    except ImportError:  # pragma: no cover - a dependency of hlstudy
        raise InputFileError(path, "reading .xlsx needs openpyxl (pip install openpyxl)") from None
    try:
        limits.check_size(path, path.stat().st_size)
        with zipfile.ZipFile(path) as archive:  # a small file can unpack to gigabytes
            limits.check_size(path, sum(member.file_size for member in archive.infolist()), "unpacked, the workbook")
        book = openpyxl.load_workbook(path, read_only=True, data_only=True, keep_links=False)
    except InputFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - zipfile and openpyxl raise many kinds for a broken file
        raise InputFileError(path, f"not a readable .xlsx file: {exc}") from None
    try:
        if sheet is not None and sheet not in book.sheetnames:
            raise InputFileError(path, f"no sheet {sheet!r}; sheets: {book.sheetnames}")
        name = sheet if sheet is not None else book.sheetnames[0]
        worksheet = book[name]
        # The declared used range can reach XFD1048576 (Excel grows it when whole rows are
        # formatted): read the cells that are there, row by row, counting them.
        worksheet.reset_dimensions()
        # Sparse: only the rows that hold a value are kept, with their sheet row numbers (a lone
        # cell at XFD1048576 would otherwise make a grid of a million rows by 16,384 columns).
        rows, lines, count = [], [], 0
        for number, row in enumerate(worksheet.iter_rows(values_only=True), start=1):
            row = list(row)
            while row and (row[-1] is None or row[-1] == ""):
                row.pop()
            if not row:
                continue
            if len(row) > limits.max_columns:
                from openpyxl.utils import get_column_letter

                raise InputFileError(path, f"sheet {name!r} is {len(row):,} columns wide (row {number} has a value in "
                                           f"column {get_column_letter(len(row))}), over the limit of "
                                           f"{limits.max_columns:,} columns (raise it with --max-columns)")
            count += len(row)
            if count > limits.max_cells:
                raise InputFileError(path, f"sheet {name!r} has more than {limits.max_cells:,} cells, the limit "
                                           "(raise it with --max-cells)")
            rows.append(row)
            lines.append(number)
    finally:
        book.close()
    width = max((len(r) for r in rows), default=0)
    # as text cell by cell in plain lists: pandas' map goes column by column (16,384 of them)
    cells = pd.DataFrame([[_excel_cell_text(v) for v in r] + [""] * (width - len(r)) for r in rows], dtype=object)
    cells.columns = range(cells.shape[1])
    lines = np.asarray(lines, dtype=int)
    blank = (cells == "").all(axis=1).to_numpy()
    if cells.empty or blank.all():
        raise InputFileError(path, f"sheet {name!r} is empty")
    return Grid(path, cells[~blank].reset_index(drop=True), lines[~blank], None, False, "xlsx")


def _excel_cell_text(value: object) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "True" if value else "False"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    if isinstance(value, datetime.datetime | datetime.date):
        return value.isoformat(sep=" ") if isinstance(value, datetime.datetime) else value.isoformat()
    return str(value).strip() if isinstance(value, str) else str(value)
