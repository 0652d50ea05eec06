"""Learner benchmark: `make bench`. Goal: all 52 characters in < 20 s on this machine (2 cores)."""

from hlstudy.learning import learn_characters
from hlstudy.parallel import default_jobs


def test_learn_all_52_characters(benchmark, demonstrations):
    learned = benchmark.pedantic(learn_characters, args=(demonstrations,), kwargs={"jobs": default_jobs()},
                                 rounds=2, iterations=1)
    assert len(learned) == 52


def test_learn_one_character_single_process(benchmark, demonstrations):
    learned = benchmark.pedantic(learn_characters, args=(demonstrations, ["B_Uppercase"]),
                                 rounds=3, iterations=1)
    assert learned[0].n_strokes == 1
