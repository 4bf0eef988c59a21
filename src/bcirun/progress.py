"""The project's progress bar: shown on a terminal, quiet when stderr is not one (a log file,
a pipe, CI), so that long runs show their progress without filling logs with bar frames."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from tqdm.auto import tqdm


def progress_bar(iterable: Iterable[Any] | None = None, *, enabled: bool = True,
                 **kwargs: Any) -> tqdm:
    """``tqdm(iterable, **kwargs)``, shown only when ``enabled`` and stderr is a terminal.

    ``enabled=False`` hides it everywhere (a caller's ``progress=False``); otherwise tqdm's
    own test (``disable=None``: hidden when its output stream is not a TTY) decides.
    """
    if "disable" in kwargs:
        raise TypeError("progress_bar takes enabled=, not disable=")
    return tqdm(iterable, disable=None if enabled else True, **kwargs)
