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


def _train(runs: dict[str, str]) -> list[Path]:
    """``train.py experiment=<value>`` into each folder ``<key>``, the runs side by side (one
    process each: most of a short run is start-up, which the two cores share)."""
    procs = [subprocess.Popen([sys.executable, "train.py", f"experiment={experiment}",
                               "data.subjects=[1]", "data.source.n_subjects=1",
                               "data.source.n_sessions=2", "trainer.max_epochs=8",
                               f"hydra.run.dir={out}"], cwd=ROOT, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
             for out, experiment in runs.items()]
    for proc in procs:
        log, _ = proc.communicate(timeout=600)
        assert proc.returncode == 0, log[-2000:]
    return [Path(out) for out in runs]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("online_decoders")
    mi, p300 = _train({str(base / "mi"): "mi_online", str(base / "p300"): "p300_online"})
    return mi, p300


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


class _FlakyLink:
    """A direct link whose stream drops once (or for good) at the second locating window."""

    def __init__(self, inner, lost: bool) -> None:
        self.inner, self.lost, self.calls = inner, lost, 0
        self.ch_names, self.sfreq = inner.ch_names, inner.sfreq

    def locating(self, view, imagery_s, duration_s):
        self.calls += 1
        if self.calls == 2 or (self.lost and self.calls > 2):
            raise StreamInterrupted(2.0, lost=self.lost)
        return self.inner.locating(view, imagery_s, duration_s)

    def selecting(self, view, flashes, lead_s, duration_s):
        return self.inner.selecting(view, flashes, lead_s, duration_s)

    def idle(self, duration_s):
        return self.inner.idle(duration_s)


@pytest.mark.parametrize("lost", [False, True])
def test_a_stream_gap_holds_the_arm_and_a_lost_stream_fails_the_trial(kit, lost):
    from system.online.direct import DirectLink
    scene = generated_scene("single", "cube", 0, key=(1, 1))
    views, q_during = [], []
    try:
        link = _FlakyLink(DirectLink(kit.user, scene.target), lost)
        mi, p300 = kit.decoders()

        def on_view(state):
            views.append(state)
            if state["phase"] == "paused":
                q_during.append(scene.robot.joint_state().q_rad.copy())

        record, log, _ = run_online_trial(
            scene, link, mi, p300, SimulatorTruth(), GroundTruthRectangles(), subject=1,
            trial=1, settings=kit.settings, rng=np.random.default_rng(1), on_view=on_view)
        q_end = scene.robot.joint_state().q_rad
    finally:
        scene.close()
    gaps = log.of_kind("stream")
    assert gaps and gaps[0]["state"] == ("lost" if lost else "interrupted")
    assert any("EEG stream lost" in v.get("message", "") for v in views)
    if lost:
        assert not record.success and record.reason == "EEG stream lost"
        assert np.allclose(q_during[-1], q_end)  # nothing moved after the loss
    else:
        assert record.reason != "EEG stream lost"  # the task went on
        assert link.calls >= 3 and record.windows >= 2


def test_a_replayed_recording_is_decoded_on_moving_windows(runs, kit, tmp_path):
    import argparse

    from system.online.replay import replay_decode
    raw = kit.mi_source.load(1)[0].crop(0.0, 20.0)
    path = tmp_path / "sub-01_raw.fif"
    raw.save(path, verbose="error")
    ckpt = next((runs[0] / "checkpoints").glob("sub-01_run-*.ckpt"))
    out = replay_decode(argparse.Namespace(recording=path, decoder=ckpt, seconds=5.0,
                                           step_s=0.5, min_probability=0.4))
    rows = out.tables["decisions.csv"]
    assert len(rows) >= 3  # first window after ~2.5 s, then one per 0.5 s
    assert all(r["label"] in ("left", "right", "feet", "rest", "unsure") for r in rows)
    assert all(b["t_s"] - a["t_s"] == pytest.approx(0.5, abs=0.02)
               for a, b in zip(rows, rows[1:], strict=False))
    with pytest.raises(FileNotFoundError):
        replay_decode(argparse.Namespace(recording=tmp_path / "missing.fif", decoder=ckpt,
                                         seconds=1.0, step_s=0.5, min_probability=0.4))


def test_a_plain_amplifier_stream_without_answers(kit):
    """A real amplifier: no answer stream, windows start at the cue, intent unknown."""
    from system.online.lsl_io import EEGOutlet
    from system.online.streamed import StreamedLink
    tag = uuid.uuid4().hex[:8]
    amp = EEGOutlet(f"amp-{tag}", kit.ch_names, kit.sfreq,
                    lambda n: np.full((len(kit.ch_names), n), 1e-5)).start()
    link = StreamedLink(f"amp-{tag}", f"cues-{tag}", None, kit.ch_names, kit.sfreq)
    try:
        block, intent = link.locating({"visible": {}, "q": [0.0] * 6, "aim": [0.0] * 6,
                                       "selected": 1}, 1.0, 1.0)
    finally:
        link.close()
        amp.close()
    assert intent == "unknown" and block.shape == (len(kit.ch_names), int(kit.sfreq))
    assert np.allclose(block, 1e-5)
