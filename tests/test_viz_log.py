"""Trial logs: what the recorder writes, what the reader gives back, and damaged logs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fixtures.viz.trial import run_trial

from vinum_bt import __version__
from vinum_bt.errors import VinumError
from vinum_bt.events import TickEvent, TreeEvent
from vinum_bt.runner.log import JsonlRecorder, read_log


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "trial.jsonl"
    recorder = JsonlRecorder(path, {"robot": "test", "seed": 3})
    result, events = run_trial(recorder)
    recorder.close()
    return path, result, events


def test_header_names_the_tree_its_source_version_and_start(recorded) -> None:
    path, _, _ = recorded
    header = json.loads(path.read_text().splitlines()[0])
    assert header["kind"] == "header" and header["format"] == "vinum-log" and header["format_version"] == 1
    assert header["tree"] == "test_row" and header["source"] == "tests/fixtures/viz/trial.py"
    assert header["vinum_bt"] == __version__ and header["started"][:2] == "20"
    assert header["robot"] == "test" and header["seed"] == 3


def test_reading_gives_back_the_same_events_in_order(recorded) -> None:
    path, result, events = recorded
    header, replayed = read_log(path)
    assert header["tree"] == "test_row"
    assert [e.to_dict() for e in replayed] == [json.loads(json.dumps(e.to_dict())) for e in events]
    assert isinstance(replayed[0], TreeEvent)
    assert sum(isinstance(e, TickEvent) for e in replayed) == result.ticks


def test_an_empty_run_still_writes_its_header(tmp_path: Path) -> None:
    path = tmp_path / "empty.jsonl"
    JsonlRecorder(path, {"tree": "nothing"}).close()
    header, events = read_log(path)
    assert header["tree"] == "nothing" and events == []


def _write(tmp_path: Path, *lines: str, newline: bool = True) -> Path:
    path = tmp_path / "bad.jsonl"
    path.write_text("\n".join(lines) + ("\n" if newline else ""))
    return path


HEADER = '{"kind":"header","format":"vinum-log","format_version":1,"tree":"t"}'


@pytest.mark.parametrize(
    ("lines", "where", "words"),
    [
        ((HEADER, '{"kind":"tick","seq":1'), ":2:", "not valid JSON"),
        ((HEADER, '{"kind":"mission","t":0,"name":"x"}', '{"kind":"bogus"}'), ":3:", "unknown event kind"),
        ((HEADER, '{"kind":"tick","seq":1}'), ":2:", "missing field"),
        ((HEADER, "[1, 2]"), ":2:", "JSON object"),
        (('{"kind":"tick","seq":1,"t":0,"status":"RUNNING","nodes":[]}',), ":1:", "not a vinum trial log"),
        (('{"kind":"header","format":"vinum-log","format_version":99}',), ":1:", "not one this vinum_bt reads"),
    ],
)
def test_damaged_logs_name_the_file_and_line(tmp_path: Path, lines, where, words) -> None:
    path = _write(tmp_path, *lines)
    with pytest.raises(VinumError) as caught:
        read_log(path)
    message = str(caught.value)
    assert f"{path}{where}" in message and words in message


def test_a_line_cut_short_by_a_killed_run_is_explained(tmp_path: Path) -> None:
    path = _write(tmp_path, HEADER, '{"kind":"mission","t":0,"name":"x"}', '{"kind":"tick","se', newline=False)
    with pytest.raises(VinumError, match="cut short") as caught:
        read_log(path)
    assert ":3:" in str(caught.value)


def test_missing_and_empty_files_are_user_errors(tmp_path: Path) -> None:
    with pytest.raises(VinumError, match="cannot read the trial log"):
        read_log(tmp_path / "absent.jsonl")
    (tmp_path / "empty.jsonl").write_text("")
    with pytest.raises(VinumError, match="empty"):
        read_log(tmp_path / "empty.jsonl")


def test_an_unwritable_log_path_is_a_user_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    with pytest.raises(VinumError, match="cannot write the trial log"):
        JsonlRecorder(tmp_path / "file" / "trial.jsonl", {})
