"""Event logs of online trials and the per-trial record the tables are computed from.

Every trial writes one JSON-lines file: one event per line, ``{"t": s, "kind": ..., ...}``
with ``t`` the trial's clock (simulated seconds in single-process mode, stream seconds
since the trial's start with LSL). The last event is ``"trial_end"``, which carries the
:class:`TrialRecord` fields; :func:`read_log` returns both, and the tables (4.6-4.8) are
computed from the records read back, never from the running objects.

Kinds written by the system: ``trial_start`` (method, subject, trial, layout, target),
``eeg`` (samples received), ``cue``, ``decoded`` (stage, label, probabilities, intent),
``joint`` (locating: selected joint, angle), ``detections`` (classes, centroids),
``flash``, ``choice``, ``stage`` (name, success, time_s, reason), ``robot`` (name,
duration_s, q), ``stream`` (lost / back), ``failure`` and ``trial_end``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bcirun.files import atomic_write_text

STAGES = ("localization", "selection", "positioning", "grasping")  # Table 4.8's modules
HUMAN_STAGES = ("localization", "selection")  # "Human Involvement: Yes" in Table 4.8
METHODS = ("proposed", "mi_errp", "ssvep_mi_p300")  # Tables 4.6-4.7 columns


@dataclass
class StageRecord:
    """One module of a trial (Table 4.8): whether it reached its goal, its time (s, on the
    trial's clock), how many attempts it took, and why it failed."""

    success: bool
    time_s: float
    attempts: int = 1
    reason: str | None = None


@dataclass
class TrialRecord:
    """The outcome of one online trial, as written in its log's ``trial_end`` event.

    ``success``: the target was grasped and held (4.7.4 "Success rate");
    ``bci_correct``: every BCI stage ended with the user's intent at its first attempt
    (Table 4.7's Acc_BCI); ``online_success``: that and every other stage at its first
    attempt (Table 4.7's Acc_Sys, "a trial fails if any stage fails"); ``stages`` by name
    of :data:`STAGES` (those reached); ``sse_pct``, ``settling_s``, ``overshoot_pct``: the
    end effector's position response over the trial (4.7.4; ``None`` where it never
    settled); ``windows`` and ``windows_correct``: the BCI decisions scored against the
    user's intent (each MI window, each selection) and those that matched it;
    ``reason``: why it failed.
    """

    method: str
    subject: int
    trial: int
    success: bool
    bci_correct: bool
    online_success: bool
    total_s: float
    stages: dict[str, StageRecord] = field(default_factory=dict)
    sse_pct: float | None = None
    settling_s: float | None = None
    overshoot_pct: float | None = None
    windows: int = 0
    windows_correct: int = 0
    reason: str | None = None

    def as_event(self) -> dict[str, Any]:
        """The ``trial_end`` event's fields."""
        return asdict(self)

    @classmethod
    def from_event(cls, event: dict[str, Any], source: str) -> TrialRecord:
        """Rebuild a record from a ``trial_end`` event; a missing field is an error naming
        ``source`` and the field."""
        fields = {k: v for k, v in event.items() if k not in ("t", "kind")}
        try:
            stages = {name: StageRecord(**s) for name, s in fields.pop("stages").items()}
            return cls(**fields, stages=stages)
        except (KeyError, TypeError) as err:
            raise ValueError(f"{source}: trial_end event is malformed ({err})") from err


def mean_or_none(values: Iterable[float | None]) -> float | None:
    """The mean of the values that exist (``None`` left out); ``None`` if none does."""
    v = [x for x in values if x is not None]
    return float(np.mean(v)) if v else None


def _plain(value: Any) -> Any:
    """JSON-ready copy of ``value`` (numpy arrays and scalars to lists and numbers; NaN and
    infinity to None)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class EventLog:
    """The events of one trial, kept in memory and written as JSON lines by :meth:`write`."""

    def __init__(self) -> None:
        self.events: list[dict[str, Any]] = []

    def add(self, t_s: float, kind: str, **fields: Any) -> dict[str, Any]:
        """Append an event at trial time ``t_s`` (s); returns it."""
        event = {"t": round(float(t_s), 4), "kind": kind, **_plain(fields)}
        self.events.append(event)
        return event

    def of_kind(self, kind: str) -> list[dict[str, Any]]:
        """The events of one kind, in order."""
        return [e for e in self.events if e["kind"] == kind]

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the log atomically as JSON lines; returns the path."""
        text = "".join(json.dumps(e, separators=(",", ":")) + "\n" for e in self.events)
        return atomic_write_text(Path(path), text)


def read_log(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], TrialRecord]:
    """The events of a trial log and its record; a line that is not JSON, or a log without
    its ``trial_end`` event (an interrupted trial), is an error naming the file and line."""
    path = Path(path)
    events = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            event = json.loads(line)
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}:{number}: not a JSON event ({err.msg})") from err
        if not isinstance(event, dict) or "kind" not in event or "t" not in event:
            raise ValueError(f"{path}:{number}: an event needs the fields 't' and 'kind'")
        events.append(event)
    ends = [e for e in events if e["kind"] == "trial_end"]
    if not ends:
        raise ValueError(f"{path}: no trial_end event (the trial did not finish)")
    return events, TrialRecord.from_event(ends[-1], str(path))


def read_records(paths: Iterable[str | os.PathLike[str]]) -> list[TrialRecord]:
    """The records of many trial logs, in the order given."""
    return [read_log(p)[1] for p in paths]
