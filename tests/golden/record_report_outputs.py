"""Record the SHA-256 of every output of `hlstudy report` (tests/golden/report_outputs.json).

Run from the repository root when an output is meant to change, and commit the record
with the change that explains it:  .venv/bin/python tests/golden/record_report_outputs.py

The report runs on a scratch copy of the project (the shipped cohort, the verified
dataset), as tests/test_report.py's first run does, so the two are comparable.
``.report-cache.json`` is left out: it holds a fingerprint of the source code.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RECORD = Path(__file__).resolve().parent / "report_outputs.json"
LEFT_OUT = (".report-cache.json",)


def output_hashes(folder: Path) -> dict[str, str]:
    """``{relative name: sha256}`` of every file of a report folder (but the code fingerprint)."""
    from hlstudy.hashing import sha256_file

    return {p.relative_to(folder).as_posix(): sha256_file(p) for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name not in LEFT_OUT}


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
