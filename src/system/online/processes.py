"""The online system as separate processes talking over LSL (4.5.1's layout).

The thesis runs the EEG computer, the Kinect computer and a server that drives the robot;
here :func:`start_user_process` starts the simulated user (its amplifier: the EEG stream,
and its answers) in a process of its own, and the calling process is the server: it reads
the stream through a :class:`~system.online.streamed.StreamedLink`, runs vision and the
decoders, and drives the arm. A real LSL amplifier takes the user process' place.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import uuid
from dataclasses import dataclass
from multiprocessing.process import BaseProcess
from pathlib import Path

from system.online.lsl_io import ClosesOnExit


@dataclass(frozen=True)
class StreamNames:
    """The three streams of a run: EEG, the system's requests, the user's answers."""

    eeg: str
    requests: str
    answers: str

    @classmethod
    def unique(cls, prefix: str = "bci") -> StreamNames:
        tag = uuid.uuid4().hex[:8]
        return cls(f"{prefix}-eeg-{tag}", f"{prefix}-requests-{tag}", f"{prefix}-answers-{tag}")


def _serve_user(mi_run: str, p300_run: str, subject: int, seed: int, target_body: int,
                names: StreamNames, stop: mp.synchronize.Event) -> None:
    """The user process: stream the subject's EEG and answer requests until ``stop``."""
    from system.online.runner import SubjectKit
    from system.online.session import OnlineSettings
    from system.online.streamed import UserStreamer
    from system.online.user import UserModel

    kit = SubjectKit(subject, mi_run, p300_run, OnlineSettings(), UserModel(), seed)
    streamer = UserStreamer(kit.user, target_body, names.eeg, names.requests,
                            names.answers).start()
    try:
        stop.wait()
    finally:
        streamer.close()


class UserProcess(ClosesOnExit):
    """A running user process; :meth:`close` stops it (also a context manager)."""

    def __init__(self, process: BaseProcess, stop: mp.synchronize.Event,
                 names: StreamNames) -> None:
        self.process, self._stop, self.names = process, stop, names

    def close(self, timeout_s: float = 10.0) -> None:
        self._stop.set()
        self.process.join(timeout_s)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout_s)


def start_user_process(mi_run: str | os.PathLike[str], p300_run: str | os.PathLike[str],
                       subject: int, seed: int, target_body: int,
                       names: StreamNames | None = None) -> UserProcess:
    """Start the simulated user of ``subject``, who wants ``target_body``, in a new process
    (spawned: no state shared with this one) publishing on ``names``."""
    names = names or StreamNames.unique()
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    process = ctx.Process(target=_serve_user, name=f"simulated user {subject}", daemon=True,
                          args=(str(Path(mi_run)), str(Path(p300_run)), subject, seed,
                                int(target_body), names, stop))
    process.start()
    return UserProcess(process, stop, names)
