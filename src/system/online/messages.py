"""JSON messages between the processes of the online system (4.5.1, "Communication Protocol").

In the thesis the EEG computer and the Kinect computer send their results to a server over
TCP sockets and the server drives the robot over UDP. Here the processes exchange the same
information as JSON texts on LSL marker streams (or any socket): one object per message, with
a ``"kind"`` and the fields :data:`MESSAGE_FIELDS` lists for that kind. :func:`encode` and
:func:`decode` check every field, so a malformed message is refused where it is made or where
it arrives, never half-understood.

Kinds:

* ``cue`` (``phase``, ``action``, ``t``): what the screen tells the user, e.g. phase
  ``"locating"``, action ``"start_mi"`` / ``"stop_mi"``;
* ``view`` (``t``, ``objects``): the objects the camera sees, each a dict with ``body``
  (simulator body id), ``class``, ``u``, ``v`` (image coordinates, px) and ``fully_visible``;
* ``flash`` (``t``, ``index``, ``body``): a centroid flashes (the P300 stimulus of 4.5.2);
* ``selected_joint`` (``t``, ``joint``): the joint the user controls (Fig. 4.6);
* ``decoded`` (``t``, ``stage``, ``label``, ``probability``): a decoder's output;
* ``robot`` (``t``, ``q``): the arm's joint angles, six floats in radians;
* ``end`` (``t``, ``reason``): the run is over;
* ``request`` (``t``, ``phase``, ``duration_s``, ``context``): the system asks for the EEG of
  one window (``phase`` ``"locating"``, ``"selecting"`` or ``"idle"``), with what the monitor
  shows in ``context`` (:mod:`system.online.streamed`);
* ``block`` (``t``, ``samples``, ``intent``): the simulated user's answer: the LSL time of the
  window's first sample, its length, and what the user meant (scoring only).

``t`` is a time in seconds on the sender's clock (the LSL clock, :func:`mne_lsl.lsl.local_clock`,
in the online system). A float field accepts a JSON integer (``1`` for ``1.0``) and is returned
as a float; a bool is never a number; floats must be finite (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

MESSAGE_FIELDS: dict[str, dict[str, type | tuple[type, ...]]] = {
    "cue": {"phase": str, "action": str, "t": float},
    "view": {"t": float, "objects": list},
    "flash": {"t": float, "index": int, "body": int},
    "selected_joint": {"t": float, "joint": int},
    "decoded": {"t": float, "stage": str, "label": str, "probability": float},
    "robot": {"t": float, "q": list},
    "end": {"t": float, "reason": str},
    "request": {"t": float, "phase": str, "duration_s": float, "context": dict},
    "block": {"t": float, "samples": int, "intent": str},
}
"""Each message kind and its required fields with their types (no other field is allowed)."""

VIEW_OBJECT_FIELDS: dict[str, type] = {
    "body": int, "class": str, "u": float, "v": float, "fully_visible": bool,
}
"""The fields of each entry of a ``view`` message's ``objects``."""

N_JOINTS = 6
"""Length of a ``robot`` message's ``q`` (the IRB 120's six joints)."""


class MalformedMessage(ValueError):
    """A message that is not JSON, has an unknown kind, or a missing, unexpected or mistyped
    field. ``source`` names where it came from (a stream or socket), ``field`` the field at
    fault (``None`` when the text as a whole is at fault)."""

    def __init__(self, source: str, field: str | None, problem: str) -> None:
        where = source if field is None else f"{source}, field {field!r}"
        super().__init__(f"{where}: {problem}")
        self.source = source
        self.field = field


def _type_name(expected: type | tuple[type, ...]) -> str:
    types = expected if isinstance(expected, tuple) else (expected,)
    return " or ".join(t.__name__ for t in types)


def _check_value(value: Any, expected: type | tuple[type, ...], source: str, field: str) -> Any:
    """``value`` checked against ``expected`` (and a float made of an int); raises
    :class:`MalformedMessage` naming ``field``."""
    types = expected if isinstance(expected, tuple) else (expected,)
    numeric = float in types or int in types
    if isinstance(value, bool) and bool not in types:
        ok = False  # a bool is an int to Python, never a number to a message
    elif float in types and isinstance(value, int):
        ok, value = True, float(value)
    else:
        ok = isinstance(value, types)
    if not ok:
        raise MalformedMessage(source, field, f"must be {_type_name(expected)}, got "
                                              f"{type(value).__name__} {value!r:.60}")
    if numeric and isinstance(value, float) and not math.isfinite(value):
        raise MalformedMessage(source, field, f"must be finite, got {value!r}")
    return value


def _check_objects(objects: list, source: str) -> list:
    """The ``objects`` of a ``view`` message, each entry checked against
    :data:`VIEW_OBJECT_FIELDS`."""
    checked = []
    for i, entry in enumerate(objects):
        name = f"objects[{i}]"
        if not isinstance(entry, dict):
            raise MalformedMessage(source, name, f"must be a dict, got {type(entry).__name__}")
        checked.append(_check_fields(entry, VIEW_OBJECT_FIELDS, source, prefix=f"{name}."))
    return checked


def _check_q(q: list, source: str) -> list:
    """The six joint angles of a ``robot`` message."""
    if len(q) != N_JOINTS:
        raise MalformedMessage(source, "q", f"must hold {N_JOINTS} joint angles, got {len(q)}")
    return [_check_value(v, float, source, f"q[{i}]") for i, v in enumerate(q)]


_NESTED: dict[tuple[str, str], Callable[[list, str], list]] = {
    ("view", "objects"): _check_objects,
    ("robot", "q"): _check_q,
}


def _check_fields(fields: dict[str, Any], spec: dict[str, type | tuple[type, ...]],
                  source: str, prefix: str = "", kind: str | None = None) -> dict[str, Any]:
    """``fields`` checked against ``spec``: none missing, none extra, each of its type."""
    for name in spec:
        if name not in fields:
            raise MalformedMessage(source, prefix + name, "is missing")
    for name in fields:
        if name not in spec:
            raise MalformedMessage(source, prefix + name, "is not a field of this message "
                                   f"(expected {sorted(spec)})")
    checked = {}
    for name, expected in spec.items():
        value = _check_value(fields[name], expected, source, prefix + name)
        nested = _NESTED.get((kind, name)) if kind is not None else None
        checked[name] = nested(value, source) if nested is not None else value
    return checked


def _check_message(message: dict[str, Any], source: str) -> dict[str, Any]:
    """A message dict (with ``"kind"``) checked against :data:`MESSAGE_FIELDS`."""
    kind = message.get("kind")
    if kind is None:
        raise MalformedMessage(source, "kind", "is missing")
    if not isinstance(kind, str) or kind not in MESSAGE_FIELDS:
        raise MalformedMessage(source, "kind", f"unknown message kind {kind!r} (known: "
                                               f"{sorted(MESSAGE_FIELDS)})")
    fields = {k: v for k, v in message.items() if k != "kind"}
    return {"kind": kind, **_check_fields(fields, MESSAGE_FIELDS[kind], source, kind=kind)}


def encode(kind: str, **fields: Any) -> str:
    """The JSON text of a message of ``kind`` with ``fields``.

    Parameters
    ----------
    kind : str
        One of :data:`MESSAGE_FIELDS`.
    **fields
        Exactly the fields :data:`MESSAGE_FIELDS` lists for ``kind``.

    Returns
    -------
    str
        A JSON object with ``"kind"`` and the fields.

    Raises
    ------
    MalformedMessage
        Unknown kind, or a missing, unexpected or mistyped field (source ``"encode"``).
    """
    message = _check_message({"kind": kind, **fields}, source=f"encode({kind!r})")
    return json.dumps(message, allow_nan=False, separators=(",", ":"))


def decode(text: str, source: str) -> dict[str, Any]:
    """The message in ``text``, checked.

    Parameters
    ----------
    text : str
        A JSON object as :func:`encode` writes it.
    source : str
        Where ``text`` came from (``"marker stream 'cues'"``), named in any error.

    Returns
    -------
    dict
        ``"kind"`` and the fields; float fields as floats.

    Raises
    ------
    MalformedMessage
        Not JSON, not an object, unknown kind, or a missing, unexpected or mistyped field.
    """
    if not isinstance(text, str):
        raise MalformedMessage(source, None, f"a message must be text, got {type(text).__name__}")
    try:
        message = json.loads(text, parse_constant=_refuse_constant)
    except (json.JSONDecodeError, ValueError) as error:
        raise MalformedMessage(source, None, f"not JSON ({error}): {text!r:.80}") from None
    if not isinstance(message, dict):
        raise MalformedMessage(source, None, f"a message must be a JSON object, got "
                                             f"{type(message).__name__}: {text!r:.80}")
    return _check_message(message, source)


def _refuse_constant(name: str) -> None:
    """``json.loads`` hook: NaN and Infinity are not JSON."""
    raise ValueError(f"{name} is not JSON")
