"""The EEG link over Lab Streaming Layer, in real time (4.5.1).

Two sides, which may run in separate processes (or on separate machines):

* :class:`UserStreamer` is the simulated user's amplifier: an :class:`~system.online.
  lsl_io.EEGOutlet` that streams resting EEG, and, for each ``request`` message of the
  system (a cue with what the monitor shows), the block the user produces, answering with a
  ``block`` message (the LSL time of its first sample and, for scoring, the intent).
* :class:`StreamedLink` is the system's side (an :class:`~system.online.session.EEGLink`):
  it sends the request, waits for the answer and reads the block's samples from the
  :class:`~system.online.lsl_io.EEGInlet`. A real amplifier replaces the user's outlet
  unchanged: without an answer stream (``answer_name=None``) a window starts at the cue's
  own LSL time and the intent is unknown (``"unknown"``: the window is decoded, not scored).

If no sample arrives for ``gap_s`` while a block is read, the link waits for the stream to
come back: if it does within ``give_up_s``, it raises
:class:`~system.online.session.StreamInterrupted` (the session holds the arm and asks for
the window again); if not, the same with ``lost=True`` (the trial fails, "EEG stream lost").
"""

from __future__ import annotations

import queue
import threading
import time

import numpy as np
from mne_lsl.lsl import local_clock

from system.online.direct import DirectLink
from system.online.lsl_io import (
    ClosesOnExit,
    EEGInlet,
    EEGOutlet,
    MarkerInlet,
    MarkerOutlet,
    StreamLost,
)
from system.online.selection import Flash
from system.online.session import StreamInterrupted
from system.online.user import SimulatedUser

REST_CHUNK_S = 1.0  # resting EEG is synthesised in pieces of this length
UNKNOWN = "unknown"  # the intent of a window from a real amplifier


def _view_from_json(context: dict) -> dict:
    """A locating view as JSON delivered it (object keys are strings there)."""
    return {**context, "visible": {int(k): v for k, v in context["visible"].items()}}


class UserStreamer(ClosesOnExit):
    """The simulated user as an LSL EEG stream answering the system's requests.

    Parameters
    ----------
    user : SimulatedUser
        Who produces the EEG.
    target_body : int
        The object the user wants.
    eeg_name, request_name, answer_name : str
        The streams: EEG out, requests in, answers out.
    """

    def __init__(self, user: SimulatedUser, target_body: int, eeg_name: str,
                 request_name: str, answer_name: str) -> None:
        self.link = DirectLink(user, target_body)
        self.user = user
        self._pending: list[np.ndarray] = []
        self._buffer = np.zeros((len(user.ch_names), 0))
        self._lock = threading.Lock()
        self._sent = 0  # samples handed to the outlet so far
        self._requests: queue.Queue[dict] = queue.Queue()
        self.outlet = EEGOutlet(eeg_name, user.ch_names, user.sfreq, self._source)
        self.answers = MarkerOutlet(answer_name)
        self._request_name = request_name
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def start(self) -> UserStreamer:
        self.outlet.start()
        self._thread.start()
        return self

    def _source(self, n: int) -> np.ndarray:
        """The next ``n`` samples: queued blocks first, resting EEG otherwise."""
        with self._lock:
            while self._buffer.shape[1] < n:
                nxt = self._pending.pop(0) if self._pending else self.user.rest_block(
                    REST_CHUNK_S)
                self._buffer = np.concatenate([self._buffer, nxt], axis=1)
            out, self._buffer = self._buffer[:, :n], self._buffer[:, n:]
            self._sent += n
            return out

    def _produce(self, request: dict) -> tuple[np.ndarray, str]:
        phase, ctx, dur = request["phase"], request["context"], request["duration_s"]
        if phase == "locating":
            return self.link.locating(_view_from_json(ctx), float(ctx["imagery_s"]), dur)
        if phase == "selecting":
            flashes = [Flash(float(t), int(i)) for t, i in ctx["flashes"]]
            block, attended = self.link.selecting(ctx, flashes, float(ctx["lead_s"]), dur)
            return block, "attended" if attended else "not attended"
        return self.link.idle(dur), "rest"

    def _serve(self) -> None:
        with MarkerInlet(self._request_name, timeout_s=30.0) as requests:
            while not self._stop.is_set():
                for request in requests.receive(timeout_s=0.05):
                    if request["kind"] != "request":
                        continue
                    block, intent = self._produce(request)
                    with self._lock:  # the block starts after what is buffered now
                        start = self._sent + self._buffer.shape[1] + sum(
                            b.shape[1] for b in self._pending)
                        self._pending.append(block)
                    t_first = self.outlet.t0 + start / self.user.sfreq
                    self.answers.send("block", t=float(t_first), samples=int(block.shape[1]),
                                      intent=intent)

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self.answers.close()
        self.outlet.close()


class StreamedLink(ClosesOnExit):
    """The system's EEG link over LSL (see the module docstring).

    Parameters
    ----------
    eeg_name, request_name : str
        The EEG stream and the requests (cues) the system sends.
    answer_name : str or None
        The simulated user's answers; ``None`` for a real amplifier.
    ch_names, sfreq
        What the EEG stream must carry (else :class:`~system.online.lsl_io.StreamMismatch`).
    gap_s, give_up_s : float
        A pause in the samples longer than ``gap_s`` interrupts the window; one longer than
        ``give_up_s`` loses the stream.
    """

    def __init__(self, eeg_name: str, request_name: str, answer_name: str | None,
                 ch_names: list[str], sfreq: float, gap_s: float = 0.5,
                 give_up_s: float = 10.0, timeout_s: float = 10.0) -> None:
        self.ch_names, self.sfreq = list(ch_names), float(sfreq)
        self.gap_s, self.give_up_s = gap_s, give_up_s
        self.requests = MarkerOutlet(request_name)
        self.inlet = EEGInlet(eeg_name, ch_names, sfreq, bufsize_s=60.0, timeout_s=timeout_s)
        self.answers = (MarkerInlet(answer_name, timeout_s=timeout_s)
                        if answer_name is not None else None)
        if self.answers is not None:
            self.requests.wait_for_consumers(timeout_s)
        self._data = np.zeros((len(ch_names), 0))
        self._times = np.zeros(0)

    def _ask(self, phase: str, duration_s: float, context: dict) -> dict:
        t_cue = float(local_clock())
        self.requests.send("request", t=t_cue, phase=phase, duration_s=float(duration_s),
                           context=context)
        if self.answers is None:  # a real amplifier: the window starts at the cue
            return {"t": t_cue, "samples": round(duration_s * self.sfreq), "intent": UNKNOWN}
        deadline = time.monotonic() + self.give_up_s
        while time.monotonic() < deadline:
            for answer in self.answers.receive(timeout_s=0.1):
                if answer["kind"] == "block":
                    return answer
        raise StreamInterrupted(self.give_up_s, lost=True)

    def _read(self, answer: dict) -> np.ndarray:
        """The block's samples: from the answer's first-sample time, ``samples`` of them."""
        t_first, n = answer["t"], answer["samples"]
        half = 0.5 / self.sfreq
        while True:
            keep = self._times >= t_first - half
            self._data, self._times = self._data[:, keep], self._times[keep]
            if self._times.size >= n:
                block = self._data[:, :n]
                self._data, self._times = self._data[:, n:], self._times[n:]
                return block
            data, times = self.inlet.pull()
            if times.size:
                expected = (self._times[-1] if self._times.size else t_first - 1 / self.sfreq)
                self._data = np.concatenate([self._data, data], axis=1)
                self._times = np.concatenate([self._times, times])
                if times[0] - expected > self.gap_s:  # samples were lost in the gap
                    self._data, self._times = self._data[:, :0], self._times[:0]
                    raise StreamInterrupted(float(times[0] - expected), lost=False)
                continue
            stalled = self.inlet.stalled_s
            if stalled > self.gap_s:
                try:
                    self.inlet.wait_for(1, self.give_up_s)
                except StreamLost as err:
                    raise StreamInterrupted(self.inlet.stalled_s, lost=True) from err
                self._data, self._times = self._data[:, :0], self._times[:0]
                raise StreamInterrupted(stalled, lost=False)
            time.sleep(0.01)

    def locating(self, view: dict, imagery_s: float, duration_s: float
                 ) -> tuple[np.ndarray, str]:
        ctx = {**view, "visible": {str(k): v for k, v in view["visible"].items()},
               "imagery_s": imagery_s}
        answer = self._ask("locating", duration_s, ctx)
        return self._read(answer), answer["intent"]

    def selecting(self, view: dict, flashes: list[Flash], lead_s: float, duration_s: float
                  ) -> tuple[np.ndarray, bool]:
        ctx = {**view, "flashes": [[f.onset_s, f.index] for f in flashes], "lead_s": lead_s}
        answer = self._ask("selecting", duration_s, ctx)
        attended = None if answer["intent"] == UNKNOWN else answer["intent"] == "attended"
        return self._read(answer), attended

    def idle(self, duration_s: float) -> np.ndarray:
        return self._read(self._ask("idle", duration_s, {}))

    def close(self) -> None:
        if self.answers is not None:
            self.answers.close()
        self.inlet.close()
        self.requests.close()
