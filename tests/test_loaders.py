import numpy as np
import pytest

from hlstudy.data import (
    continuous_time,
    find_time_quirks,
    load_demonstrations,
    read_demonstration_file,
    read_generated_file,
)
from hlstudy.errors import DatasetError, InputFileError

HEADER = "participant,repetition,x_mm,y_mm,time,force_N\n"
GOOD = "1,1,9.354,8.434,0,0.19\n1,1,9.400,8.500,0.025,0.43\n"


def test_tidy_frame_columns(demonstrations):
    assert list(demonstrations.columns) == [
        "char_id", "letter", "case", "participant", "repetition", "sample",
        "t_s", "x_mm", "y_mm", "force_n"]
    assert len(demonstrations) == 300_096
    keys = ["char_id", "participant", "repetition"]
    assert demonstrations.groupby(keys, observed=True).ngroups == 3142
    assert demonstrations["char_id"].cat.categories[0] == "A_Uppercase"
    first = demonstrations.iloc[0]
    assert (first.char_id, first.participant, first.x_mm, first.force_n) == (
        "A_Uppercase", 1, 9.354, 0.19)


def test_generated_frame(generated):
    assert generated["char_id"].nunique() == 52
    assert generated["contact"].dtype == bool
    assert generated.loc[~generated["contact"], "force_n"].max() == 0.0
    assert len(generated) == 14_091


def test_real_time_quirks_are_reported(demonstrations):
    quirks = find_time_quirks(demonstrations)
    assert set(quirks["char_id"].astype(str)) == {"P_Lowercase"}
    resets = quirks[quirks["kind"] == "time_reset"]
    assert sorted(resets["participant"]) == [4, 10, 14]
    starts = quirks[quirks["kind"] == "nonzero_start"]
    assert sorted(starts["participant"]) == [4, 10]
    assert resets.set_index("participant").loc[4, "sample"] == 26


def test_continuous_time_is_monotone_and_keeps_every_sample(demonstrations):
    p = demonstrations[demonstrations["char_id"] == "P_Lowercase"]
    t = continuous_time(p)
    assert len(t) == len(p)
    for _, idx in p.groupby(["participant", "repetition"]).groups.items():
        assert np.all(np.diff(t.loc[idx].to_numpy()) > 0)
        assert t.loc[idx].iloc[0] == 0.0


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("body, row, column, message", [
    (HEADER.replace("force_N", "force") + GOOD, None, "force_N", "missing column"),
    (HEADER.replace(",time", "") + "1,1,9.3,8.4,0.19\n", None, "time", "missing column"),
    (HEADER + GOOD + "1,1,abc,8.5,0.05,0.5\n", 3, "x_mm", "not a number: 'abc'"),
    (HEADER + GOOD + "1,1,9.5,,0.05,0.5\n", 3, "y_mm", "missing value"),
    (HEADER + GOOD + "1,1,9.5,8.5,nan,0.5\n", 3, "time", "missing value"),
    (HEADER + GOOD + "1,1,9.5,8.5,0.05,-0.2\n", 3, "force_N", "negative value"),
    (HEADER + GOOD + "1,1.5,9.5,8.5,0.05,0.2\n", 3, "repetition", "not a whole number"),
    (HEADER + GOOD + "2,1,9.5,8.5,0,0.2\n1,1,9.5,8.5,0.05,0.2\n", 4, "participant",
     "two separate blocks"),
])
def test_bad_human_file(tmp_path, body, row, column, message):
    path = _write(tmp_path, "A_Uppercase.csv", body)
    with pytest.raises(InputFileError, match=message) as info:
        read_demonstration_file(path)
    assert info.value.path == str(path)
    assert info.value.row == row
    assert info.value.column == column
    assert str(path) in str(info.value)


def test_unknown_character_file_name(tmp_path):
    path = _write(tmp_path, "AE_Uppercase.csv", HEADER + GOOD)
    with pytest.raises(InputFileError, match="unknown character name 'AE_Uppercase'"):
        read_demonstration_file(path)
    with pytest.raises(InputFileError, match="AE_Uppercase.csv"):
        load_demonstrations(tmp_path)


def test_missing_folder_says_fetch(tmp_path):
    with pytest.raises(DatasetError, match="hlstudy data fetch"):
        load_demonstrations(tmp_path / "nothing")


def test_raw_file_is_not_modified(tmp_path):
    path = _write(tmp_path, "A_Uppercase.csv", HEADER + GOOD)
    before = path.read_bytes()
    read_demonstration_file(path)
    assert path.read_bytes() == before


GEN_HEADER = "Character,x (mm),y (mm),Force (N),Time (s),Contact (Yes/No)\n"


@pytest.mark.parametrize("body, row, column, message", [
    (GEN_HEADER + "A_Uppercase,1,2,0.5,0.00,Yes\nA_Uppercase,1,2,0.5,0.01,Maybe\n", 2,
     "Contact (Yes/No)", "Yes or No"),
    (GEN_HEADER + "B_Uppercase,1,2,0.5,0.00,Yes\n", 1, "Character", "does not match"),
    (GEN_HEADER + "A_Uppercase,1,2,-0.5,0.00,Yes\n", 1, "Force (N)", "negative"),
    (GEN_HEADER.replace("Force (N)", "F") + "A_Uppercase,1,2,0.5,0.00,Yes\n", None,
     "Force (N)", "missing column"),
])
def test_bad_generated_file(tmp_path, body, row, column, message):
    path = _write(tmp_path, "RL_A_Uppercase.csv", body)
    with pytest.raises(InputFileError, match=message) as info:
        read_generated_file(path)
    assert (info.value.row, info.value.column) == (row, column)
