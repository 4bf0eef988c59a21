"""NASA-TLX workload assessment of thesis 4.7.4 ("Overall Workload assessment", Fig. 4.29).

Each subject rates six sub-scales (Mental, Physical and Temporal Demand, Performance, Effort,
Frustration) from 0 to 100 in 20 equal intervals (steps of 5) for each BCI task, then makes
the 15 pairwise comparisons of the sub-scales, choosing in each pair the one that contributed
more to the workload. A sub-scale's weight is the number of times it was chosen (0-5; the
weights sum to 15). Scores (4.7.4):

- raw TLX: the mean of the six ratings;
- adjusted rating of a sub-scale: rating x weight / 15 (the lower row of Fig. 4.29);
- overall weighted score: sum(rating x weight) / 15, i.e. the sum of the adjusted ratings
  (the thesis' 62.49 +- 4.59, 51.43 +- 5.58 and 23.99 +- 6.80).

Ratings are taken as written on the questionnaire; no sub-scale (Performance included) is
reversed.

Responses CSV (:func:`read_responses`, :func:`write_responses`): UTF-8, a header line, then
one row per (subject, task) with the columns

- ``subject``, ``task``: non-empty labels; a (subject, task) pair occurs once;
- ``mental``, ``physical``, ``temporal``, ``performance``, ``effort``, ``frustration``: the
  ratings, integers 0-100 in steps of 5;
- 15 choice columns ``<a>_vs_<b>`` in :data:`PAIRS` order (``mental_vs_physical``,
  ``mental_vs_temporal``, ..., ``effort_vs_frustration``), each holding the chosen
  sub-scale's name, ``a`` or ``b``.

Column order is free; missing or unknown columns are errors. Task names map to the thesis'
overall scores through :data:`THESIS_OVERALL` (``mi_errp``, ``ssvep_mi_p300``, ``proposed``);
other task names are summarised without a thesis value.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import itertools
import math
import os
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bcirun.cli import RunOutputs
from bcirun.files import atomic_write
from bcirun.tables import markdown_table, write_csv

SUBSCALES: tuple[str, ...] = ("mental", "physical", "temporal", "performance", "effort",
                              "frustration")
DISPLAY_NAMES: dict[str, str] = {
    "mental": "Mental Demand", "physical": "Physical Demand", "temporal": "Temporal Demand",
    "performance": "Performance", "effort": "Effort", "frustration": "Frustration"}
PAIRS: tuple[tuple[str, str], ...] = tuple(itertools.combinations(SUBSCALES, 2))
N_PAIRS = len(PAIRS)  # 15 pairwise comparisons, 4.7.4
RATING_MIN, RATING_MAX, RATING_STEP = 0, 100, 5
RATING_INTERVALS = (RATING_MAX - RATING_MIN) // RATING_STEP  # 20 equal intervals, 4.7.4
ID_COLUMNS: tuple[str, ...] = ("subject", "task")


def pair_column(pair: tuple[str, str]) -> str:
    """The CSV column of a pairwise comparison: ``("mental", "physical")`` ->
    ``"mental_vs_physical"``."""
    return f"{pair[0]}_vs_{pair[1]}"


COLUMNS: tuple[str, ...] = ID_COLUMNS + SUBSCALES + tuple(pair_column(p) for p in PAIRS)


@dataclass(frozen=True)
class ThesisScore:
    """The thesis' overall weighted TLX score of one task (4.7.4), mean +- std over ten
    subjects."""

    label: str
    mean: float
    std: float


# 4.7.4 names the tasks by the references of the text: Task 1 [19] (Bhattacharyya et al.,
# MI motor activation + ErrP stopping) and Task 2 [207] (Rakshit et al., SSVEP link
# selection + P300 stopping); Tables 4.6 and 4.7 cite the same two works as
# "MI+ErrP [34]" / "Method 1 [34]" and "SSVEP+MI+P300 [33]" / "Method 2 [33]".
THESIS_OVERALL: dict[str, ThesisScore] = {
    "mi_errp": ThesisScore("Task 1: MI+ErrP [19] (Table 4.7 Method 1 [34])", 62.49, 4.59),
    "ssvep_mi_p300": ThesisScore("Task 2: SSVEP+MI+P300 [207] (Table 4.7 Method 2 [33])",
                                 51.43, 5.58),
    "proposed": ThesisScore("Task 3: proposed", 23.99, 6.80),
}


def _rating_problem(value: object) -> str | None:
    """Why ``value`` is not a valid rating (an integer 0-100, a multiple of 5), or ``None``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        return f"must be a number, got {value!r}"
    if not math.isfinite(value) or value != int(value):
        return f"must be an integer multiple of {RATING_STEP}, got {value!r}"
    if not RATING_MIN <= value <= RATING_MAX:
        return f"must lie in {RATING_MIN}-{RATING_MAX}, got {value!r}"
    if int(value) % RATING_STEP:
        return (f"must be a multiple of {RATING_STEP} ({RATING_INTERVALS} intervals of "
                f"{RATING_MIN}-{RATING_MAX}), got {value!r}")
    return None


def _choice_problem(pair: tuple[str, str], value: object) -> str | None:
    """Why ``value`` is not a valid choice for ``pair`` (one of its two sub-scales), or
    ``None``."""
    if value not in pair:
        return f"must be {pair[0]!r} or {pair[1]!r}, got {value!r}"
    return None


def _check_keys(given: Mapping[object, object], expected: Sequence[object], what: str) -> None:
    """Raise ``ValueError`` naming the missing and unknown keys of ``given``."""
    missing = [k for k in expected if k not in given]
    unknown = [k for k in given if k not in expected]
    if missing or unknown:
        raise ValueError(f"{what}: missing {missing}, unknown {unknown}")


def check_ratings(ratings: Mapping[str, object]) -> dict[str, int]:
    """The six ratings as integers in :data:`SUBSCALES` order.

    Parameters
    ----------
    ratings : mapping of str to number
        Sub-scale name -> rating, 0-100 in steps of 5.

    Returns
    -------
    dict of str to int

    Raises
    ------
    ValueError
        A missing or unknown sub-scale, or a rating that is not a multiple of 5 in 0-100; the
        message names the sub-scale.
    """
    _check_keys(ratings, SUBSCALES, "ratings")
    for name in SUBSCALES:
        problem = _rating_problem(ratings[name])
        if problem:
            raise ValueError(f"rating {name!r} {problem}")
    return {name: int(ratings[name]) for name in SUBSCALES}


def check_choices(choices: Mapping[tuple[str, str], str]) -> dict[tuple[str, str], str]:
    """The 15 pairwise choices in :data:`PAIRS` order.

    Parameters
    ----------
    choices : mapping of (str, str) to str
        Pair of sub-scales (in :data:`PAIRS` order) -> the sub-scale chosen.

    Returns
    -------
    dict of (str, str) to str

    Raises
    ------
    ValueError
        A missing or unknown pair, or a choice that is not one of its pair's sub-scales; the
        message names the pair (as its CSV column).
    """
    _check_keys(choices, PAIRS, "pairwise choices")
    for pair in PAIRS:
        problem = _choice_problem(pair, choices[pair])
        if problem:
            raise ValueError(f"choice {pair_column(pair)!r} {problem}")
    return {pair: choices[pair] for pair in PAIRS}


def tlx_weights(choices: Mapping[tuple[str, str], str]) -> dict[str, int]:
    """Weight of each sub-scale: how often it was chosen in the 15 comparisons (4.7.4).

    Parameters
    ----------
    choices : mapping of (str, str) to str
        See :func:`check_choices`.

    Returns
    -------
    dict of str to int
        Sub-scale -> weight in 0-5, in :data:`SUBSCALES` order; the weights sum to 15.
    """
    chosen = list(check_choices(choices).values())
    return {name: chosen.count(name) for name in SUBSCALES}


def _check_weights(weights: Mapping[str, int]) -> None:
    """Raise ``ValueError`` unless ``weights`` has the six sub-scales and sums to 15."""
    _check_keys(weights, SUBSCALES, "weights")
    if sum(weights.values()) != N_PAIRS:
        raise ValueError(f"weights must sum to {N_PAIRS}, got {dict(weights)}")


def raw_tlx(ratings: Mapping[str, object]) -> float:
    """Raw TLX: the unweighted mean of the six ratings (0-100)."""
    return float(np.mean(list(check_ratings(ratings).values())))


def adjusted_ratings(ratings: Mapping[str, object], weights: Mapping[str, int]
                     ) -> dict[str, float]:
    """Adjusted (weighted) rating of each sub-scale, rating x weight / 15 (Fig. 4.29, lower
    row); they sum to the overall weighted score.

    Parameters
    ----------
    ratings : mapping of str to number
        See :func:`check_ratings`.
    weights : mapping of str to int
        See :func:`tlx_weights`; must sum to 15.

    Returns
    -------
    dict of str to float
        Sub-scale -> adjusted rating, 0 to 100 x 5 / 15.
    """
    checked = check_ratings(ratings)
    _check_weights(weights)
    return {name: checked[name] * weights[name] / N_PAIRS for name in SUBSCALES}


def weighted_score(ratings: Mapping[str, object], weights: Mapping[str, int]) -> float:
    """Overall weighted TLX score, sum(rating x weight) / 15 (4.7.4), 0-100."""
    checked = check_ratings(ratings)
    _check_weights(weights)
    return sum(checked[name] * weights[name] for name in SUBSCALES) / N_PAIRS


@dataclass(frozen=True)
class Response:
    """One subject's questionnaire for one task: six ratings and 15 pairwise choices.

    Attributes
    ----------
    subject, task : str
        Non-empty labels.
    ratings : dict of str to int
        Sub-scale -> rating (0-100, steps of 5), validated by :func:`check_ratings`.
    choices : dict of (str, str) to str
        Pair -> chosen sub-scale, validated by :func:`check_choices`.
    """

    subject: str
    task: str
    ratings: Mapping[str, int]
    choices: Mapping[tuple[str, str], str]

    def __post_init__(self) -> None:
        for name in ID_COLUMNS:
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"{name} must be a non-empty string, got {value!r}")
        object.__setattr__(self, "ratings", check_ratings(self.ratings))
        object.__setattr__(self, "choices", check_choices(self.choices))

    @property
    def weights(self) -> dict[str, int]:
        """See :func:`tlx_weights`."""
        return tlx_weights(self.choices)

    @property
    def raw_tlx(self) -> float:
        """See :func:`raw_tlx`."""
        return raw_tlx(self.ratings)

    @property
    def adjusted(self) -> dict[str, float]:
        """See :func:`adjusted_ratings`."""
        return adjusted_ratings(self.ratings, self.weights)

    @property
    def weighted_score(self) -> float:
        """See :func:`weighted_score`."""
        return weighted_score(self.ratings, self.weights)


def _parse_rating(text: str) -> int | str:
    """A rating cell as an int, or the reason it is not one."""
    try:
        value = float(text)
    except ValueError:
        return f"must be a number, got {text!r}"
    problem = _rating_problem(value)
    return problem if problem else int(value)


def _cell_error(path: Path, line: int, column: str, problem: str) -> ValueError:
    """The error of a bad cell, naming the file, the line and the column."""
    return ValueError(f"{path}, line {line}, column {column!r}: {problem}")


def read_responses(path: str | os.PathLike[str]) -> list[Response]:
    """Read a responses CSV (format in the module docstring).

    Parameters
    ----------
    path : str or path-like
        The CSV file (UTF-8; a byte-order mark is allowed).

    Returns
    -------
    list of Response
        In file order.

    Raises
    ------
    ValueError
        A missing or unknown column (naming the file, line 1 and the columns), a bad cell
        (naming the file, the line and the column), a repeated (subject, task) row (naming
        both lines), or a file without rows.
    """
    path = Path(path)
    with path.open(newline="", encoding="utf-8-sig") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in COLUMNS if c not in header]
        unknown = [c for c in header if c not in COLUMNS]
        unknown += [c for c in dict.fromkeys(header) if header.count(c) > 1]  # repeated
        if missing or unknown:
            raise ValueError(f"{path}, line 1: missing column(s) {missing}, unknown or "
                             f"repeated column(s) {unknown}; expected {list(COLUMNS)}")
        responses: list[Response] = []
        seen: dict[tuple[str, str], int] = {}
        for row in reader:
            line = reader.line_num
            if None in row:
                raise ValueError(f"{path}, line {line}: more cells than the {len(header)} "
                                 f"columns of the header")
            cells = {c: (row[c] or "").strip() for c in COLUMNS}
            for c in ID_COLUMNS:
                if not cells[c]:
                    raise _cell_error(path, line, c, "empty")
            ratings: dict[str, int] = {}
            for name in SUBSCALES:
                value = _parse_rating(cells[name])
                if isinstance(value, str):
                    raise _cell_error(path, line, name, f"rating {value}")
                ratings[name] = value
            choices: dict[tuple[str, str], str] = {}
            for pair in PAIRS:
                column = pair_column(pair)
                problem = _choice_problem(pair, cells[column])
                if problem:
                    raise _cell_error(path, line, column, f"choice {problem}")
                choices[pair] = cells[column]
            key = (cells["subject"], cells["task"])
            if key in seen:
                raise _cell_error(path, line, "subject, task", f"subject {key[0]!r}, task "
                                  f"{key[1]!r} already on line {seen[key]}")
            seen[key] = line
            responses.append(Response(key[0], key[1], ratings, choices))
    if not responses:
        raise ValueError(f"{path}: no responses (only a header)")
    return responses


def write_responses(responses: Sequence[Response], path: str | os.PathLike[str]) -> Path:
    """Write ``responses`` as a responses CSV (columns in :data:`COLUMNS` order), atomically;
    :func:`read_responses` reads it back."""
    rows = [{"subject": r.subject, "task": r.task, **r.ratings,
             **{pair_column(p): c for p, c in r.choices.items()}} for r in responses]
    return write_csv(path, rows)


def _tasks(responses: Sequence[Response]) -> list[str]:
    """The tasks in order of first appearance; a repeated (subject, task) is a
    ``ValueError``."""
    seen: set[tuple[str, str]] = set()
    for r in responses:
        if (r.subject, r.task) in seen:
            raise ValueError(f"subject {r.subject!r}, task {r.task!r} occurs twice")
        seen.add((r.subject, r.task))
    if not responses:
        raise ValueError("no responses")
    return list(dict.fromkeys(r.task for r in responses))


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard deviation (ddof=1; 0.0 for a single value)."""
    x = np.asarray(values, dtype=float)
    return float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0


def summarize(responses: Sequence[Response],
              thesis: Mapping[str, ThesisScore] | None = None) -> list[dict[str, object]]:
    """Per-task summary over subjects: mean and std of each sub-scale's raw and adjusted
    rating, of the raw TLX and of the overall weighted score, beside the thesis' overall
    score (4.7.4).

    Parameters
    ----------
    responses : sequence of Response
        One per (subject, task).
    thesis : mapping of str to ThesisScore, optional
        Task name -> the thesis' overall score; default :data:`THESIS_OVERALL`. A task not in
        it gets empty ``thesis_*`` cells.

    Returns
    -------
    list of dict
        One row per task (order of first appearance): ``task``, ``thesis_task``,
        ``n_subjects``, ``<sub-scale>_raw_mean``/``_std``, ``<sub-scale>_adjusted_mean``/
        ``_std``, ``raw_tlx_mean``/``_std``, ``weighted_mean``/``_std``,
        ``thesis_weighted_mean``/``_std``. Std is over subjects with ddof=1 (0 for one
        subject).
    """
    thesis = THESIS_OVERALL if thesis is None else thesis
    rows: list[dict[str, object]] = []
    for task in _tasks(responses):
        group = [r for r in responses if r.task == task]
        ref = thesis.get(task)
        row: dict[str, object] = {"task": task, "thesis_task": ref.label if ref else "",
                                  "n_subjects": len(group)}
        for name in SUBSCALES:
            row[f"{name}_raw_mean"], row[f"{name}_raw_std"] = _mean_std(
                [r.ratings[name] for r in group])
            row[f"{name}_adjusted_mean"], row[f"{name}_adjusted_std"] = _mean_std(
                [r.adjusted[name] for r in group])
        row["raw_tlx_mean"], row["raw_tlx_std"] = _mean_std([r.raw_tlx for r in group])
        row["weighted_mean"], row["weighted_std"] = _mean_std(
            [r.weighted_score for r in group])
        row["thesis_weighted_mean"] = ref.mean if ref else ""
        row["thesis_weighted_std"] = ref.std if ref else ""
        rows.append(row)
    return rows


def _pm(mean: object, std: object) -> str:
    """``mean +- std`` with two decimals, or an empty cell."""
    if mean == "":
        return ""
    return f"{mean:.2f} ± {std:.2f}"


def summary_markdown(rows: Sequence[Mapping[str, object]]) -> str:
    """The :func:`summarize` rows as two Markdown tables: the overall scores beside the
    thesis', and each sub-scale's raw and adjusted rating per task (Fig. 4.29's numbers)."""
    overall = markdown_table(
        ["task", "thesis task", "subjects", "raw TLX", "weighted TLX", "thesis weighted TLX"],
        [[r["task"], r["thesis_task"], r["n_subjects"], _pm(r["raw_tlx_mean"], r["raw_tlx_std"]),
          _pm(r["weighted_mean"], r["weighted_std"]),
          _pm(r["thesis_weighted_mean"], r["thesis_weighted_std"])] for r in rows])
    header = ["sub-scale"] + [f"{r['task']} {kind}" for r in rows for kind in ("raw",
                                                                               "adjusted")]
    per_scale = markdown_table(header, [
        [DISPLAY_NAMES[name]] + [_pm(r[f"{name}_{kind}_mean"], r[f"{name}_{kind}_std"])
                                 for r in rows for kind in ("raw", "adjusted")]
        for name in SUBSCALES])
    return ("NASA-TLX overall scores (mean ± std over subjects; thesis 4.7.4)\n\n" + overall
            + "\n\nSub-scale ratings (Fig. 4.29: raw upper row, adjusted lower row)\n\n"
            + per_scale + "\n")


def box_plot(responses: Sequence[Response], path: str | os.PathLike[str]) -> Figure:
    """Fig. 4.29: box plots of the sub-scales, one panel per sub-scale and one box per task;
    upper row raw ratings, lower row adjusted ratings. Written as an image (format from
    ``path``'s suffix) atomically.

    Parameters
    ----------
    responses : sequence of Response
        One per (subject, task).
    path : str or path-like
        The image file, e.g. ``fig_4_29.png``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (Agg canvas, outside pyplot's state): 2 rows x 6 axes.
    """
    tasks = _tasks(responses)
    fig = Figure(figsize=(2.3 * len(SUBSCALES), 6.4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(SUBSCALES), sharey="row", squeeze=False)
    colours = [f"C{k}" for k in range(len(tasks))]
    for row, (kind, label) in enumerate((("raw", "raw TLX rating"),
                                         ("adjusted", "adjusted TLX rating"))):
        for col, name in enumerate(SUBSCALES):
            ax = axes[row, col]
            data = [[r.ratings[name] if kind == "raw" else r.adjusted[name]
                     for r in responses if r.task == task] for task in tasks]
            boxes = ax.boxplot(data, tick_labels=tasks, patch_artist=True, widths=0.6,
                               medianprops={"color": "black"})
            for patch, colour in zip(boxes["boxes"], colours, strict=True):
                patch.set_facecolor(colour)
                patch.set_alpha(0.6)
            ax.tick_params(axis="x", labelrotation=45, labelsize=7)
            ax.grid(axis="y", alpha=0.3)
            if row == 0:
                ax.set_title(DISPLAY_NAMES[name], fontsize=9)
            if col == 0:
                ax.set_ylabel(label)
    axes[0, 0].set_ylim(RATING_MIN - 2, RATING_MAX + 2)
    top = RATING_MAX * (len(SUBSCALES) - 1) / N_PAIRS  # largest adjusted: weight 5 of 15
    axes[1, 0].set_ylim(-0.02 * top, 1.02 * top)
    fig.suptitle(f"NASA-TLX sub-scales, {len({r.subject for r in responses})} subjects "
                 "(Fig. 4.29)", fontsize=10)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    return fig


FIGURE = "fig_4_29.png"
SUMMARY_CSV = "nasa_tlx_summary.csv"
SUMMARY_MD = "nasa_tlx.md"


def csv_format_help() -> str:
    """The responses CSV format for ``--help``, listing the columns from :data:`COLUMNS`."""
    pairs = textwrap.fill(", ".join(pair_column(p) for p in PAIRS) + ":", width=92,
                          initial_indent="  ", subsequent_indent="  ")
    thesis = textwrap.fill(
        "Task names with the thesis' overall weighted scores: " + "; ".join(
            f"{k} = {v.label}, {v.mean:.2f} ± {v.std:.2f}" for k, v in THESIS_OVERALL.items())
        + ".", width=92)
    return ("responses CSV: a header line, then one row per (subject, task) with the columns\n"
            f"  {', '.join(ID_COLUMNS)}: labels (a subject+task pair occurs once);\n"
            f"  {', '.join(SUBSCALES)}: ratings {RATING_MIN}-{RATING_MAX} in steps of "
            f"{RATING_STEP};\n{pairs}\n"
            "    the 15 pairwise choices, each the chosen sub-scale's name (a or b of a_vs_b).\n"
            + thesis)


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``scripts/nasa_tlx.py`` beside ``--out``; appends the responses CSV
    format to the parser's epilog."""
    parser.add_argument("--responses", type=Path, required=True,
                        help="the responses CSV (format below)")
    parser.epilog = "\n\n".join(p for p in (parser.epilog, csv_format_help()) if p)
    return parser


def nasa_tlx(args: argparse.Namespace) -> RunOutputs:
    """Read ``args.responses``, write Fig. 4.29 into ``args.out`` and return the summary
    table (``nasa_tlx_summary.csv``), its Markdown (``nasa_tlx.md``) and the run record's
    entries (the responses file's SHA-256, its row count and tasks)."""
    responses = read_responses(args.responses)
    rows = summarize(responses)
    box_plot(responses, Path(args.out) / FIGURE)
    text = summary_markdown(rows)
    digest = hashlib.sha256(Path(args.responses).read_bytes()).hexdigest()
    return RunOutputs(tables={SUMMARY_CSV: rows}, texts={SUMMARY_MD: text}, printed=text,
                      record={"responses_sha256": digest, "n_responses": len(responses),
                              "tasks": [r["task"] for r in rows], "figure": FIGURE})
