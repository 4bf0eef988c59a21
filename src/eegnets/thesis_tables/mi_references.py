"""The thesis' CSP + CNN against the reference decoders (CSP + LDA, the Riemannian tangent
space of pyRiemann, braindecode ShallowFBCSPNet where installed) on the same folds of one MI
dataset, with the per-subject difference in accuracy.

Every row is trained and tested on the same subjects, protocol, folds and seeds
(:func:`eegnets.tables.run_rows`); ``variants`` add CSP + CNN rows with extra Hydra
overrides (the small-data options of ``eegnets.small_data``), on the same folds, and
``align_references`` adds CSP + LDA and tangent-space rows on session-aligned epochs (the
same ``small_data.align_epochs`` as ``model.align``), so that an aligned CSP + CNN meets
references given the same pre-step. The
difference is CA(CSP + CNN) - CA(reference) in percentage points of the per-subject means:
mean ± std over subjects, range, wins/losses and a two-sided Wilcoxon signed-rank p over
subjects, against every reference and against the best one (highest mean CA). CSP + CNN
keeps the thesis' "no MI" rejection (4.3.1.3: a rejected trial is an error), which the
references do not have; ``data.reject_threshold=null`` compares plain argmax decisions.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.stats import wilcoxon

from bcirun.cli import RunOutputs
from eegnets.reference import csp_lda, riemann
from eegnets.tables import METRICS, Row, comparison_table, reference_rows, run_rows, subject_means

DEFAULT_OUT = "outputs/bench_mi_references"
CSP_LDA = Row("MI", "CSP + LDA (reference)", {}, make=lambda e: csp_lda())
BEST = "best reference"
ALIGN_LABELS = {"euclidean": "EA", "riemann": "RA"}


def aligned_references(methods: Sequence[str]) -> list[Row]:
    """CSP + LDA and the pyRiemann tangent space on epochs aligned per session by each
    ``model.align`` method (EA: Euclidean alignment, RA: Riemannian re-centring)."""
    unknown = [m for m in methods if m not in ALIGN_LABELS]
    if unknown:
        raise ValueError(f"--align-references takes {sorted(ALIGN_LABELS)}, got {unknown}")
    return [row for m in methods for row in (
        Row("MI", f"CSP + LDA + {ALIGN_LABELS[m]} (reference)", {}, make=CSP_LDA.make,
            align=m),
        Row("MI", f"Riemann + {ALIGN_LABELS[m]} (pyRiemann, reference)", {},
            make=riemann("MI"), align=m))]


def window_overrides(tmin_s: float | None, tmax_s: float | None) -> list[str]:
    """Hydra overrides of the epoch window after the cue (``None``: the paradigm's)."""
    return [*([f"data.paradigm.tmin_s={tmin_s}"] if tmin_s is not None else []),
            *([f"data.paradigm.tmax_s={tmax_s}"] if tmax_s is not None else [])]


def _split_overrides(text: str) -> list[str]:
    """``"a=1,b=[2,3]"`` -> ``["a=1", "b=[2,3]"]``: commas inside brackets stay (a Hydra
    list value)."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += (ch in "[{(") - (ch in "]})")
        if ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return [p for p in (*parts, text[start:]) if p]


def parse_variants(items: Sequence[str]) -> dict[str, list[str]]:
    """``["EA=model.align=euclidean", "wd=model.tune_weight_decay=[0.01,0.1],runs=5"]`` ->
    ``{"CSP + CNN, EA": [...], ...}``: a name, ``=``, comma-separated Hydra overrides (a
    bracketed list value keeps its commas)."""
    out = {}
    for item in items:
        name, sep, rest = item.partition("=")
        if not sep or not name or "=" not in rest:
            raise ValueError(f"--variant must be NAME=KEY=VALUE[,KEY=VALUE...], got {item!r}")
        out[f"CSP + CNN, {name}"] = _split_overrides(rest)
    return out


def paired_difference(d: np.ndarray) -> dict:
    """Per-subject CA differences ``d`` (pp) summarised: mean, std, wins, losses, the
    two-sided Wilcoxon signed-rank p (1 where every difference is 0) and the differences in
    subject order (``per_subject``)."""
    p = wilcoxon(d).pvalue if np.count_nonzero(d) else 1.0
    return {"ca_diff_pp": float(d.mean()), "ca_diff_std": float(d.std()),
            "wins": int((d > 0).sum()), "losses": int((d < 0).sum()), "wilcoxon_p": float(p),
            "per_subject": " ".join(f"{v:+.1f}" for v in d)}


def differences(results: Sequence[dict], ours: str, references: Sequence[str]) -> list[dict]:
    """Per reference, and against the best reference (highest mean CA over subjects, named
    in ``best``): CA and kappa of ``ours`` minus the reference's over subject means, with
    the per-subject CA differences in subject order (``per_subject``)."""
    names = [ours, *references]
    ca, kappa = (subject_means(results, "MI", names, k) for k in ("ca", "kappa"))
    best = 1 + int(np.argmax(ca[:, 1:].mean(axis=0)))
    out = []
    for j, ref in [*enumerate(references, start=1), (best, BEST)]:
        d = ca[:, 0] - ca[:, j]
        summary = paired_difference(d)
        out.append({"ours": ours, "reference": ref, "best": names[best] if ref == BEST else "",
                    **{k: summary[k] for k in ("ca_diff_pp", "ca_diff_std")},
                    "ca_diff_min": float(d.min()), "ca_diff_max": float(d.max()),
                    **{k: summary[k] for k in ("wins", "losses")}, "n_subjects": len(d),
                    "wilcoxon_p": summary["wilcoxon_p"],
                    "kappa_diff": float((kappa[:, 0] - kappa[:, j]).mean()),
                    "per_subject": summary["per_subject"]})
    return out


def variant_differences(results: Sequence[dict], plain: str, variants: Sequence[str]
                        ) -> list[dict]:
    """Per variant: CA of the variant minus the plain recipe's, per subject, same folds."""
    out = []
    for v in variants:
        ca = subject_means(results, "MI", [v, plain], "ca")
        out.append({"variant": v, **paired_difference(ca[:, 0] - ca[:, 1])})
    return out


def mi_references(args: argparse.Namespace) -> RunOutputs:
    """Run the ``args.experiment`` decoder and every installed reference decoder on the same
    MI folds and compare them.

    Parameters
    ----------
    args : argparse.Namespace
        ``data`` (an MI data description), ``root`` (its ``data.root`` or ``None``),
        ``experiment``, ``subjects``, ``runs``, ``seed``, ``protocol`` (``None``: the data
        description's), ``tmin``/``tmax`` (the window after the cue in s, ``None``: the
        paradigm's), ``variant`` (``NAME=OVERRIDES`` items, :func:`parse_variants`),
        ``align_references`` (``model.align`` methods: aligned reference rows,
        :func:`aligned_references`), ``override`` (Hydra overrides of every row) and
        ``out``.

    Returns
    -------
    RunOutputs
        ``rows.csv``, ``differences.csv``, ``variants.csv`` and ``table.md``; printed: the
        table, one line per (CSP + CNN row, reference) with the per-subject differences, one
        per variant against the plain recipe, and the machine-readable
        ``diff <reference>: <mean> pp`` lines of the plain recipe.
    """
    public, notes = reference_rows(["MI"])
    references = (CSP_LDA, *public,
                  *aligned_references(getattr(args, "align_references", None) or []))
    runnable = [r for r in references if r.runnable]
    ours = Row("MI", "CSP + CNN", {}, experiment=args.experiment)
    variants = parse_variants(getattr(args, "variant", None) or [])
    window = window_overrides(getattr(args, "tmin", None), getattr(args, "tmax", None))
    overrides = [f"data={args.data}", f"runs={args.runs}",
                 f"data.subjects=[{','.join(map(str, args.subjects))}]",
                 *([f"data.root={args.root}"] if args.root else []),
                 *([f"data.split.protocol={args.protocol}"] if args.protocol else []),
                 *window, *args.override]
    results = run_rows([ours, *runnable], overrides, args.subjects, args.runs, args.seed,
                       args.out)
    for name, extra in variants.items():  # same folds: the split depends on seed and data only
        row = Row("MI", name, {}, experiment=args.experiment)
        results += run_rows([row], [*overrides, *extra], args.subjects, args.runs, args.seed,
                            Path(args.out) / f"variant_{len(results)}")
    variant_rows = [Row("MI", name, {}, experiment=args.experiment) for name in variants]
    _, md = comparison_table([ours, *variant_rows, *references], results, (*METRICS, "ct_s"))
    ref_names = [r.name for r in runnable]
    diffs = [d for name in [ours.name, *variants]
             for d in differences(results, name, ref_names)]
    vs_plain = variant_differences(results, ours.name, list(variants))
    window_text = (f", window {getattr(args, 'tmin', None) or 'paradigm'}-"
                   f"{getattr(args, 'tmax', None) or 'paradigm'} s")
    lines = [f"\n{args.data}, subjects {args.subjects}, {args.runs} runs, protocol "
             f"{args.protocol or 'of the data description'}{window_text}\n\n{md}"]
    lines += [f"note: {note}" for note in notes]
    lines += [f"{d['ours']} - {d['reference']}{' (' + d['best'] + ')' if d['best'] else ''}: "
              f"{d['ca_diff_pp']:+.2f} (±{d['ca_diff_std']:.2f}) "
              f"pp CA [{d['ca_diff_min']:+.1f}, {d['ca_diff_max']:+.1f}], kappa "
              f"{d['kappa_diff']:+.3f}, {d['wins']} wins / {d['losses']} losses over "
              f"{d['n_subjects']} subjects, Wilcoxon p = {d['wilcoxon_p']:.3f}; per subject "
              f"{d['per_subject']}" for d in diffs]
    lines += [f"{v['variant']} - {ours.name}: {v['ca_diff_pp']:+.2f} (±{v['ca_diff_std']:.2f}) "
              f"pp CA, {v['wins']} wins / {v['losses']} losses, Wilcoxon p = "
              f"{v['wilcoxon_p']:.3f}; per subject {v['per_subject']}" for v in vs_plain]
    lines += [f"diff {d['reference']}: {d['ca_diff_pp']:+.2f} pp" for d in diffs
              if d["ours"] == ours.name]
    return RunOutputs(tables={"rows.csv": results, "differences.csv": diffs,
                              **({"variants.csv": vs_plain} if vs_plain else {})},
                      texts={"table.md": md}, printed="\n".join(lines))
