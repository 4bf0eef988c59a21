"""Statistical validation of the recorded signals (thesis 2.6) and their figures (Figs.
2.21-2.23), on the synthetic default or on a real dataset description.

For the P300 (data=synthetic_p300 by default) the latency of the highest peak 250-500 ms
after each target flash at Pz (Table 2.6); for the SSVEP (synthetic_ssvep) the highest PSD
peak in 6.5-7.5 Hz of the 7 Hz trials at O1 (Table 2.9). As in 2.6, the population mean is
taken over all trials of all subjects and the sample is the first trials of the first
subject (6 P300 trials, 5 SSVEP trials); Tables 2.7 and 2.8 are the one-sample t-tests.
Display epochs use zero-phase filters so that latencies are not shifted by the filter.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from hydra.utils import instantiate

from bcirun.cli import RunOutputs
from bcirun.config import compose_run_config
from bcirun.tables import markdown_table
from eegnets.epochs import Paradigm, SubjectEpochs, load_subject_epochs
from eegnets.figures import plot_percent_erd, plot_psd, plot_trials_and_average
from eegnets.stats import TTestResult, one_sample_ttest, peak_amplitude_db, peak_latency_s

DEFAULT_OUT = "outputs/signal_validation"
THESIS = {"p300": {"sample_mean": 367.33, "population_mean": 360.0, "sd_sample": 14.66,
                   "t_stat": 1.22, "p_value": 0.2752},
          "ssvep": {"sample_mean": 9.28, "population_mean": 9.2, "sd_sample": 1.30,
                    "t_stat": 0.13, "p_value": 0.89}}


def _epochs(data: str, subjects: Sequence[int], overrides: list[str]) -> list[SubjectEpochs]:
    cfg = compose_run_config([f"data={data}", "data.paradigm.band.causal=false", *overrides],
                             tempfile.mkdtemp())
    source, paradigm = instantiate(cfg.data.source), Paradigm.from_config(cfg.data.paradigm)
    return [load_subject_epochs(source, s, paradigm) for s in subjects]


def _times(e: SubjectEpochs, tmin_s: float) -> np.ndarray:
    return tmin_s + np.arange(e.X.shape[-1]) / e.sfreq


def _row(name: str, r: TTestResult, unit: str) -> dict:
    ref = THESIS[name]
    return {"signal": name, "unit": unit, "sample_mean": round(r.sample_mean, 3),
            "population_mean": round(r.population_mean, 3), "sd_sample": round(r.sd_sample, 3),
            "t_stat": round(r.t_stat, 3), "p_value": round(r.p_value, 4),
            "result": "Significant" if r.significant else "Not Significant",
            **{f"thesis_{k}": v for k, v in ref.items()}}


def ttest_markdown(rows: Sequence[dict]) -> str:
    """Tables 2.7 and 2.8 as Markdown: each of our values with the thesis' in brackets."""
    keys = ("sample_mean", "population_mean", "sd_sample", "t_stat", "p_value")
    return markdown_table(
        ["signal", "sample mean", "population mean", "SD", "t", "p", "result"],
        [[f"{r['signal']} ({r['unit']})", *[f"{r[k]} ({r[f'thesis_{k}']})" for k in keys],
          r["result"]] for r in rows])


def signal_validation(subjects: Sequence[int], out: Path) -> RunOutputs:
    """Tables 2.6-2.9 from ``subjects`` of the synthetic P300, SSVEP and MI descriptions;
    the figures (Figs. 2.21-2.23) are written into ``out``.

    Parameters
    ----------
    subjects : sequence of int
        Subjects pooled for the population means; the first one gives the sample.
    out : Path
        Folder of the figures.

    Returns
    -------
    RunOutputs
        ``tables_2_7_2_8.csv``, ``table_2_6_latencies.csv``, ``table_2_9_amplitudes.csv``
        and ``tables_2_7_2_8.md``, also printed.
    """
    p300 = _epochs("synthetic_p300", subjects, ["data.paradigm.tmin_s=-0.2",
                                                "data.paradigm.tmax_s=0.8"])
    t = _times(p300[0], -0.2)
    pz = p300[0].ch_names.index("Pz")
    targets = [e.X[e.y == 1, pz] * 1e6 for e in p300]
    latencies_ms = [1e3 * peak_latency_s(x, t) for x in targets]
    p300_test = one_sample_ttest(latencies_ms[0][:6], float(np.concatenate(latencies_ms).mean()))
    plot_trials_and_average(targets[0], t, "P300 at Pz, target flashes (cf. Fig. 2.21)",
                            out / "fig_2_21_p300.png")

    ssvep = _epochs("synthetic_ssvep", subjects, [])
    o1 = ssvep[0].ch_names.index("O1")
    seven = ssvep[0].class_names.index("7Hz")
    amps_db = [peak_amplitude_db(e.X[e.y == seven, o1], e.sfreq, (6.5, 7.5)) for e in ssvep]
    ssvep_test = one_sample_ttest(amps_db[0][:5], float(np.concatenate(amps_db).mean()))
    plot_psd([ssvep[0].X[ssvep[0].y == k, o1] for k in range(len(ssvep[0].class_names))],
             ssvep[0].sfreq, ssvep[0].class_names, "SSVEP at O1 (cf. Fig. 2.22)",
             out / "fig_2_22_ssvep_psd.png")

    mi = _epochs("synthetic_mi", subjects[:1], [
        "data.paradigm.tmin_s=-3.0", "data.paradigm.tmax_s=6.0",
        "data.paradigm.band.l_freq=4.0", "data.paradigm.band.h_freq=30.0"])[0]
    c3 = mi.ch_names.index("C3")
    plot_percent_erd(mi.X[mi.y == mi.class_names.index("right"), c3], _times(mi, -3.0),
                     mi.sfreq, (-2.5, -0.5), "C3, right-hand imagery (cf. Fig. 2.23)",
                     out / "fig_2_23_erd.png")

    rows = [_row("p300", p300_test, "ms"), _row("ssvep", ssvep_test, "dB")]
    md = ttest_markdown(rows)
    return RunOutputs(
        tables={"tables_2_7_2_8.csv": rows,
                "table_2_6_latencies.csv": [{"trial": i + 1, "latency_ms": float(v)}
                                            for i, v in enumerate(latencies_ms[0][:6])],
                "table_2_9_amplitudes.csv": [{"trial": i + 1, "amplitude_db": float(v)}
                                             for i, v in enumerate(amps_db[0][:5])]},
        texts={"tables_2_7_2_8.md": md + "\n"},
        printed="Tables 2.7 (P300 latency, ms) and 2.8 (SSVEP 7 Hz peak, dB): ours | thesis\n\n"
                + md)
