"""The thesis' CSP + CNN against the public reference decoders (pyRiemann tangent space,
braindecode ShallowFBCSPNet) on the same folds of one MI dataset, with the per-subject
difference in accuracy.

Every row is trained and tested on the same subjects, protocol, folds and seeds
(:func:`eegnets.tables.run_rows`). The difference is CA(CSP + CNN) - CA(reference) in
percentage points of the per-subject means: mean ± std over subjects, range, wins/losses and
a two-sided Wilcoxon signed-rank p over subjects. CSP + CNN keeps the thesis' "no MI"
rejection (4.3.1.3: a rejected trial is an error), which the references do not have;
``data.reject_threshold=null`` compares plain argmax decisions.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
from scipy.stats import wilcoxon

from bcirun.cli import RunOutputs
from eegnets.tables import METRICS, Row, comparison_table, reference_rows, run_rows, subject_means

DEFAULT_OUT = "outputs/bench_mi_references"


def differences(results: Sequence[dict], ours: str, references: Sequence[str]) -> list[dict]:
    """Per reference: CA and kappa of ``ours`` minus the reference's, over subject means."""
    names = [ours, *references]
    ca, kappa = (subject_means(results, "MI", names, k) for k in ("ca", "kappa"))
    out = []
    for j, ref in enumerate(references, start=1):
        d = ca[:, 0] - ca[:, j]
        p = wilcoxon(d).pvalue if np.count_nonzero(d) else 1.0
        out.append({"reference": ref, "ca_diff_pp": float(d.mean()), "ca_diff_std": float(
            d.std()), "ca_diff_min": float(d.min()), "ca_diff_max": float(d.max()),
            "wins": int((d > 0).sum()), "losses": int((d < 0).sum()), "n_subjects": len(d),
            "wilcoxon_p": float(p), "kappa_diff": float((kappa[:, 0] - kappa[:, j]).mean())})
    return out


def mi_references(args: argparse.Namespace) -> RunOutputs:
    """Run the ``args.experiment`` decoder and every installed reference decoder on the same
    MI folds and compare them.

    Parameters
    ----------
    args : argparse.Namespace
        ``data`` (an MI data description), ``root`` (its ``data.root`` or ``None``),
        ``experiment``, ``subjects``, ``runs``, ``seed``, ``protocol`` (``None``: the data
        description's), ``override`` (Hydra overrides) and ``out``.

    Returns
    -------
    RunOutputs
        ``rows.csv``, ``differences.csv`` and ``table.md``; printed: the table, one line per
        reference and the machine-readable ``diff <reference>: <mean> pp`` lines.

    Raises
    ------
    SystemExit
        When no reference decoder is installed.
    """
    references, notes = reference_rows(["MI"])
    runnable = [r for r in references if r.runnable]
    if not runnable:
        raise SystemExit("no reference decoder installed: " + "; ".join(notes))
    ours = Row("MI", "CSP + CNN", {}, experiment=args.experiment)
    overrides = [f"data={args.data}", f"runs={args.runs}",
                 f"data.subjects=[{','.join(map(str, args.subjects))}]",
                 *([f"data.root={args.root}"] if args.root else []),
                 *([f"data.split.protocol={args.protocol}"] if args.protocol else []),
                 *args.override]
    results = run_rows([ours, *runnable], overrides, args.subjects, args.runs, args.seed,
                       args.out)
    _, md = comparison_table([ours, *references], results, (*METRICS, "ct_s"))
    diffs = differences(results, ours.name, [r.name for r in runnable])
    lines = [f"\n{args.data}, subjects {args.subjects}, {args.runs} runs, protocol "
             f"{args.protocol or 'of the data description'}\n\n{md}"]
    lines += [f"note: {note}" for note in notes]
    lines += [f"{ours.name} - {d['reference']}: {d['ca_diff_pp']:+.2f} (±{d['ca_diff_std']:.2f}) "
              f"pp CA [{d['ca_diff_min']:+.1f}, {d['ca_diff_max']:+.1f}], kappa "
              f"{d['kappa_diff']:+.3f}, {d['wins']} wins / {d['losses']} losses over "
              f"{d['n_subjects']} subjects, Wilcoxon p = {d['wilcoxon_p']:.3f}" for d in diffs]
    lines += [f"diff {d['reference']}: {d['ca_diff_pp']:+.2f} pp" for d in diffs]
    return RunOutputs(tables={"rows.csv": results, "differences.csv": diffs},
                      texts={"table.md": md}, printed="\n".join(lines))
