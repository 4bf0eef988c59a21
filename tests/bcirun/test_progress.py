"""The progress bar writes its frames to a terminal only."""

from __future__ import annotations

import io

import pytest

from bcirun.progress import progress_bar


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def frames(stream: io.StringIO, enabled: bool = True) -> str:
    for _ in progress_bar(range(3), enabled=enabled, desc="work", file=stream):
        pass
    return stream.getvalue()


def test_bar_is_drawn_on_a_terminal() -> None:
    assert "work" in frames(FakeTerminal())
    assert "3/3" in frames(FakeTerminal())


def test_bar_is_quiet_in_a_log_file_and_when_disabled() -> None:
    assert frames(io.StringIO()) == ""
    assert frames(FakeTerminal(), enabled=False) == ""


def test_disable_keyword_is_refused() -> None:
    with pytest.raises(TypeError, match="enabled="):
        progress_bar(range(3), disable=False)
