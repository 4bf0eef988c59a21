"""Lab Streaming Layer input and output of the online system (4.5.1, "Communication Protocol").

In the thesis the 21-channel amplifier (200 Hz, 4.5.1 "EEG System") sends its samples over
Bluetooth to one computer, the Kinect feeds another, and both talk to a server over TCP. Here
the same roles are LSL streams, on one machine or several:

* :class:`EEGOutlet` publishes an EEG stream in real time from a source function (the
  simulated user), and can drop out for a while as a radio link does (:meth:`EEGOutlet.pause`);
* :class:`EEGInlet` connects to it by name, checks its channels and rate, and hands out each
  sample once (:meth:`EEGInlet.pull`, :meth:`EEGInlet.wait_for`), noticing a stall
  (:attr:`EEGInlet.stalled_s`, :class:`StreamLost`);
* :class:`MarkerOutlet` / :class:`MarkerInlet` carry the JSON messages of
  :mod:`system.online.messages` (cues, views, flashes, decoder outputs, robot states);
* :func:`replay` streams a recorded file in real time (mne-lsl's ``PlayerLSL``).

Timestamps are on the LSL clock (:func:`mne_lsl.lsl.local_clock`, seconds); inlets ask LSL to
map a remote machine's clock onto the local one (the ``clocksync`` processing flag). EEG is
published and returned in volts. Shapes: ``C`` channels, ``N`` samples.

``EEGInlet`` reads a :class:`mne_lsl.lsl.StreamInlet` itself rather than through
:class:`mne_lsl.stream.StreamLSL`: the latter's ``n_new_samples`` and ``get_data`` are two
calls, between which its acquisition thread may add samples that the next count no longer
includes; pulling the inlet directly hands out every queued sample exactly once.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Self

import mne
import numpy as np
from mne_lsl.lsl import StreamInfo, StreamInlet, StreamOutlet, local_clock, resolve_streams
from mne_lsl.player import PlayerLSL

from system.online.messages import MalformedMessage, decode, encode

_PULL_MAX = 1024
"""Samples asked of an LSL inlet per pull (pulled repeatedly until it has no more)."""

_JOIN_TIMEOUT_S = 5.0
"""How long :meth:`EEGOutlet.close` waits for its thread (one chunk period is plenty)."""


class StreamMismatch(ValueError):
    """A stream exists but is not the one asked for (channels, sampling rate, format)."""


class StreamLost(RuntimeError):
    """A stream is not there (not found, or no sample for longer than the give-up time)."""


def _resolve_one(name: str, timeout_s: float) -> Any:
    """The :class:`mne_lsl.lsl.StreamInfo` of the one stream called ``name``.

    Resolution by name returns as soon as the stream answers, so ``timeout_s`` is spent
    only when it is absent.
    """
    if timeout_s <= 0:
        raise ValueError(f"timeout_s must be positive, got {timeout_s}")
    found = resolve_streams(timeout=timeout_s, name=name)
    if not found:
        raise StreamLost(f"no LSL stream named {name!r} found within {timeout_s:g} s")
    if len(found) > 1:
        sources = sorted(f"{s.source_id!r} on {s.hostname}" for s in found)
        raise StreamMismatch(f"{len(found)} LSL streams are named {name!r} ({', '.join(sources)});"
                             " give each a unique name")
    return found[0]


def _open_inlet(sinfo: Any, name: str, max_buffered_s: float, timeout_s: float,
                processing_flags: Sequence[str] | None) -> StreamInlet:
    """An opened inlet on ``sinfo``; a timeout becomes :class:`StreamLost`."""
    inlet = StreamInlet(sinfo, max_buffered=max(1, math.ceil(max_buffered_s)),
                        processing_flags=processing_flags)
    try:
        inlet.open_stream(timeout=timeout_s)
        if processing_flags is not None and "clocksync" in processing_flags:
            inlet.time_correction(timeout=timeout_s)  # first estimate now, not in a pull
    except TimeoutError as error:
        raise StreamLost(f"LSL stream {name!r} did not answer within {timeout_s:g} s") from error
    return inlet


class ClosesOnExit:
    """Context-manager protocol for objects with a ``close()``: ``with`` returns the object
    and closes it on exit."""

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


class EEGOutlet:
    """Publishes an EEG stream in real time from a thread.

    Every ``chunk_s`` the thread asks ``source(n)`` for the ``n`` samples that fell due since
    the last call and pushes them with timestamps ``t0 + k / sfreq`` (sample ``k``, ``t0`` the
    LSL clock at :meth:`start`), so the stream keeps the nominal rate whatever the thread's
    timing. :meth:`pause` publishes nothing for a while: ``source`` is still called for the
    samples of the pause (the user's EEG goes on) and they are discarded, as over a dropped
    radio link (the amplifier of 4.5.1 sends over Bluetooth).

    Parameters
    ----------
    name : str
        Stream name (inlets find the stream by it).
    ch_names : sequence of str
        Channel names, in the order of ``source``'s rows; unique.
    sfreq : float
        Sampling rate, Hz (200 for the thesis' amplifier).
    source : callable
        ``source(n) -> (C, n)`` array, volts, the next ``n`` samples.
    chunk_s : float
        Period of the publishing thread, s.
    source_id : str or None
        LSL source id (lets inlets recover a restarted stream); ``None`` uses ``name``.

    Notes
    -----
    A context manager: entering starts it (if not started), leaving closes it. An exception
    raised by ``source`` (or a wrong shape) stops the publishing and is re-raised by
    :meth:`close`.
    """

    def __init__(self, name: str, ch_names: Sequence[str], sfreq: float,
                 source: Callable[[int], np.ndarray], chunk_s: float = 0.02,
                 source_id: str | None = None) -> None:
        ch_names = list(ch_names)
        if not ch_names:
            raise ValueError(f"EEG stream {name!r}: ch_names is empty")
        duplicates = sorted({c for c in ch_names if ch_names.count(c) > 1})
        if duplicates:
            raise ValueError(f"EEG stream {name!r}: duplicate channel names {duplicates}")
        if not sfreq > 0:
            raise ValueError(f"EEG stream {name!r}: sfreq must be positive, got {sfreq}")
        if not chunk_s > 0:
            raise ValueError(f"EEG stream {name!r}: chunk_s must be positive, got {chunk_s}")
        self.name = name
        self.ch_names = ch_names
        self.sfreq = float(sfreq)
        self.chunk_s = float(chunk_s)
        self.source_id = name if source_id is None else source_id
        self._source = source
        self._outlet: StreamOutlet | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._pause_from = self._pause_until = -math.inf  # LSL clock; samples stamped in
        # [from, until) are dropped
        self._error: BaseException | None = None
        self._closed = False
        self.t0 = math.nan  # LSL clock of sample 0, set when publishing starts

    def start(self) -> EEGOutlet:
        """Create the stream and start publishing; returns ``self``."""
        if self._closed:
            raise RuntimeError(f"EEG stream {self.name!r} is closed")
        if self._thread is not None:
            raise RuntimeError(f"EEG stream {self.name!r} is already started")
        info = StreamInfo(self.name, "EEG", len(self.ch_names), self.sfreq, "float32",
                          self.source_id)
        info.set_channel_names(self.ch_names)
        info.set_channel_types("eeg")
        info.set_channel_units("volts")
        self._outlet = StreamOutlet(info)
        self._thread = threading.Thread(target=self._run, name=f"EEGOutlet {self.name}",
                                        daemon=True)
        self._thread.start()
        return self

    def pause(self, seconds: float) -> None:
        """Publish nothing for ``seconds`` from now; the samples of that time are lost."""
        if seconds < 0:
            raise ValueError(f"EEG stream {self.name!r}: pause must be >= 0 s, got {seconds}")
        now = local_clock()
        with self._lock:
            if now < self._pause_until:  # already paused: extend
                self._pause_until = max(self._pause_until, now + seconds)
            else:
                self._pause_from, self._pause_until = now, now + seconds

    def close(self) -> None:
        """Stop the thread, remove the stream, re-raise an error of ``source``."""
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(_JOIN_TIMEOUT_S)
            self._thread = None
        self._outlet = None  # destroys the outlet: inlets see the stream end
        error, self._error = self._error, None
        if error is not None:
            raise error

    def __enter__(self) -> EEGOutlet:
        return self if self._thread is not None else self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _run(self) -> None:
        """Publishing loop: push the samples due every ``chunk_s`` until stopped."""
        t0 = self.t0 = local_clock()
        n_sent = 0  # samples taken from the source (published or dropped)
        try:
            while True:
                n_due = math.floor((local_clock() - t0) * self.sfreq) + 1 - n_sent
                if n_due > 0:
                    self._publish(n_sent, n_due, t0)
                    n_sent += n_due
                if self._stop.wait(self.chunk_s):
                    return
        except Exception as error:  # re-raised by close()
            self._error = error

    def _publish(self, first: int, n: int, t0: float) -> None:
        """Samples ``first .. first + n - 1`` from the source, pushed unless paused."""
        data = np.asarray(self._source(n))
        if data.shape != (len(self.ch_names), n):
            raise ValueError(f"the source of EEG stream {self.name!r} returned shape "
                             f"{data.shape}, expected {(len(self.ch_names), n)}")
        stamps = t0 + np.arange(first, first + n) / self.sfreq
        with self._lock:
            keep = (stamps < self._pause_from) | (stamps >= self._pause_until)
        chunk = np.ascontiguousarray(data.T[keep], dtype=np.float32)
        if len(chunk) == 1:
            self._outlet.push_sample(chunk[0], timestamp=float(stamps[keep][0]))
        elif len(chunk) > 1:
            self._outlet.push_chunk(chunk, timestamp=stamps[keep])


class EEGInlet(ClosesOnExit):
    """Reads the EEG stream ``name``: the channels ``ch_names`` at ``sfreq``, each sample once.

    Parameters
    ----------
    name : str
        Stream name.
    ch_names : sequence of str
        Channels wanted, in the order returned; the stream may carry more, in any order.
    sfreq : float
        Expected sampling rate, Hz.
    bufsize_s : float
        Seconds of samples kept between two reads; older ones are dropped.
    timeout_s : float
        How long to look for the stream.

    Raises
    ------
    StreamLost
        No stream ``name`` within ``timeout_s``.
    StreamMismatch
        The stream lacks some of ``ch_names`` (listed), samples at another rate, carries
        text, or several streams have that name.
    """

    def __init__(self, name: str, ch_names: Sequence[str], sfreq: float, bufsize_s: float = 10.0,
                 timeout_s: float = 5.0) -> None:
        self.name = name
        self.ch_names = list(ch_names)
        self.sfreq = float(sfreq)
        if not self.ch_names:
            raise ValueError(f"EEG stream {name!r}: ch_names is empty")
        if not bufsize_s > 0:
            raise ValueError(f"EEG stream {name!r}: bufsize_s must be positive, got {bufsize_s}")
        self._capacity = max(1, math.ceil(bufsize_s * self.sfreq))
        sinfo = _resolve_one(name, timeout_s)
        if sinfo.dtype == "string":
            raise StreamMismatch(f"LSL stream {name!r} carries text, not EEG samples")
        if not math.isclose(sinfo.sfreq, self.sfreq, rel_tol=1e-9):
            raise StreamMismatch(f"LSL stream {name!r} samples at {sinfo.sfreq:g} Hz, "
                                 f"expected {self.sfreq:g} Hz")
        self._inlet: StreamInlet | None = _open_inlet(sinfo, name, bufsize_s, timeout_s,
                                                      ["clocksync"])
        try:
            self._picks = self._pick(self._inlet.get_sinfo(timeout=timeout_s).get_channel_names())
        except BaseException:
            self.close()
            raise
        self._lock = threading.Lock()
        self._data: list[np.ndarray] = []  # (C, n) blocks received, not yet handed out
        self._stamps: list[np.ndarray] = []
        self._n_held = 0
        self._last_arrival = time.monotonic()

    def _pick(self, stream_names: list[str] | None) -> np.ndarray:
        """Indices of ``ch_names`` among the stream's channels."""
        if stream_names is None or None in stream_names:
            raise StreamMismatch(f"LSL stream {self.name!r} does not name its channels")
        missing = [c for c in self.ch_names if c not in stream_names]
        if missing:
            raise StreamMismatch(f"LSL stream {self.name!r} lacks channels {missing} "
                                 f"(it carries {stream_names})")
        return np.array([stream_names.index(c) for c in self.ch_names])

    def _receive(self, timeout_s: float = 0.0, n_wanted: int = _PULL_MAX) -> None:
        """Move what the LSL inlet queued into the held blocks; the first pull may block up to
        ``timeout_s`` for ``n_wanted`` samples. Keeps the newest ``bufsize_s`` of samples."""
        if self._inlet is None:
            raise RuntimeError(f"EEG stream {self.name!r}: the inlet is closed")
        timeout, n_ask = timeout_s, min(max(n_wanted, 1), _PULL_MAX)
        while True:
            data, stamps = self._inlet.pull_chunk(timeout=timeout, max_samples=n_ask)
            n = stamps.size
            if n:
                # the inlet reuses its buffers: copy before the next pull
                self._data.append(np.array(data[:, self._picks].T, dtype=np.float64))
                self._stamps.append(np.array(stamps, dtype=np.float64))
                self._n_held += n
                self._last_arrival = time.monotonic()
            if n < n_ask:
                break
            timeout, n_ask = 0.0, _PULL_MAX
        self._drop_oldest(self._n_held - self._capacity)

    def _drop_oldest(self, n: int) -> None:
        """Forget the ``n`` oldest held samples."""
        while n > 0:
            first = self._stamps[0].size
            if first <= n:
                self._data.pop(0)
                self._stamps.pop(0)
                self._n_held -= first
                n -= first
            else:
                self._data[0] = self._data[0][:, n:]
                self._stamps[0] = self._stamps[0][n:]
                self._n_held -= n
                n = 0

    def _take(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``n`` oldest held samples, removed from the held blocks."""
        data = np.concatenate(self._data, axis=1) if self._data else np.empty(
            (len(self.ch_names), 0))
        stamps = np.concatenate(self._stamps) if self._stamps else np.empty(0)
        self._data = [data[:, n:]] if stamps.size > n else []
        self._stamps = [stamps[n:]] if stamps.size > n else []
        self._n_held = stamps.size - min(n, stamps.size)
        return data[:, :n], stamps[:n]

    def pull(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples that arrived since the last call.

        Returns
        -------
        data : ndarray, shape (C, N)
            Volts, rows in ``ch_names`` order; ``N`` may be 0.
        timestamps : ndarray, shape (N,)
            LSL clock, s.
        """
        with self._lock:
            self._receive()
            return self._take(self._n_held)

    @property
    def stalled_s(self) -> float:
        """Seconds (monotonic clock) since the last new sample arrived (or since connecting)."""
        with self._lock:
            self._receive()
            return time.monotonic() - self._last_arrival

    def wait_for(self, n_samples: int, timeout_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Block until ``n_samples`` new samples are there and return exactly those (later
        ones wait for the next call).

        Raises
        ------
        StreamLost
            No sample arrived for ``timeout_s`` while waiting; the samples received so far
            are kept for the next call.
        """
        if not 0 < n_samples <= self._capacity:
            raise ValueError(f"EEG stream {self.name!r}: n_samples must be in 1.."
                             f"{self._capacity} (the buffer), got {n_samples}")
        started = time.monotonic()
        with self._lock:
            while True:
                self._receive()
                if self._n_held >= n_samples:
                    return self._take(n_samples)
                quiet_s = time.monotonic() - max(started, self._last_arrival)
                if quiet_s >= timeout_s:
                    raise StreamLost(f"EEG stream {self.name!r}: no sample for "
                                     f"{quiet_s:.1f} s (gave up after {timeout_s:g} s)")
                self._receive(min(timeout_s - quiet_s, 0.05), n_samples - self._n_held)

    def close(self) -> None:
        """Disconnect (idempotent)."""
        inlet, self._inlet = self._inlet, None
        if inlet is not None:
            inlet.close_stream()


class MarkerOutlet(ClosesOnExit):
    """An irregular-rate text stream carrying :func:`~system.online.messages.encode` texts.

    Parameters
    ----------
    name : str
        Stream name.
    source_id : str or None
        LSL source id; ``None`` uses ``name``.

    Notes
    -----
    LSL delivers a message only to inlets connected when it is sent:
    :meth:`wait_for_consumers` before the first message that must not be missed.
    """

    def __init__(self, name: str, source_id: str | None = None) -> None:
        self.name = name
        info = StreamInfo(name, "Markers", 1, 0.0, "string", name if source_id is None
                          else source_id)
        info.set_channel_names(["message"])
        self._outlet: StreamOutlet | None = StreamOutlet(info)

    def send(self, kind: str, **fields: Any) -> None:
        """Send one message (checked by :func:`~system.online.messages.encode`)."""
        if self._outlet is None:
            raise RuntimeError(f"marker stream {self.name!r} is closed")
        self._outlet.push_sample([encode(kind, **fields)])

    def wait_for_consumers(self, timeout_s: float) -> bool:
        """Block until an inlet is connected or ``timeout_s`` passed; True when connected."""
        if self._outlet is None:
            raise RuntimeError(f"marker stream {self.name!r} is closed")
        return self._outlet.wait_for_consumers(timeout_s)

    def close(self) -> None:
        """Remove the stream (idempotent)."""
        self._outlet = None


class MarkerInlet(ClosesOnExit):
    """Receives the messages of the marker stream ``name``, decoded and checked.

    Parameters
    ----------
    name : str
        Stream name.
    timeout_s : float
        How long to look for the stream.

    Raises
    ------
    StreamLost
        No stream ``name`` within ``timeout_s``.
    StreamMismatch
        The stream is not a one-channel text stream.
    """

    def __init__(self, name: str, timeout_s: float = 5.0) -> None:
        self.name = name
        self.source = f"marker stream {name!r}"
        sinfo = _resolve_one(name, timeout_s)
        if sinfo.dtype != "string" or sinfo.n_channels != 1:
            raise StreamMismatch(f"LSL stream {name!r} is not a marker stream (one text channel):"
                                 f" {sinfo.n_channels} channels of {sinfo.dtype}")
        self._inlet: StreamInlet | None = _open_inlet(sinfo, name, 360, timeout_s, None)
        self._texts: list[str] = []  # received, not yet decoded

    def receive(self, timeout_s: float = 0.0) -> list[dict]:
        """The messages received since the last call, in order.

        Waits up to ``timeout_s`` for a first message when none is queued, then returns all
        that are queued.

        Raises
        ------
        MalformedMessage
            A text that is not a valid message (naming this stream and the field). Messages
            before it are returned first; those after it by the next call.
        """
        if self._inlet is None:
            raise RuntimeError(f"{self.source} is closed")
        texts, _ = self._inlet.pull_chunk(timeout=0.0, max_samples=_PULL_MAX)
        if not texts and not self._texts and timeout_s > 0:
            sample, stamp = self._inlet.pull_sample(timeout=timeout_s)
            if stamp is not None:
                texts = [sample]
        self._texts.extend(sample[0] for sample in texts)
        messages = []
        while self._texts:
            try:
                messages.append(decode(self._texts[0], source=self.source))
            except MalformedMessage:
                if messages:
                    return messages  # the bad text raises on the next call
                self._texts.pop(0)
                raise
            self._texts.pop(0)
        return messages

    def close(self) -> None:
        """Disconnect (idempotent)."""
        inlet, self._inlet = self._inlet, None
        if inlet is not None:
            inlet.close_stream()


def replay(raw_path_or_raw: str | Path | mne.io.BaseRaw, name: str, chunk_size: int = 10,
           ) -> PlayerLSL:
    """Replay a recording in real time as the LSL stream ``name``, looping at its end.

    Parameters
    ----------
    raw_path_or_raw : path or mne.io.BaseRaw
        A file MNE reads (``mne.io.read_raw``: FIF, EDF, BDF, BrainVision, ...) or a Raw.
    name : str
        Stream name (also its source id).
    chunk_size : int
        Samples per push; the player pushes one chunk every ``chunk_size / sfreq`` s.

    Returns
    -------
    mne_lsl.player.PlayerLSL
        The started player; call its ``stop()`` when done. Annotations are not streamed.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    """
    if not isinstance(raw_path_or_raw, mne.io.BaseRaw):
        path = Path(raw_path_or_raw)
        if not path.is_file():
            raise FileNotFoundError(f"recording to replay on LSL stream {name!r} not found: "
                                    f"{path}")
        raw_path_or_raw = mne.io.read_raw(path, preload=True, verbose="warning")
    player = PlayerLSL(raw_path_or_raw, chunk_size=chunk_size, name=name, source_id=name,
                       annotations=False)
    return player.start()
