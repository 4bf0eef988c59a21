"""Real recordings: dataset descriptions read tiny files the tests write in each dataset's
own layout (channel labels, annotation codes, file names) and turn them into epochs."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import mne
import numpy as np
import pytest
import scipy.io
from hydra.utils import instantiate

from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.recordings import RecordingFiles, standard_channel_names
from eegnets.synthetic import SyntheticMotorImagery

ROOT = Path(__file__).resolve().parents[2]
PHYSIONET_LABELS = {"Fz": "Fz..", "C3": "C3..", "C4": "C4..", "Cz": "Cz..", "P3": "P3..",
                    "P4": "P4..", "Pz": "Pz..", "O1": "O1..", "O2": "O2.."}
# PhysioNet codes of the thesis' classes per run type (dataset documentation)
PHYSIONET_CODES = {4: {"left": "T1", "right": "T2", "rest": "T0"},
                   6: {"feet": "T2", "rest": "T0"}}


def _synthetic_raw(classes: tuple[str, ...], sfreq: float, seed: int) -> mne.io.BaseRaw:
    gen = SyntheticMotorImagery(n_subjects=1, n_sessions=1, trials_per_session=18,
                                classes=classes, sfreq=sfreq, seed=seed)
    return gen.load(1)[0]


def _export(raw: mne.io.BaseRaw, path: Path, channels: dict[str, str],
            codes: dict[str, str]) -> None:
    raw = raw.copy().rename_channels(channels)
    keep = [i for i, d in enumerate(raw.annotations.description) if d in codes]
    ann = raw.annotations[keep]
    raw.set_annotations(mne.Annotations(ann.onset, ann.duration,
                                        [codes[d] for d in ann.description]))
    path.parent.mkdir(parents=True, exist_ok=True)
    mne.export.export_raw(path, raw, fmt="edf", overwrite=True, verbose="error")


@pytest.fixture(scope="module")
def physionet_root(tmp_path_factory) -> Path:
    """S001R04.edf (left/right/rest) and S001R06.edf (feet/rest) at 160 Hz, PhysioNet labels."""
    root = tmp_path_factory.mktemp("eegmmidb")
    for run, classes in ((4, ("left", "right", "rest")), (6, ("feet", "rest"))):
        _export(_synthetic_raw(classes, 160.0, run), root / "S001" / f"S001R{run:02d}.edf",
                PHYSIONET_LABELS, PHYSIONET_CODES[run])
    return root


def test_channel_labels_become_10_20_names():
    names = standard_channel_names(["Fc5.", "C3..", "Cz..", "Fpz.", "EEG-0", "EOG-left"],
                                   aliases={"EEG-0": "FC3"}, strip=".")
    assert names == {"Fc5.": "FC5", "C3..": "C3", "Cz..": "Cz", "Fpz.": "Fpz",
                     "EEG-0": "FC3", "EOG-left": "EOG-left"}


def test_physionet_description_reads_its_layout(physionet_root, compose_train):
    cfg = compose_train(["data=physionet_mi", f"data.root={physionet_root}",
                         "data.source.runs=[4,6]", "data.source.sessions=null"])
    source = instantiate(cfg.data.source)
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    raws = source.load(1)
    assert {"C3", "Cz", "Pz"} <= set(raws[0].ch_names)
    assert raws[0].info["sfreq"] == 160.0
    epochs = load_subject_epochs(source, 1, paradigm)
    assert epochs.X.shape[1:] == (6, paradigm.n_times)          # resampled to 200 Hz
    names = np.array(epochs.class_names)[epochs.y]
    # run 4: T1 -> left, T2 -> right; run 6: T2 -> feet; T0 (rest) ignored
    assert sorted(set(names[epochs.session == 1])) == ["left", "right"]
    assert set(names[epochs.session == 2]) == {"feet"}
    written = [mne.io.read_raw_edf(physionet_root / "S001" / f"S001R{r:02d}.edf",
                                   verbose="error").annotations.description for r in (4, 6)]
    assert len(epochs) == np.isin(written[0], ["T1", "T2"]).sum() + (written[1] == "T2").sum()


def test_physionet_without_resampling_names_the_rate(physionet_root, compose_train):
    cfg = compose_train(["data=physionet_mi", f"data.root={physionet_root}",
                         "data.source.runs=[4]", "data.paradigm.resample=false"])
    with pytest.raises(ValueError, match=r"S001R04.edf: sampling rate 160.0 Hz"):
        load_subject_epochs(instantiate(cfg.data.source), 1,
                            Paradigm.from_config(cfg.data.paradigm))


def test_event_code_without_class_is_an_error(physionet_root, compose_train):
    cfg = compose_train(["data=physionet_mi", f"data.root={physionet_root}",
                         "data.source.runs=[4]", "data.paradigm.ignore=[both_fists]"])
    with pytest.raises(ValueError, match=r"\['rest'\] have no class"):
        load_subject_epochs(instantiate(cfg.data.source), 1,
                            Paradigm.from_config(cfg.data.paradigm))


def test_missing_files_and_channels_are_named(physionet_root, tmp_path):
    source = RecordingFiles(physionet_root, "S{subject:03d}/S{subject:03d}R{run:02d}.edf",
                            runs=[4, 8], n_subjects=1)
    with pytest.raises(FileNotFoundError, match=r"S001R08.edf: no such file"):
        source.load(1)
    with pytest.raises(FileNotFoundError, match="data.root"):
        RecordingFiles(tmp_path / "nowhere", "x", runs=[1], n_subjects=1)
    typed = RecordingFiles(physionet_root, "S{subject:03d}/S{subject:03d}R{run:02d}.edf",
                           runs=[4], n_subjects=1, channel_types={"EOG-left": "eog"})
    with pytest.raises(ValueError, match=r"channel_types names channel\(s\) \['EOG-left'\]"):
        typed.load(1)


def test_bci_iv_2a_description_maps_channels_codes_and_true_labels(tmp_path, compose_train):
    """The 2a layout: EEG-* labels, EOG channels, cue codes 769-772 in the T session and 783
    plus a true_labels .mat file in the E session. (The files are EDF here: MNE reads GDF
    the same way, and nothing here writes GDF.)"""
    cfg = compose_train(["data=bnci2014_001", f"data.root={tmp_path}",
                         "data.source.pattern='A{subject:02d}{run}.edf'"])
    aliases = dict(cfg.data.source.channel_aliases)
    inverse = {v: k for k, v in aliases.items()}
    channels = {"Fz": inverse["Fz"], "C3": inverse["C3"], "C4": inverse["C4"],
                "Cz": inverse["Cz"], "P3": inverse["CP3"], "P4": inverse["CP4"],
                "Pz": inverse["Pz"], "O1": "EOG-left", "O2": "EOG-right"}
    _export(_synthetic_raw(("left", "right", "feet"), 250.0, 1), tmp_path / "A01T.edf",
            channels, {"left": "769", "right": "770", "feet": "771", "fixation": "768"})
    evaluation = _synthetic_raw(("left", "right", "feet"), 250.0, 2)
    truth = [a["description"] for a in evaluation.annotations if a["description"] != "fixation"]
    _export(evaluation, tmp_path / "A01E.edf", channels,
            {"left": "783", "right": "783", "feet": "783"})
    (tmp_path / "true_labels").mkdir()
    codes = {"left": 1, "right": 2, "feet": 3}
    scipy.io.savemat(tmp_path / "true_labels" / "A01E.mat",
                     {"classlabel": np.array([[codes[t]] for t in truth])})

    with pytest.raises(ValueError, match="channel_types names"):
        instantiate(cfg.data.source).load(1)   # the file has no EOG-central
    cfg.data.source.channel_types = {"EOG-left": "eog", "EOG-right": "eog"}
    source = instantiate(cfg.data.source)
    raws = source.load(1)
    assert "eog" in raws[0].get_channel_types() and "CP3" in raws[0].ch_names
    epochs = load_subject_epochs(source, 1, Paradigm.from_config(cfg.data.paradigm))
    names = np.array(epochs.class_names)[epochs.y]
    assert names[epochs.session == 2].tolist() == truth
    assert epochs.X.shape[1] == 6


@pytest.mark.slow
def test_train_py_on_physionet_layout(physionet_root, tmp_path):
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "data=physionet_mi",
         f"data.root={physionet_root}", "data.source.runs=[4,6]", "data.subjects=[1]",
         "data.split.protocol=kfold", "data.split.n_folds=3", "runs=1",
         "trainer.fast_dev_run=true", f"hydra.run.dir={out}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "physionet_mi" in (out / "results.md").read_text()


class _FakeMoabbDataset:
    """The part of the MOABB dataset API the source uses: subject_list, event_id, and
    get_data -> {subject: {session: {run: Raw with a stim channel}}}."""

    subject_list = [1, 2]
    event_id = {"left_hand": 1, "right_hand": 2}

    def get_data(self, subjects):
        out = {}
        for s in subjects:
            raw = _synthetic_raw(("left", "right"), 250.0, s)
            codes = {"left": 1, "right": 2}
            stim = np.zeros((1, raw.n_times))
            for a in raw.annotations:
                if a["description"] in codes:
                    stim[0, int(a["onset"] * 250.0)] = codes[a["description"]]
            info = mne.create_info(["STI"], 250.0, "stim")
            raw = raw.set_annotations(None).add_channels(
                [mne.io.RawArray(stim, info, verbose="error")], force_update_info=True)
            out[s] = {"0train": {"0": raw}, "1test": {"0": raw.copy()}}
        return out


def test_moabb_source_turns_stim_events_into_annotations(mi_paradigm):
    from eegnets.recordings import MoabbRecordings

    source = MoabbRecordings(_FakeMoabbDataset())
    raws = source.load(1)
    assert len(raws) == 2 and "STI" not in raws[0].ch_names
    assert set(raws[0].annotations.description) == {"left_hand", "right_hand"}
    paradigm = dataclasses.replace(mi_paradigm, classes=("left", "right"), resample=True,
                                   event_map={"left_hand": "left", "right_hand": "right"})
    epochs = load_subject_epochs(source, 1, paradigm)
    assert set(epochs.session.tolist()) == {1, 2}
    assert sorted(set(np.array(epochs.class_names)[epochs.y])) == ["left", "right"]
    with pytest.raises(ValueError, match="subject 9"):
        source.load(9)


def test_moabb_source_reports_a_failed_fetch():
    from eegnets.recordings import MoabbRecordings

    class Offline(_FakeMoabbDataset):
        def get_data(self, subjects):
            raise OSError("network unreachable")

    with pytest.raises(RuntimeError, match="could not load subject 1 of Offline"):
        MoabbRecordings(Offline()).load(1)


def test_moabb_description_composes(compose_train):
    cfg = compose_train(["data=moabb_mi"])
    paradigm = Paradigm.from_config(cfg.data.paradigm)
    assert paradigm.event_map["left_hand"] == "left" and "tongue" in paradigm.ignore
    assert cfg.data.source.dataset == "BNCI2014_001"
