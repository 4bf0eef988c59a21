"""The commit a result names (oognet.provenance)."""

from __future__ import annotations

import subprocess

from oognet.provenance import code_version


def test_code_version_names_the_commit_and_uncommitted_changes(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    assert code_version(repo).startswith(f"unknown ({repo} is not a git checkout")

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(repo), *args], check=True,
                              capture_output=True, text=True).stdout.strip()

    git("init", "-q")
    (repo / "f.txt").write_text("a")
    git("add", "f.txt")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    head = git("rev-parse", "HEAD")
    assert len(head) == 40 and code_version(repo) == head
    (repo / "untracked.txt").write_text("ignored")
    assert code_version(repo) == head
    (repo / "f.txt").write_text("b")
    assert code_version(repo) == f"{head}+uncommitted changes"
