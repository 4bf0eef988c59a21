"""Full online trials: single-process on a tiny scene, and the simulated user over LSL
into the decoders, with a 2 s drop-out and a stream that never returns."""

from __future__ import annotations

import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest

from system.grasping.perception import SimulatorTruth
from system.grasping.predictors import GroundTruthRectangles
from system.grasping.scene import generated_scene
from system.online.decoding import WindowDecoder
from system.online.records import STAGES, read_log
from system.online.runner import SubjectKit
from system.online.session import OnlineSettings, StreamInterrupted, run_online_trial
from system.online.tables import table_4_8
from system.online.user import UserModel

ROOT = Path(__file__).resolve().parents[2]


def _train(out: Path, experiment: str) -> Path:
    cmd = [sys.executable, "train.py", f"experiment={experiment}", "data.subjects=[1]",
           "data.source.n_subjects=1", "data.source.n_sessions=2", "trainer.max_epochs=8",
           f"hydra.run.dir={out}"]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=600)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("online_decoders")
    return _train(base / "mi", "mi_online"), _train(base / "p300", "p300_online")


@pytest.fixture(scope="module")
def kit(runs) -> SubjectKit:
    return SubjectKit(1, *runs, OnlineSettings(max_windows=6), UserModel(), seed=0)


def test_decoder_refuses_a_stream_without_its_channels(kit):
    mi, _ = kit.decoders()
    with pytest.raises(ValueError, match="not in the stream"):
        WindowDecoder(mi.decoder, ["Fz", "Cz"], kit.sfreq)
    with pytest.raises(ValueError, match="Hz"):
        WindowDecoder(mi.decoder, kit.ch_names, 250.0)
    with pytest.raises(FileNotFoundError, match="train.py"):
        WindowDecoder.from_checkpoint("/nonexistent.ckpt", kit.ch_names, kit.sfreq)


def test_single_process_trial_writes_a_log_that_reproduces_its_record(kit, tmp_path):
    from system.online.direct import DirectLink
    scene = generated_scene("single", "cube", 0, key=(1, 0))
    views = []
    try:
        mi, p300 = kit.decoders()
        record, log, machine = run_online_trial(
            scene, DirectLink(kit.user, scene.target), mi, p300, SimulatorTruth(),
            GroundTruthRectangles(), subject=1, trial=0, settings=kit.settings,
            rng=np.random.default_rng(0), on_view=views.append)
    finally:
        scene.close()
    kinds = [e["kind"] for e in log.events]
    assert kinds[0] == "trial_start" and kinds[-1] == "trial_end"
    assert "decoded" in kinds and "cue" in kinds
    assert list(record.stages)[:1] == ["localization"]
    assert set(record.stages) <= set(STAGES)
    assert record.windows >= 2 and 0 <= record.windows_correct <= record.windows
    assert record.total_s >= sum(s.time_s for s in record.stages.values()) - 1e-6
    assert record.success == (record.reason is None)
    assert set(machine) == {"decoding", "detection", "grasp network", "kinematics"}
    assert views and views[-1]["phase"] == "done"
    events, back = read_log(log.write(tmp_path / "trial.jsonl"))
    assert back == record and len(events) == len(log.events)
    assert table_4_8([back]) == table_4_8([record])


def _lsl(kit: SubjectKit, target: int):
    from system.online.streamed import StreamedLink, UserStreamer
    tag = uuid.uuid4().hex[:8]
    names = (f"eeg-{tag}", f"req-{tag}", f"ans-{tag}")
    user = UserStreamer(kit.user, target, *names).start()
    link = StreamedLink(*names, kit.ch_names, kit.sfreq, gap_s=0.5, give_up_s=3.0)
    return user, link


def test_lsl_loopback_into_the_decoders_and_a_2_s_drop_out(kit):
    user, link = _lsl(kit, target=7)
    try:
        mi, _ = kit.decoders()
        window_s = mi.window_s
        view = {"visible": {7: True}, "q": [0.0] * 6, "aim": [0.0] * 6, "selected": 1}
        block, intent = link.locating(view, window_s, window_s)
        assert block.shape == (len(kit.ch_names), round(window_s * kit.sfreq))
        assert intent == "rest"
        assert np.all(np.isfinite(block)) and 1e-7 < block.std() < 1e-3  # volts, EEG-sized
        onset = mi.n_seen
        mi.feed(block)
        assert mi.decide([onset])[0].label in mi.class_names + ["unsure"]
        user.outlet.pause(2.0)  # the radio link drops for 2 s
        with pytest.raises(StreamInterrupted) as gap:
            link.locating(view, window_s, window_s)
        assert not gap.value.lost
        block, _ = link.locating(view, 1.0, 1.0)  # the data is back
        assert block.shape[1] == int(kit.sfreq)
    finally:
        link.close()
        user.close()


def test_a_stream_that_never_returns_is_lost(kit):
    user, link = _lsl(kit, target=7)
    try:
        link.idle(0.2)
        user.outlet.pause(30.0)
        with pytest.raises(StreamInterrupted) as gap:
            link.idle(2.0)
        if not gap.value.lost:  # the pause was noticed first: the next read gives up
            with pytest.raises(StreamInterrupted) as gap:
                link.idle(2.0)
        assert gap.value.lost
    finally:
        link.close()
        user.close()


def test_user_in_its_own_process_streams_over_lsl(runs, kit):
    from system.online.processes import start_user_process
    from system.online.streamed import StreamedLink
    with start_user_process(*runs, subject=1, seed=0, target_body=7) as user:
        n = user.names
        link = StreamedLink(n.eeg, n.requests, n.answers, kit.ch_names, kit.sfreq,
                            timeout_s=120.0)
        try:
            view = {"visible": {7: False}, "q": [0.0] * 6, "aim": [0.5, 0, 0, 0, 0, 0],
                    "selected": 1}
            block, intent = link.locating(view, 1.0, 1.0)
        finally:
            link.close()
    assert intent in ("left", "rest")  # pan left is needed (rest if inattentive)
    assert block.shape == (len(kit.ch_names), int(kit.sfreq)) and np.isfinite(block).all()
    assert not user.process.is_alive()


def test_online_tables_from_logs_equal_the_run(runs, tmp_path):
    import argparse

    from system.online.experiment import online_tables
    args = argparse.Namespace(
        mi_run=runs[0], p300_run=runs[1], subjects=[1], trials=1,
        methods=["proposed", "mi_errp", "ssvep_mi_p300"], layouts=["single"],
        inattention=0.05, detector=None, oognet=None, from_logs=None, seed=0, out=tmp_path)
    outputs = online_tables(args)
    assert len(list((tmp_path / "logs").glob("*/*.jsonl"))) == 3
    again = online_tables(argparse.Namespace(**{**vars(args), "from_logs": tmp_path}))
    assert again.tables == outputs.tables and again.printed == outputs.printed
    methods = [r["method"] for r in outputs.tables["table_4_6.csv"]]
    assert methods == ["mi_errp", "ssvep_mi_p300", "proposed"]
    assert "Table 4.8" in outputs.printed


def test_demo_records_a_video(runs, tmp_path):
    import argparse

    import imageio_ffmpeg

    from system.online.demo import demo_online
    args = argparse.Namespace(mi_run=runs[0], p300_run=runs[1], subject=1, layout="single",
                              target="cube", lsl=False, max_hold_s=0.4, seed=0, out=tmp_path)
    outputs = demo_online(args)
    video = tmp_path / "demo_online.mp4"
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    n_frames = sum(1 for _ in reader)
    assert meta["size"][0] >= 480 and n_frames >= len(list((tmp_path / "frames").glob("*.png")))
    assert (tmp_path / "trial.jsonl").is_file() and "demo trial" in outputs.printed
