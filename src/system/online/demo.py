"""One online trial recorded as a video of what the user sees (``scripts/demo_online.py``).

Each state the trial shows (:func:`~system.online.session.run_online_trial`'s ``on_view``)
is rendered (:func:`~system.online.view.render`: the arm camera with the flashing centroids
and the selected joint, the decoded command and its probability, a fixed view of the arm)
and held for the trial time until the next state (at most ``max_hold_s``), into an MP4 and
PNG frames (:class:`~system.online.view.FrameRecorder`); a window shows it live where a
display exists. With ``--lsl`` the simulated user runs in a process of its own and its EEG
reaches the system over LSL in real time (:mod:`~system.online.processes`).
"""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from bcirun.cli import RunOutputs
from system.grasping.perception import SimulatorTruth
from system.grasping.predictors import GroundTruthRectangles
from system.grasping.scene import LAYOUTS, generated_scene
from system.grasping.trial import observer_view
from system.online.direct import DirectLink
from system.online.processes import start_user_process
from system.online.runner import SubjectKit
from system.online.session import OnlineSettings, run_online_trial
from system.online.streamed import StreamedLink
from system.online.user import UserModel
from system.online.view import FrameRecorder, LiveWindow, ViewState, render

FPS = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of ``scripts/demo_online.py``."""
    parser.add_argument("--mi-run", type=Path, default=Path("outputs/online_decoders/mi"))
    parser.add_argument("--p300-run", type=Path, default=Path("outputs/online_decoders/p300"))
    parser.add_argument("--subject", type=int, default=1)
    parser.add_argument("--layout", choices=LAYOUTS, default="multi-overlapping")
    parser.add_argument("--target", default="mug", help="the object the user wants")
    parser.add_argument("--lsl", action="store_true",
                        help="run the user in its own process, its EEG over LSL in real time")
    parser.add_argument("--max-hold-s", type=float, default=2.0,
                        help="longest time a state is held in the video (default: %(default)s)")
    return parser


def demo_online(args: argparse.Namespace) -> RunOutputs:
    """Run and record one trial; returns its record and the files written."""
    out = Path(args.out)
    kit = SubjectKit(args.subject, args.mi_run, args.p300_run, OnlineSettings(), UserModel(),
                     args.seed)
    scene = generated_scene(args.layout, args.target, args.seed, key=(args.subject, 0))
    window = LiveWindow()
    pending: list[tuple[float, np.ndarray]] = []
    with FrameRecorder(out / "demo_online.mp4", fps=FPS, png_dir=out / "frames",
                       png_every=1) as recorder:
        def on_view(state: dict) -> None:
            frame = state.get("camera")
            if frame is None:  # a pause: the last camera image with the message
                if not pending:
                    return
                camera = last_camera[0]
            else:
                camera = frame.rgb
                last_camera[:] = [camera]
            q = scene.robot.joint_state().q_rad
            image = render(ViewState(
                camera_rgb=camera, phase=state.get("phase", ""), t_s=float(state["t_s"]),
                selected_joint=state.get("selected_joint"), command=state.get("command"),
                probability=state.get("probability"), centroids=state.get("centroids", []),
                flashing=state.get("flashing"), chosen=state.get("chosen"),
                message=state.get("message", ""), observer_rgb=observer_view(scene),
                joint_angles_deg=tuple(np.degrees(q))))
            if pending:
                t_prev, prev = pending.pop()
                hold = min(max(float(state["t_s"]) - t_prev, 1 / FPS), args.max_hold_s)
                recorder.add(prev, repeat=max(1, round(hold * FPS)))
            pending.append((float(state["t_s"]), image))
            window.show(image)

        last_camera: list[np.ndarray] = []
        with ExitStack() as stack:
            stack.callback(window.close)
            stack.callback(scene.close)
            if args.lsl:
                user = stack.enter_context(start_user_process(
                    args.mi_run, args.p300_run, args.subject, args.seed, scene.target))
                n = user.names
                link = StreamedLink(n.eeg, n.requests, n.answers, kit.ch_names, kit.sfreq,
                                    timeout_s=60.0)
                stack.callback(link.close)
            else:
                link = DirectLink(kit.user, scene.target)
            mi, p300 = kit.decoders()
            record, log, _ = run_online_trial(
                scene, link, mi, p300, SimulatorTruth(), GroundTruthRectangles(),
                subject=args.subject, trial=0, settings=kit.settings,
                rng=np.random.default_rng(args.seed), on_view=on_view)
        if pending:
            recorder.add(pending[-1][1], repeat=round(args.max_hold_s * FPS))
    log.write(out / "trial.jsonl")
    text = (f"demo trial: subject {args.subject}, {args.layout}, target {args.target}: "
            f"{'grasped' if record.success else 'failed: ' + str(record.reason)} after "
            f"{record.total_s:.1f} s (simulated); video {out / 'demo_online.mp4'}")
    return RunOutputs(printed=text, record={"success": record.success, "reason": record.reason,
                                            "total_s": record.total_s})
