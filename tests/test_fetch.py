import io
import tarfile
from pathlib import Path

import pytest

from hlstudy.data.fetch import (
    SOURCE_COMMIT,
    fetch_dataset,
    read_manifest,
    sha256_of,
    verify_dataset,
)
from hlstudy.errors import DatasetError


def test_manifest_lists_the_published_files():
    manifest = read_manifest()
    assert len(manifest) == 104
    assert sum(name.startswith("human/") for name in manifest) == 52
    assert "generated/RL_A_Uppercase.csv" in manifest
    assert len(SOURCE_COMMIT) == 40


def test_committed_manifest_is_the_package_manifest():
    repo = Path(__file__).resolve().parents[1]
    assert read_manifest(repo / "demonstrations" / "MANIFEST.sha256") == read_manifest()


def test_fetch_from_folder_verifies(dataset_dir, tmp_path):
    message = fetch_dataset(tmp_path / "demo", source_dir=dataset_dir)
    assert "all 104 files verified" in message
    assert verify_dataset(tmp_path / "demo").ok
    again = fetch_dataset(tmp_path / "demo", source_dir=dataset_dir)
    assert "already present" in again


def _small_dataset(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    src = tmp_path / "src"
    (src / "human").mkdir(parents=True)
    (src / "generated").mkdir()
    (src / "human" / "A_Uppercase.csv").write_text("participant,repetition,x_mm,y_mm,time,force_N\n")
    (src / "generated" / "RL_A_Uppercase.csv").write_text("Character\n")
    manifest = {p.relative_to(src).as_posix(): sha256_of(p) for p in src.rglob("*.csv")}
    return src, manifest


@pytest.mark.parametrize("damage, expected", [
    ("missing", "1 missing: human/A_Uppercase.csv"),
    ("extra", "1 extra: human/B_Uppercase.csv"),
    ("altered", "1 altered or truncated (checksum differs): human/A_Uppercase.csv"),
])
def test_bad_source_is_refused_and_nothing_written(tmp_path, damage, expected):
    src, manifest = _small_dataset(tmp_path)
    target = src / "human" / "A_Uppercase.csv"
    if damage == "missing":
        target.unlink()
    elif damage == "extra":
        (src / "human" / "B_Uppercase.csv").write_text("x\n")
    else:
        target.write_text(target.read_text() + "1,1,0,0,0,0\n")
    dest = tmp_path / "dest"
    with pytest.raises(DatasetError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        fetch_dataset(dest, source_dir=src, manifest=manifest)
    assert not dest.exists() or not any(dest.iterdir())
    assert not list(tmp_path.glob(".fetch-*"))


def test_source_without_the_layout(tmp_path):
    (tmp_path / "src").mkdir()
    with pytest.raises(DatasetError, match="no folder human/"):
        fetch_dataset(tmp_path / "dest", source_dir=tmp_path / "src")


def test_no_network_says_how_to_use_from(tmp_path, monkeypatch):
    monkeypatch.delenv("HLSTUDY_DATA_FROM", raising=False)
    with pytest.raises(DatasetError, match="--from DIR"):
        fetch_dataset(tmp_path / "dest", url="http://127.0.0.1:9/none.tar.gz")
    assert not (tmp_path / "dest").exists() or not any((tmp_path / "dest").iterdir())


def test_download_unpacks_only_the_two_csv_folders(tmp_path, monkeypatch):
    monkeypatch.delenv("HLSTUDY_DATA_FROM", raising=False)
    src, manifest = _small_dataset(tmp_path)
    archive = tmp_path / "repo.tar.gz"
    top = f"Trajectory-{SOURCE_COMMIT}"
    with tarfile.open(archive, "w:gz") as tar:
        tar.add(src / "human" / "A_Uppercase.csv",
                f"{top}/Experiment_Character_Data_csv/A_Uppercase.csv")
        tar.add(src / "generated" / "RL_A_Uppercase.csv",
                f"{top}/RL_Generated_Character_Data_csv/RL_A_Uppercase.csv")
        readme = b"not data"
        info = tarfile.TarInfo(f"{top}/README.md")
        info.size = len(readme)
        tar.addfile(info, io.BytesIO(readme))
    message = fetch_dataset(tmp_path / "dest", url=archive.as_uri(), manifest=manifest)
    assert "all 2 files verified" in message
    assert sorted(p.name for p in (tmp_path / "dest").rglob("*") if p.is_file()) == [
        "A_Uppercase.csv", "RL_A_Uppercase.csv"]
