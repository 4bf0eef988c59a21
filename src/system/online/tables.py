"""Tables 4.6-4.8 from trial records (read back from the logs), the thesis' values beside.

* Table 4.6: success rate (target grasped, retakes allowed), steady-state error, settling
  time and peak overshoot of the end effector (4.7.4), per method;
* Table 4.7: the online protocol per subject: Acc_BCI (every BCI stage right at its first
  attempt) and Acc_Sys (every stage right at its first attempt, the target grasped);
* Table 4.8: per module of the proposed system: mean time of the trials that reached it,
  success rate among them, human involvement; the last row the whole trial.

Means of times and errors are over the trials where they exist (a trial that never settled
has no settling time; the count of those is given).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bcirun.tables import markdown_table
from system.online.records import HUMAN_STAGES, METHODS, STAGES, TrialRecord, mean_or_none

METHOD_NAMES = {"mi_errp": "MI+ErrP [34]", "ssvep_mi_p300": "SSVEP+MI+P300 [33]",
                "proposed": "Proposed Method"}
THESIS_4_6 = {  # Table 4.6: success %, steady-state error %, settling s, overshoot %
    "mi_errp": (85.6, 2.1, 31.0, 4.9),
    "ssvep_mi_p300": (90.2, 0.2, 24.0, 4.2),
    "proposed": (93.4, 0.05, 15.92, 0.0),
}
THESIS_4_7 = {  # Table 4.7: per subject (Acc_BCI, Acc_Sys) of Method 1, Method 2, Proposed
    1: ((79.16, 68.75), (89.58, 83.33), (85.41, 85.41)),
    2: ((85.41, 79.16), (81.25, 81.25), (91.66, 87.5)),
    3: ((83.33, 72.91), (85.41, 83.33), (87.50, 85.41)),
    4: ((85.41, 79.16), (87.50, 79.16), (91.66, 89.58)),
    5: ((85.41, 72.91), (83.33, 81.25), (93.75, 91.66)),
    6: ((87.50, 79.16), (75.00, 72.91), (95.83, 91.66)),
    7: ((79.16, 68.75), (62.50, 58.33), (85.41, 83.33)),
    8: ((83.33, 72.91), (81.25, 75.00), (89.58, 87.50)),
    9: ((75.00, 66.66), (72.91, 70.83), (83.33, 79.16)),
    10: ((81.25, 70.83), (85.41, 79.16), (93.75, 89.58)),
}
THESIS_4_7_AVG = ((82.50, 73.12), (80.41, 76.45), (89.79, 87.08))
THESIS_4_8 = {  # Table 4.8: mean time s, success %
    "localization": (7.18, 94.1), "selection": (2.85, 95.0),
    "positioning": (3.22, 99.8), "grasping": (2.64, 96.2), "overall": (15.92, 93.4),
}
STAGE_NAMES = {"localization": "Object Localization", "selection": "Object Selection",
               "positioning": "Automatic Positioning", "grasping": "Grasping"}
_METHOD_ORDER = ("mi_errp", "ssvep_mi_p300", "proposed")


def _pct(flags: Sequence[bool]) -> float | None:
    return float(100 * np.mean(flags)) if len(flags) else None


def _fmt(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def by_method(records: Sequence[TrialRecord]) -> dict[str, list[TrialRecord]]:
    """Records grouped by method, in the thesis' column order; an unknown method is an
    error naming it."""
    out: dict[str, list[TrialRecord]] = {}
    for r in records:
        if r.method not in METHODS:
            raise ValueError(f"record of subject {r.subject} trial {r.trial}: unknown method "
                             f"{r.method!r} (expected one of {METHODS})")
        out.setdefault(r.method, []).append(r)
    return {m: out[m] for m in _METHOD_ORDER if m in out}


def table_4_6(records: Sequence[TrialRecord]) -> list[dict]:
    """Table 4.6's rows, ours and the thesis', one per method."""
    rows = []
    for method, recs in by_method(records).items():
        thesis = THESIS_4_6[method]
        rows.append({
            "method": method, "trials": len(recs),
            "success_pct": _pct([r.success for r in recs]), "thesis_success_pct": thesis[0],
            "sse_pct": mean_or_none([r.sse_pct for r in recs]), "thesis_sse_pct": thesis[1],
            "settling_s": mean_or_none([r.settling_s for r in recs]),
            "thesis_settling_s": thesis[2],
            "never_settled": sum(r.settling_s is None for r in recs),
            "overshoot_pct": mean_or_none([r.overshoot_pct for r in recs]),
            "thesis_overshoot_pct": thesis[3],
        })
    return rows


def table_4_7(records: Sequence[TrialRecord]) -> list[dict]:
    """Table 4.7's rows: per subject and method Acc_BCI and Acc_Sys (%), then the average
    over subjects; the thesis' values beside (its subjects S1-S10)."""
    groups = by_method(records)
    subjects = sorted({r.subject for r in records})
    rows = []
    for subject in [*subjects, "avg"]:
        row: dict = {"subject": subject}
        for method, recs in groups.items():
            k = _METHOD_ORDER.index(method)
            if subject == "avg":
                per = [[r for r in recs if r.subject == s] for s in subjects]
                bci = mean_or_none([_pct([r.bci_correct for r in p]) for p in per if p])
                sys = mean_or_none([_pct([r.online_success for r in p]) for p in per if p])
                thesis = THESIS_4_7_AVG[k]
            else:
                mine = [r for r in recs if r.subject == subject]
                bci = _pct([r.bci_correct for r in mine])
                sys = _pct([r.online_success for r in mine])
                thesis = THESIS_4_7.get(subject, ((None, None),) * 3)[k]
            row.update({f"{method}_acc_bci": bci, f"{method}_acc_sys": sys,
                        f"{method}_thesis_acc_bci": thesis[0],
                        f"{method}_thesis_acc_sys": thesis[1]})
        rows.append(row)
    return rows


def table_4_8(records: Sequence[TrialRecord]) -> list[dict]:
    """Table 4.8's rows for the proposed system's trials."""
    recs = [r for r in records if r.method == "proposed"]
    rows = []
    for stage in STAGES:
        reached = [r.stages[stage] for r in recs if stage in r.stages]
        thesis = THESIS_4_8[stage]
        rows.append({"module": stage, "trials": len(reached),
                     "time_s": mean_or_none([s.time_s for s in reached]),
                     "thesis_time_s": thesis[0],
                     "success_pct": _pct([s.success for s in reached]),
                     "thesis_success_pct": thesis[1],
                     "human_involvement": "Yes" if stage in HUMAN_STAGES else "No"})
    thesis = THESIS_4_8["overall"]
    rows.append({"module": "overall", "trials": len(recs),
                 "time_s": mean_or_none([r.total_s for r in recs]), "thesis_time_s": thesis[0],
                 "success_pct": _pct([r.success for r in recs]), "thesis_success_pct": thesis[1],
                 "human_involvement": "-"})
    return rows


def failure_counts(records: Sequence[TrialRecord]) -> list[dict]:
    """How many trials of each method failed for each reason."""
    counts: dict[tuple[str, str], int] = {}
    for r in records:
        if not r.success:
            key = (r.method, r.reason or "failed")
            counts[key] = counts.get(key, 0) + 1
    return [{"method": m, "reason": why, "trials": n} for (m, why), n in sorted(counts.items())]


def markdown(records: Sequence[TrialRecord]) -> str:
    """All three tables and the failure reasons as Markdown, ours beside the thesis'."""
    t6, t7, t8 = table_4_6(records), table_4_7(records), table_4_8(records)
    parts = ["**Table 4.6** (ours / thesis; retakes allowed)", markdown_table(
        ["Metric", *(f"{METHOD_NAMES[r['method']]} (n={r['trials']})" for r in t6)],
        [[name, *(f"{_fmt(r[key])} / {r['thesis_' + key]}" for r in t6)]
         for name, key in (("Success rate (%)", "success_pct"),
                           ("Steady state error (%)", "sse_pct"),
                           ("Settling Time (s)", "settling_s"),
                           ("Peak Overshoot (%)", "overshoot_pct"))])]
    methods = [m for m in _METHOD_ORDER if any(f"{m}_acc_bci" in r for r in t7)]
    parts += ["**Table 4.7** (online protocol; ours / thesis, %)", markdown_table(
        ["Sub", *(f"{METHOD_NAMES[m]} {a}" for m in methods for a in ("Acc_BCI", "Acc_Sys"))],
        [[("Avg" if r["subject"] == "avg" else f"S{r['subject']}"),
          *(f"{_fmt(r[f'{m}_{a}'])} / {_fmt(r[f'{m}_thesis_{a}'])}"
            for m in methods for a in ("acc_bci", "acc_sys"))] for r in t7])]
    if any(r["trials"] for r in t8):
        parts += ["**Table 4.8** (proposed system; ours / thesis)", markdown_table(
            ["Module", "Trials", "Average Execution Time (s)", "Average Success Rate (%)",
             "Human Involvement"],
            [[STAGE_NAMES.get(r["module"], "Overall System Performance"), r["trials"],
              f"{_fmt(r['time_s'])} / {r['thesis_time_s']}",
              f"{_fmt(r['success_pct'], 1)} / {r['thesis_success_pct']}",
              r["human_involvement"]] for r in t8])]
    fails = failure_counts(records)
    if fails:
        parts += ["**Failures**", markdown_table(
            ["Method", "Reason", "Trials"], [[f["method"], f["reason"], f["trials"]]
                                             for f in fails])]
    return "\n\n".join(parts) + "\n"
