"""Reading the evaluation journal: repaired by a run, left alone by a reader."""

from __future__ import annotations

import json
import warnings

import pytest

from rwalk_drake.tuning.errors import TuningError, TuningWarning
from rwalk_drake.tuning.journal import LOG_NAME, read_log


def _line(call: int) -> str:
    record = {"call": call, "batch": 0, "batch_size": 1, "cost": 5.0 + call, "fell": False}
    return json.dumps(record | {"beta": 1.0, "gamma": 2.0})


@pytest.fixture
def journal(tmp_path):
    path = tmp_path / LOG_NAME
    path.write_text(_line(1) + "\n" + _line(2) + "\n")
    return path


def test_repair_cuts_an_unfinished_last_line(journal):
    complete = journal.read_bytes()
    journal.write_bytes(complete + _line(3)[:20].encode())
    with pytest.warns(TuningWarning, match="last line is incomplete"):
        records = read_log(journal, ("beta", "gamma"))
    assert [r["call"] for r in records] == [1, 2]
    assert journal.read_bytes() == complete


def test_repair_ends_a_complete_last_line(journal):
    journal.write_bytes(journal.read_bytes() + _line(3).encode())
    assert [r["call"] for r in read_log(journal, ("beta", "gamma"))] == [1, 2, 3]
    assert journal.read_bytes().endswith(b"}\n")


@pytest.mark.parametrize("tail", [_line(3)[:20], _line(3)])
def test_a_reader_leaves_the_file_and_its_last_unended_line_alone(journal, tail):
    journal.write_bytes(journal.read_bytes() + tail.encode())
    before = journal.read_bytes()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        records = read_log(journal, ("beta", "gamma"), repair=False)
    assert [r["call"] for r in records] == [1, 2]
    assert journal.read_bytes() == before


@pytest.mark.parametrize("repair", [True, False])
def test_a_broken_line_inside_the_log_raises_in_either_mode(journal, repair):
    journal.write_text("not json\n" + journal.read_text())
    with pytest.raises(TuningError, match="line 1 is not an evaluation record"):
        read_log(journal, ("beta", "gamma"), repair=repair)


def test_a_record_missing_a_weight_raises(journal):
    with pytest.raises(TuningError, match=r"missing keys \['delta'\]"):
        read_log(journal, ("beta", "delta"), repair=False)
