"""The end-of-run report and the `vinum report` / `vinum replay` commands."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path

import pytest
from fixtures.viz.trial import run_trial

from vinum_bt.cli import main
from vinum_bt.mission.report import build_report, write_report
from vinum_bt.runner.log import JsonlRecorder, read_log


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    log = tmp_path_factory.mktemp("report") / "trial.jsonl"
    recorder = JsonlRecorder(log, {"robot": "test"})
    result, events = run_trial(recorder)
    recorder.close()
    return log, result, events


def test_numbers_per_vine_and_in_summary(trial) -> None:
    _, result, events = trial
    report = build_report(events, extra={"result": {"ticks": result.ticks}})
    assert report["tree"] == "test_row" and report["status"] == "SUCCESS" and report["ticks"] == result.ticks
    assert abs(report["duration_s"] - result.duration) < 1e-9
    s = report["summary"]
    assert (s["vines"], s["pruned"], s["skipped"], s["failed"], s["pending"]) == (4, 3, 1, 0, 0)
    assert s["arrival_error_n"] == 4 and abs(s["arrival_error_mean_m"] - 0.02236) < 1e-4 and s["arrival_error_std_m"] < 1e-9
    assert [(v["id"], v["status"]) for v in report["vines"]] == [(0, "pruned"), (1, "pruned"), (2, "skipped"), (3, "pruned")]
    assert report["vines"][2]["reason"] == "out of reach"
    assert all(1.0 < v["time_s"] < 3.0 for v in report["vines"])
    stages = {st["stage"]: st["seconds"] for st in report["stages"]}
    assert report["stages"][0]["stage"] == "Approach" and abs(sum(st["share"] for st in report["stages"]) - 1.0) < 1e-9
    assert abs(stages["Prune"] - 3 * 0.7) < 0.25  # three pruning cycles of ~0.6-0.7 s
    assert report["event_counts"]["pruned"] == 3 and report["extra"] == {"result": {"ticks": result.ticks}}


def test_html_is_self_contained_with_table_plot_and_stages(trial, tmp_path: Path) -> None:
    _, _, events = trial
    numbers = write_report(events, tmp_path / "r.html", tmp_path / "r.json", extra={"score": {"mean_m": 0.02}})
    page = (tmp_path / "r.html").read_text()
    assert "<script" not in page and "http://" not in page and "https://" not in page
    png = re.search(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert png and base64.b64decode(png.group(1))[:8] == b"\x89PNG\r\n\x1a\n"
    assert page.count("<tr><td>#") == 4 and "out of reach" in page and "2.2 ± 0.0 cm" in page
    assert "Time per mission stage" in page and ">Approach<" in page and "<th>score · mean m</th><td>0.02</td>" in page
    saved = json.loads((tmp_path / "r.json").read_text())
    assert saved["summary"] == numbers["summary"] and saved["vines"] == numbers["vines"] and "plot" not in saved


def test_the_html_table_shows_every_vines_status_live_and_from_the_log(trial, tmp_path: Path) -> None:
    log, _, events = trial  # live events carry VineStatus enums; the log carries their values
    for name, source in (("live", events), ("log", read_log(log)[1])):
        write_report(source, tmp_path / f"{name}.html")
        page = (tmp_path / f"{name}.html").read_text()
        statuses = re.findall(r"<span class='st ([^']*)'>([^<]*)</span>", page)
        assert statuses == [("pruned", "pruned"), ("pruned", "pruned"), ("skipped", "skipped"), ("pruned", "pruned")], name


def test_a_run_with_no_mission_values_still_reports(tmp_path: Path) -> None:
    _, events = run_trial(max_ticks=1)
    report = write_report(events[:2], tmp_path / "r.html")
    assert report["summary"]["vines"] == 0 and "no vines were confirmed" in (tmp_path / "r.html").read_text()


def test_vinum_report_writes_html_and_json_from_a_log(trial, tmp_path: Path, capsys) -> None:
    log, _, _ = trial
    out = tmp_path / "out" / "trial.html"
    assert main(["report", str(log), "-o", str(out)]) == 0
    assert "4 vines, 3 pruned, 1 skipped, 0 failed" in capsys.readouterr().out
    assert out.is_file() and json.loads(out.with_suffix(".json").read_text())["extra"]["log"]["robot"] == "test"


def test_bad_logs_and_options_are_user_errors(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"kind":"header","format":"vinum-log","format_version":1}\n{oops\n')
    assert main(["report", str(bad)]) == 2
    assert f"{bad}:2:2: error: not valid JSON" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "absent.jsonl")]) == 2
    assert "cannot read the trial log" in capsys.readouterr().err


def test_replay_refuses_the_network_without_a_token(trial, capsys) -> None:
    log, _, _ = trial
    assert main(["replay", str(log), "--host", "0.0.0.0"]) == 2
    assert "without a token" in capsys.readouterr().err


def test_replay_in_the_terminal_plays_the_whole_trial(trial, capsys) -> None:
    log, result, _ = trial
    assert main(["replay", str(log), "--view", "tui", "--speed", "0"]) == 0
    out = capsys.readouterr().out
    *_, last_tick, ended = out.splitlines()
    assert last_tick.endswith(f"tree SUCCESS after {result.ticks} ticks")
    assert ended.endswith(f"Run ended: SUCCESS (success) after {result.ticks} ticks")


def test_stage_timing_counts_leaves_only(trial) -> None:
    _, _, events = trial
    report = build_report(events)
    tree = next(e for e in events if e.kind == "tree")
    leaves = {n.name.rsplit(".", 1)[-1] for n in tree.nodes if not n.children}
    composites = {n.name.rsplit(".", 1)[-1] for n in tree.nodes if n.children}
    names = {part for st in report["stages"] for part in st["stage"].split(" + ")}
    assert names and names <= leaves and not names & composites


def test_the_run_section_is_a_table_of_rounded_values(trial, tmp_path: Path) -> None:
    _, _, events = trial
    extra = {
        "result": {"status": "SUCCESS", "duration_s": 80.10000000000063},
        "score": {"mean_m": 0.041666666666, "arrivals": [{"x": 1.0}] * 8},
        "params": {"cluster_radius": 0.3, "closed_loop": True, "row_side": None},
    }
    write_report(events, tmp_path / "r.html", extra=extra)
    page = (tmp_path / "r.html").read_text()
    run = page.split("<h2>Run</h2>", 1)[1]
    assert "<th>result · duration s</th><td>80.1</td>" in run and "<th>score · mean m</th><td>0.04167</td>" in run
    assert "<th>score · arrivals</th><td>8 entries</td>" in run and "<th>params · closed loop</th><td>true</td>" in run
    assert "80.10000000000063" not in page and "{" not in run.split("<footer>")[0]  # no JSON dumped


def test_one_colour_per_vine_status_in_the_dashboard_the_report_and_score_png() -> None:
    from vinum_bt.mission.report import _STATUS_COLOUR
    from vinum_bt.types import VIEW_COLOURS, VineStatus

    static = Path(__file__).resolve().parent.parent / "vinum_bt" / "viz" / "static"
    js = re.search(r"const VINE_COLOUR = \{([^}]*)\}", (static / "dashboard.js").read_text()).group(1)
    page = dict(re.findall(r'(\w+): "(#[0-9a-f]{6})"', js))
    css = dict(re.findall(r"--(\w+): (#[0-9a-f]{6});", (static / "dashboard.css").read_text()))
    for status in VineStatus:
        assert page[status.value] == VIEW_COLOURS[status.value] == _STATUS_COLOUR[status.value], status
        assert css["failure" if status is VineStatus.FAILED else status.value] == VIEW_COLOURS[status.value], status
    for part in ("path", "goal", "row"):
        assert css[part] == VIEW_COLOURS[part]
    scoring = (Path(__file__).resolve().parent.parent / "vinum_bt" / "robot" / "sim" / "scoring.py").read_text()
    assert "tab:" not in scoring.split("def plot", 1)[1].split("class Scoring", 1)[0]  # score.png draws with VIEW_COLOURS only


def test_score_png_labels_every_true_vine_once_by_its_number_along_the_row() -> None:
    from matplotlib.colors import to_hex

    from vinum_bt.robot.interface import PruneRequest
    from vinum_bt.robot.sim.layout import make_layout
    from vinum_bt.robot.sim.scenario import load_scenario
    from vinum_bt.robot.sim.scoring import Scoring
    from vinum_bt.types import VIEW_COLOURS, Pose2D

    layout = make_layout(load_scenario("default_row"), seed=0)
    vines = layout.targets
    scoring = Scoring(layout, 0.9, (0.0, 0.0))

    def beside(k: int, lateral: float = 0.9) -> Pose2D:  # the arm base (no mount offset) where it should be for vine k, or off it
        return Pose2D(vines[k].x, vines[k].y - lateral, 0.0)

    scoring.prune(1.0, PruneRequest(1, vines[0].x, vines[0].y), beside(0), beside(0))  # vine #1 pruned
    scoring.arrive(2.0, PruneRequest(2, vines[1].x, vines[1].y), beside(1, 0.95), beside(1))  # #2 reached, 5 cm off, twice
    scoring.arrive(3.0, PruneRequest(2, vines[1].x, vines[1].y), beside(1), beside(1))
    middle = Pose2D((vines[2].x + vines[3].x) / 2, vines[2].y - 0.9, 0.0)
    scoring.arrive(4.0, PruneRequest(3, 50.0, 50.0), middle, middle)  # a false vine: the mission's #3 is nowhere
    for k in range(4, len(vines)):
        scoring.prune(5.0 + k, PruneRequest(k, vines[k].x, vines[k].y), beside(k), beside(k))  # the mission numbers them one short
    report = scoring.report(duration=20.0)
    fig = report.figure()
    try:
        ax = fig.axes[0]
        labels = [(text.get_text(), text.xy) for text in ax.texts]
        dots = ax.collections[0]  # the true vines, drawn first
        dot_colours = [to_hex(colour) for colour in dots.get_facecolors()]
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    numbered = [(text, xy) for text, xy in labels if text.startswith("#")]
    assert sorted(int(text[1:].split()[0]) for text, _ in numbered) == list(range(1, len(vines) + 1))  # each true vine, once
    for text, xy in numbered:
        number = int(text[1:].split()[0])
        assert xy == vines[number - 1].xy  # at the vine, not at an arrival
    by_number = {int(text[1:].split()[0]): text for text, _ in numbered}
    assert by_number[1] == "#1  0.0 cm" and by_number[2] == "#2  5.0 cm"  # the first visit's error
    assert by_number[3] == "#3  missed" and by_number[4] == "#4  missed"  # never reached (the false vine lies between them)
    assert [text for text, _ in labels if not text.startswith("#")] == ["false vine"]
    assert dot_colours[:4] == [VIEW_COLOURS["pruned"], VIEW_COLOURS["reached"], VIEW_COLOURS["skipped"], VIEW_COLOURS["skipped"]]
