"""Record the SHA-256 of every output of `hlstudy report` (tests/golden/report_outputs.json).

Run from the repository root when an output is meant to change, and commit the record
with the change that explains it:  .venv/bin/python tests/golden/record_report_outputs.py

The report runs on a scratch copy of the project (the shipped cohort, the verified
dataset), as tests/test_report.py's first run does, so the two are comparable.
``.report-cache.json`` is left out: it holds a fingerprint of the source code. The report's
"Software" section (the versions of Python and of the installed packages) is cut out of
``report.md`` and ``report.html`` before hashing, and the ownership manifest's hashes of those
two files are blanked: a clean install may resolve newer versions, which changes no number.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RECORD = Path(__file__).resolve().parent / "report_outputs.json"
LEFT_OUT = (".report-cache.json",)


#: The part of each report document that records the machine's software, not the results.
SOFTWARE_SECTION = {
    "report.md": re.compile(r"^## Software$.*?(?=^## )", re.M | re.S),
    "report.html": re.compile(r"<h2>Software</h2>.*?(?=<h2>)", re.S),
}
MANIFEST = ".hlstudy-outputs.json"


def comparable_bytes(folder: Path, name: str) -> bytes:
    """The bytes of one output with the software versions taken out (see the module docstring)."""
    data = (folder / name).read_bytes()
    if name in SOFTWARE_SECTION:
        text, n = SOFTWARE_SECTION[name].subn("", data.decode("utf-8"))
        if n != 1:
            raise AssertionError(f"{name}: expected one Software section, found {n}")
        return text.encode("utf-8")
    if name == MANIFEST:
        manifest = json.loads(data)
        for document in SOFTWARE_SECTION:
            manifest["files"][document]["sha256"] = "depends on the installed versions"
        return json.dumps(manifest, indent=1, sort_keys=True).encode("utf-8")
    return data


def output_hashes(folder: Path) -> dict[str, str]:
    """``{relative name: sha256}`` of every file of a report folder (but the code fingerprint)."""
    return {name: hashlib.sha256(comparable_bytes(folder, name)).hexdigest()
            for name in (p.relative_to(folder).as_posix() for p in sorted(folder.rglob("*"))
                         if p.is_file() and p.name not in LEFT_OUT)}


def main() -> int:
    sys.path.insert(0, str(REPO))
    from hlstudy.paths import ProjectPaths
    from hlstudy.report import run_report

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "project"
        for folder in ("ratings", "questionnaires"):
            shutil.copytree(REPO / folder, root / folder)
        out = root / "a"
        if run_report(ProjectPaths.at(root, REPO / "demonstrations"), out, argv=["hlstudy", "report"]) != 0:
            return 1
        hashes = output_hashes(out)
    RECORD.write_text(json.dumps(hashes, indent=1, sort_keys=True) + "\n")
    print(f"recorded {len(hashes)} outputs in {RECORD}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
