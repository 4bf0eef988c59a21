"""NASA-TLX scoring of thesis 4.7.4 (system.online.nasa_tlx): a hand-worked questionnaire,
the weights' invariants, validation of ratings and choices, the responses CSV (errors naming
file, line and column; round trip), the per-task summary, Fig. 4.29 and the script. Every
questionnaire here is made up for the test; none is a measurement."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from system.online.nasa_tlx import (
    COLUMNS,
    N_PAIRS,
    PAIRS,
    RATING_INTERVALS,
    SUBSCALES,
    THESIS_OVERALL,
    Response,
    adjusted_ratings,
    box_plot,
    pair_column,
    raw_tlx,
    read_responses,
    summarize,
    tlx_weights,
    weighted_score,
    write_responses,
)

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "nasa_tlx.py"

# A questionnaire worked by hand. The 15 choices, in itertools.combinations order:
#   mental_vs_physical: mental          physical_vs_frustration: frustration
#   mental_vs_temporal: mental          temporal_vs_performance: temporal
#   mental_vs_performance: mental       temporal_vs_effort: effort
#   mental_vs_effort: effort            temporal_vs_frustration: temporal
#   mental_vs_frustration: mental       performance_vs_effort: effort
#   physical_vs_temporal: temporal      performance_vs_frustration: performance
#   physical_vs_performance: performance  effort_vs_frustration: frustration
#   physical_vs_effort: effort
# Times chosen: mental 4, physical 0, temporal 3, performance 2, effort 4, frustration 2
# (sum 15).
# Ratings: mental 70, physical 10, temporal 55, performance 30, effort 65, frustration 40.
# Raw TLX = (70 + 10 + 55 + 30 + 65 + 40) / 6 = 270 / 6 = 45.
# Weighted = (70*4 + 10*0 + 55*3 + 30*2 + 65*4 + 40*2) / 15 = (280 + 0 + 165 + 60 + 260 + 80)
#          / 15 = 845 / 15 = 56.333...
# Adjusted: 280/15, 0, 165/15 = 11, 60/15 = 4, 260/15, 80/15.
CHOSEN = ["mental", "mental", "mental", "effort", "mental", "temporal", "performance", "effort",
          "frustration", "temporal", "effort", "temporal", "effort", "performance",
          "frustration"]
CHOICES = dict(zip(PAIRS, CHOSEN, strict=True))
RATINGS = {"mental": 70, "physical": 10, "temporal": 55, "performance": 30, "effort": 65,
           "frustration": 40}
FLAT = dict.fromkeys(SUBSCALES, 50)  # every rating 50: any weights give a weighted score 50


def test_the_constants_are_those_of_4_7_4():
    assert len(SUBSCALES) == 6 and N_PAIRS == len(PAIRS) == 15 and RATING_INTERVALS == 20
    assert PAIRS[0] == ("mental", "physical") and PAIRS[-1] == ("effort", "frustration")
    assert len(COLUMNS) == 2 + 6 + 15 and "performance_vs_frustration" in COLUMNS


def test_the_hand_worked_questionnaire():
    weights = tlx_weights(CHOICES)
    assert weights == {"mental": 4, "physical": 0, "temporal": 3, "performance": 2,
                       "effort": 4, "frustration": 2}
    assert raw_tlx(RATINGS) == 45.0
    assert weighted_score(RATINGS, weights) == pytest.approx(845 / 15, abs=1e-12)
    adjusted = adjusted_ratings(RATINGS, weights)
    assert adjusted == pytest.approx({"mental": 280 / 15, "physical": 0.0, "temporal": 11.0,
                                      "performance": 4.0, "effort": 260 / 15,
                                      "frustration": 80 / 15}, abs=1e-12)
    response = Response("S1", "proposed", RATINGS, CHOICES)
    assert response.weights == weights and response.raw_tlx == 45.0
    assert response.weighted_score == pytest.approx(845 / 15, abs=1e-12)


def test_weights_sum_to_15_and_the_adjusted_ratings_to_the_weighted_score():
    rng = np.random.default_rng(0)
    for _ in range(200):
        choices = {p: p[int(rng.integers(2))] for p in PAIRS}
        ratings = {s: 5 * int(rng.integers(21)) for s in SUBSCALES}
        weights = tlx_weights(choices)
        assert sum(weights.values()) == 15 and all(0 <= w <= 5 for w in weights.values())
        assert sum(adjusted_ratings(ratings, weights).values()) == pytest.approx(
            weighted_score(ratings, weights), abs=1e-9)
        assert weighted_score(FLAT, weights) == pytest.approx(50.0, abs=1e-12)
    # a sub-scale chosen in all five of its pairs has weight 5
    always_mental = {p: "mental" if "mental" in p else p[0] for p in PAIRS}
    assert tlx_weights(always_mental)["mental"] == 5


@pytest.mark.parametrize("value", [42, 105, -5, 42.5, "50", True])
def test_a_bad_rating_names_its_sub_scale(value):
    with pytest.raises(ValueError, match="rating 'temporal'"):
        Response("S1", "proposed", {**RATINGS, "temporal": value}, CHOICES)


def test_a_bad_choice_names_its_pair():
    pair = ("physical", "effort")
    with pytest.raises(ValueError, match="choice 'physical_vs_effort' must be 'physical' or "
                                         "'effort', got 'mental'"):
        Response("S1", "proposed", RATINGS, {**CHOICES, pair: "mental"})
    missing = {p: c for p, c in CHOICES.items() if p != pair}
    with pytest.raises(ValueError, match=r"pairwise choices: missing \[\('physical', 'effort'\)"):
        tlx_weights(missing)
    with pytest.raises(ValueError, match="weights must sum to 15"):
        weighted_score(RATINGS, {**tlx_weights(CHOICES), "physical": 1})


def _row(subject: str, task: str, ratings: dict[str, object] = RATINGS,
         choices: dict[tuple[str, str], str] = CHOICES, **override: object) -> dict[str, object]:
    row = {"subject": subject, "task": task, **ratings,
           **{pair_column(p): c for p, c in choices.items()}}
    return {**row, **override}


def _write(path: Path, rows: list[dict[str, object]], columns: tuple[str, ...] = COLUMNS
           ) -> Path:
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    return path


def test_csv_errors_name_the_file_the_line_and_the_column(tmp_path):
    good = [_row("S1", "proposed")]
    f = _write(tmp_path / "missing.csv", good, tuple(c for c in COLUMNS if c != "effort"))
    with pytest.raises(ValueError, match=r"missing\.csv, line 1: missing column\(s\) "
                                         r"\['effort'\]"):
        read_responses(f)
    f = _write(tmp_path / "repeated.csv", good, COLUMNS + ("mental",))
    with pytest.raises(ValueError, match=r"repeated\.csv, line 1: missing column\(s\) \[\], "
                                         r"unknown or repeated column\(s\) \['mental'\]"):
        read_responses(f)
    f = _write(tmp_path / "rating.csv", good + [_row("S2", "proposed", mental=42)])
    with pytest.raises(ValueError, match=r"rating\.csv, line 3, column 'mental': rating must "
                                         r"be a multiple of 5"):
        read_responses(f)
    f = _write(tmp_path / "text.csv", good + [_row("S2", "proposed", effort="high")])
    with pytest.raises(ValueError, match=r"text\.csv, line 3, column 'effort': rating must be "
                                         r"a number, got 'high'"):
        read_responses(f)
    f = _write(tmp_path / "choice.csv", [_row("S1", "proposed",
                                              temporal_vs_effort="frustration")] + good)
    with pytest.raises(ValueError, match=r"choice\.csv, line 2, column 'temporal_vs_effort': "
                                         r"choice must be 'temporal' or 'effort'"):
        read_responses(f)
    f = _write(tmp_path / "twice.csv", good + [_row("S2", "proposed")] + good)
    with pytest.raises(ValueError, match=r"twice\.csv, line 4, column 'subject, task': subject "
                                         r"'S1', task 'proposed' already on line 2"):
        read_responses(f)
    f = _write(tmp_path / "empty.csv", [_row("", "proposed")])
    with pytest.raises(ValueError, match=r"empty\.csv, line 2, column 'subject': empty"):
        read_responses(f)
    f = _write(tmp_path / "header.csv", [])
    with pytest.raises(ValueError, match=r"header\.csv: no responses"):
        read_responses(f)


def test_the_csv_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    responses = [Response(f"S{k}", task, {s: 5 * int(rng.integers(21)) for s in SUBSCALES},
                          {p: p[int(rng.integers(2))] for p in PAIRS})
                 for k in range(1, 4) for task in ("mi_errp", "proposed")]
    path = write_responses(responses, tmp_path / "responses.csv")
    assert read_responses(path) == responses
    with path.open() as f:
        assert next(csv.reader(f)) == list(COLUMNS)


def test_the_summary_per_task_beside_the_thesis():
    responses = [Response("S1", "proposed", RATINGS, CHOICES),
                 Response("S2", "proposed", FLAT, CHOICES),
                 Response("S1", "my_task", FLAT, CHOICES)]
    rows = summarize(responses)
    assert [r["task"] for r in rows] == ["proposed", "my_task"]
    proposed, mine = rows
    # weighted scores 845/15 and 50: mean 1595/30, std (ddof=1) |845/15 - 50| / sqrt(2)
    assert proposed["n_subjects"] == 2
    assert proposed["weighted_mean"] == pytest.approx(1595 / 30, abs=1e-9)
    assert proposed["weighted_std"] == pytest.approx((845 / 15 - 50) / np.sqrt(2), abs=1e-9)
    assert proposed["mental_raw_mean"] == 60.0  # (70 + 50) / 2
    assert proposed["mental_raw_std"] == pytest.approx(20 / np.sqrt(2), abs=1e-9)
    assert proposed["mental_adjusted_mean"] == pytest.approx((280 + 200) / 30, abs=1e-9)
    assert proposed["raw_tlx_mean"] == pytest.approx(47.5, abs=1e-12)  # (45 + 50) / 2
    assert (proposed["thesis_weighted_mean"], proposed["thesis_weighted_std"]) == (23.99, 6.80)
    assert proposed["thesis_task"] == THESIS_OVERALL["proposed"].label
    assert mine["weighted_std"] == 0.0 and mine["n_subjects"] == 1
    assert mine["thesis_weighted_mean"] == "" and mine["thesis_task"] == ""
    assert {k: (v.mean, v.std) for k, v in THESIS_OVERALL.items()} == {
        "mi_errp": (62.49, 4.59), "ssvep_mi_p300": (51.43, 5.58), "proposed": (23.99, 6.80)}
    with pytest.raises(ValueError, match="subject 'S1', task 'proposed' occurs twice"):
        summarize(responses + responses[:1])


def test_the_box_plot_writes_two_rows_of_panels(tmp_path):
    responses = [Response(f"S{k}", task, {s: (10 * k + 5 * j) % 105 for j, s in
                                          enumerate(SUBSCALES)}, CHOICES)
                 for k in range(1, 5) for task in ("mi_errp", "ssvep_mi_p300", "proposed")]
    path = tmp_path / "fig_4_29.png"
    fig = box_plot(responses, path)
    assert path.stat().st_size > 0
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    assert len(fig.axes) == 2 * len(SUBSCALES)
    assert {ax.get_subplotspec().get_geometry()[:2] for ax in fig.axes} == {(2, 6)}
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == [
        "mi_errp", "ssvep_mi_p300", "proposed"]
    assert not list(tmp_path.glob(".*tmp*"))  # the temporary file was renamed


def test_the_script_writes_its_outputs(tmp_path):
    responses = _write(tmp_path / "responses.csv",
                       [_row("S1", "mi_errp"), _row("S2", "mi_errp", FLAT),
                        _row("S1", "proposed", FLAT)])
    out = tmp_path / "out"
    printed = subprocess.run([sys.executable, str(SCRIPT), "--responses", str(responses),
                              "--out", str(out)], capture_output=True, text=True,
                             check=True).stdout
    assert "62.49 ± 4.59" in printed and "23.99 ± 6.80" in printed
    for name in ("nasa_tlx_summary.csv", "nasa_tlx.md", "fig_4_29.png", "run.json"):
        assert (out / name).stat().st_size > 0, name
    with (out / "nasa_tlx_summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["task"] for r in rows] == ["mi_errp", "proposed"]
    assert float(rows[0]["weighted_mean"]) == pytest.approx(1595 / 30, abs=1e-9)
    assert float(rows[1]["weighted_mean"]) == 50.0 and rows[1]["thesis_weighted_mean"] == "23.99"
    record = json.loads((out / "run.json").read_text())
    assert record["seed"] is None and record["n_responses"] == 3
    assert len(record["responses_sha256"]) == 64
    helped = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True,
                            text=True, check=True).stdout
    assert "--responses" in helped and "mental_vs_physical" in helped and "mi_errp" in helped
