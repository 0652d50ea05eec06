"""Record what every output of `hlstudy report` holds (tests/golden/report_outputs.json).

Run from the repository root when an output is meant to change, and commit the record
with the change that explains it:  .venv/bin/python tests/golden/record_report_outputs.py

The record holds values, not bytes, so that a machine that resolves other versions of
numpy, pandas, matplotlib or freetype within ``pyproject.toml``'s bounds still passes and a
failure names the number that moved.  Each value is compared by its kind:

* **counts** (JSON integers, CSV columns of whole numbers), **text** and **seeded Monte-Carlo
  values** (:data:`MONTE_CARLO`: the power analysis's shares and their intervals, the bootstrap
  intervals, the power law's noise baseline) exactly;
* **fitted numbers** (every other number) within :data:`RTOL` relative (:data:`CSV_RTOL` in a
  CSV, whose text has 10 significant digits) or :data:`ATOL`: every fit ends at the point where
  its exact gradient vanishes (issue 37), so its numbers do not depend on the optimiser's path,
  the BLAS or the dependency versions to ~1e-12; measured between the newest releases and
  ``--resolution lowest-direct``: <= 4e-14 relative, CSV text aside.

* CSV: the columns and every value; tables of more than :data:`FULL_ROWS` rows (the human
  features, the learned trajectories) by column: the text columns' SHA-256, the numeric
  columns' count, missing count, sum, sum of absolute values, min and max;
* JSON: the whole document (the ownership manifest: the file names it lists, not their hashes);
* Markdown and LaTeX tables, ``report.md`` and ``report.html``: the text exactly, the
  "Software" section and the model tables' software note (the installed versions) cut out;
* figures: PNG pixel size and its Description (the SIMULATED mark), PDF page count, page
  size, Subject (the mark) and Keywords (the axis labels and titles).

``--bytes`` records the SHA-256 of every file as well (``report_bytes.json``), an opt-in
marker for refactorings on one machine: ``HLSTUDY_GOLDEN_BYTES=1 make test`` then compares
bytes too.  The report runs on a scratch project that holds only what the repository ships
(the simulated cohort, the codebook) and the verified dataset, as tests/test_report.py's
first run does.
"""

from __future__ import annotations

import codecs
import hashlib
import json
import math
import re
import struct
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RECORD = Path(__file__).resolve().parent / "report_outputs.json"
BYTES_RECORD = Path(__file__).resolve().parent / "report_bytes.json"
LEFT_OUT = (".report-cache.json",)  # a fingerprint of the source code
MANIFEST = ".hlstudy-outputs.json"
FULL_ROWS = 100
RTOL, CSV_RTOL, ATOL = 1e-9, 1.5e-9, 1e-12
#: Seeded Monte-Carlo values, compared exactly: per file, the column or key names that hold them
#: (a key anywhere on a value's path counts).
MONTE_CARLO = {
    "power.json": {"power", "mc_se", "ci95_low", "ci95_high"},
    "power_case.csv": {"power", "mc_se", "ci95_low", "ci95_high"},
    "power_feature.csv": {"power", "mc_se", "ci95_low", "ci95_high"},
    "link.json": {"spearman_ci95"},
    "link_features.csv": {"spearman_ci95_low", "spearman_ci95_high"},
    "powerlaw_baseline.json": {"noise"},
}

#: The part of each report document that records the machine's software, not the results.
SOFTWARE_SECTION = {
    "report.md": re.compile(r"^## Software$.*?(?=^## )", re.M | re.S),
    "report.html": re.compile(r"<h2>Software</h2>.*?(?=<h2>)", re.S),
}


def _software() -> str:
    from hlstudy.products.model import software_versions

    return software_versions()


def _text(folder: Path, name: str) -> str:
    # The model tables' methods note names the installed versions: the same placeholder everywhere.
    text = (folder / name).read_text(encoding="utf-8").replace(_software(), "<software versions>")
    if name in SOFTWARE_SECTION:
        text, n = SOFTWARE_SECTION[name].subn("", text)
        if n != 1:
            raise AssertionError(f"{name}: expected one Software section, found {n}")
    return text


def _number(value: object) -> float | None:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)


def _csv(path: Path) -> dict:
    import numpy as np
    import pandas as pd

    frame = pd.read_csv(path, keep_default_na=False, na_values=[""], dtype=str)
    columns: dict[str, dict] = {}
    for column in frame.columns:
        text = frame[column]
        numbers = pd.to_numeric(text, errors="coerce")
        numeric = bool(numbers.notna().sum() == text.notna().sum())
        whole = numeric and bool(text.dropna().str.fullmatch(r"-?\d+").all())   # counts: compared exactly
        if len(frame) <= FULL_ROWS:
            values = ([None if pd.isna(v) else int(v) for v in text] if whole else
                      [_number(v) for v in numbers] if numeric else [None if pd.isna(v) else str(v) for v in text])
            columns[column] = {"numeric": numeric, "values": values}
        elif numeric:
            finite = numbers.to_numpy(dtype=float)
            finite = finite[np.isfinite(finite)]
            columns[column] = {"numeric": True, "count": int(numbers.notna().sum()),
                               "missing": int(numbers.isna().sum()), "sum": float(finite.sum()),
                               "abs_sum": float(np.abs(finite).sum()),
                               "min": _number(finite.min()) if finite.size else None,
                               "max": _number(finite.max()) if finite.size else None}
        else:
            joined = "\x1f".join("" if pd.isna(v) else str(v) for v in text)
            columns[column] = {"numeric": False, "sha256": hashlib.sha256(joined.encode()).hexdigest()}
    return {"kind": "csv", "rows": len(frame), "columns": list(frame.columns), "data": columns}


def _pdf_string(raw: bytes) -> str:
    if raw.startswith(b"<"):
        data = bytes.fromhex(raw[1:-1].decode())
        return data.decode("utf-16") if data[:2] in (codecs.BOM_UTF16_BE, codecs.BOM_UTF16_LE) else data.decode()
    body = raw[1:-1]
    return re.sub(rb"\\(.)", rb"\1", body).decode("latin-1")


def _pdf(path: Path) -> dict:
    data = path.read_bytes()

    def info(key: bytes) -> str | None:
        match = re.search(rb"/" + key + rb" (\((?:\\.|[^\\)])*\)|<[0-9A-Fa-f]*>)", data)
        return _pdf_string(match.group(1)) if match else None

    boxes = re.findall(rb"/MediaBox \[ ?([\d. ]+?) ?\]", data)
    return {"kind": "pdf", "pages": len(re.findall(rb"/Type /Page[^s]", data)),
            "page_size": [round(float(v), 2) for v in boxes[0].split()[2:]] if boxes else None,
            "subject": info(b"Subject"), "keywords": info(b"Keywords")}


def _png(path: Path) -> dict:
    data = path.read_bytes()
    width, height = struct.unpack(">II", data[16:24])
    texts, at = {}, 8
    while at < len(data):
        length, kind = struct.unpack(">I4s", data[at:at + 8])
        if kind == b"tEXt":
            key, _, value = data[at + 8:at + 8 + length].partition(b"\0")
            texts[key.decode("latin-1")] = value.decode("latin-1")
        at += 12 + length
    return {"kind": "png", "size": [width, height], "description": texts.get("Description")}


def describe_output(folder: Path, name: str) -> dict:
    """What the record keeps of one output file (see the module docstring)."""
    path = folder / name
    if name == MANIFEST:
        return {"kind": "manifest", "files": sorted(json.loads(path.read_text())["files"])}
    if name.endswith(".csv"):
        return _csv(path)
    if name.endswith(".json"):
        return {"kind": "json", "value": json.loads(path.read_text())}
    if name.endswith(".pdf"):
        return _pdf(path)
    if name.endswith(".png"):
        return _png(path)
    return {"kind": "text", "text": _text(folder, name)}


def outputs(folder: Path) -> list[str]:
    """The relative names of every output file of a report folder (but the code fingerprint)."""
    return [p.relative_to(folder).as_posix() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name not in LEFT_OUT]


def record(folder: Path) -> dict[str, dict]:
    """``{name: description}`` of every output of a report folder."""
    return {name: describe_output(folder, name) for name in outputs(folder)}


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) < 120 else text[:117] + "..."


def _close(a: object, b: object, where: str, found: list[str], exact: bool = False, rtol: float = RTOL) -> None:
    """Compare by kind: ``exact`` for Monte-Carlo values (set on the way down), integers and text
    always; other numbers within ``rtol`` / :data:`ATOL`."""
    if isinstance(a, dict) and isinstance(b, dict):
        if sorted(a) != sorted(b):
            found.append(f"{where}: keys {sorted(set(a) ^ set(b))}")
            return
        for key in a:
            _close(a[key], b[key], f"{where}.{key}", found, exact or key in _monte_carlo(where), rtol)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            found.append(f"{where}: {len(a)} items recorded, {len(b)} now")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{i}]", found, exact, rtol)
    elif isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        if a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)):
            return
        # a count is whole on both sides; a fitted value that prints whole (df = 50) may not be elsewhere
        if exact or (isinstance(a, int) and isinstance(b, int)) or not abs(a - b) <= ATOL + rtol * abs(a):
            found.append(f"{where}: recorded {a!r}, now {b!r}" + (" (compared exactly)" if exact else ""))
    elif a != b:
        found.append(f"{where}: recorded {_shown(a)}, now {_shown(b)}")


def _monte_carlo(where: str) -> set[str]:
    """The Monte-Carlo names of the file a path is in."""
    return MONTE_CARLO.get(where.split(".", 2)[0] + "." + where.split(".", 2)[1], set()) if where.count(".") else set()


def differences(recorded: dict[str, dict], produced: dict[str, dict]) -> list[str]:
    """Every way ``produced`` differs from ``recorded`` beyond the tolerances, named by file and place."""
    found = [f"{name}: not produced" for name in sorted(set(recorded) - set(produced))]
    found += [f"{name}: not in the record" for name in sorted(set(produced) - set(recorded))]
    for name in sorted(set(recorded) & set(produced)):
        a, b = recorded[name], produced[name]
        if a.get("kind") == "text" and b.get("kind") == "text":
            if a["text"] != b["text"]:
                line = next((i for i, (x, y) in enumerate(zip(a["text"].splitlines(), b["text"].splitlines(),
                                                                strict=False)) if x != y), None)
                found.append(f"{name}: text differs" + (f" from line {line + 1}" if line is not None else ""))
            continue
        _close(a, b, name, found, rtol=CSV_RTOL if name.endswith(".csv") else RTOL)
    return found


def byte_hashes(folder: Path) -> dict[str, str]:
    """``{name: sha256}`` of every output (the software sections cut out of the documents)."""
    hashes = {}
    for name in outputs(folder):
        data = _text(folder, name).encode() if name in SOFTWARE_SECTION else (folder / name).read_bytes()
        if name == MANIFEST:
            data = json.dumps(sorted(json.loads(data)["files"])).encode()
        hashes[name] = hashlib.sha256(data).hexdigest()
    return hashes


def main(argv: list[str]) -> int:
    sys.path.insert(0, str(REPO))
    from hlstudy.paths import ProjectPaths
    from hlstudy.report import run_report

    with tempfile.TemporaryDirectory() as tmp:
        from conftest import copy_shipped  # the tests' own scratch project: the shipped cohort only

        root = copy_shipped(Path(tmp) / "project")
        out = root / "a"
        if run_report(ProjectPaths.at(root, REPO / "demonstrations"), out, argv=["hlstudy", "report"]) != 0:
            return 1
        values = record(out)
        RECORD.write_text(json.dumps(values, indent=1, sort_keys=True, allow_nan=True) + "\n")
        print(f"recorded {len(values)} outputs in {RECORD}")
        if "--bytes" in argv:
            BYTES_RECORD.write_text(json.dumps(byte_hashes(out), indent=1, sort_keys=True) + "\n")
            print(f"recorded their bytes in {BYTES_RECORD}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
