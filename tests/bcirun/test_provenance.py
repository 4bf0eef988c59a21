"""The commit a result names, the library versions and CPU it ran with, and the run record
of a script (:mod:`bcirun.provenance`)."""

from __future__ import annotations

import json
import platform
import subprocess

import numpy as np
import torch

from bcirun import provenance
from bcirun.provenance import code_version, cpu_model, find_checkout, package_versions, run_record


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
    (repo / ".gitignore").write_text("outputs/\n")
    git("add", ".gitignore")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "two")
    head = git("rev-parse", "HEAD")
    (repo / "outputs").mkdir()
    (repo / "outputs" / "table.csv").write_text("an ignored output")
    assert code_version(repo) == head
    (repo / "new_module.py").write_text("uncommitted code")
    assert code_version(repo) == f"{head}+uncommitted changes"
    (repo / "new_module.py").unlink()
    (repo / "f.txt").write_text("b")
    assert code_version(repo) == f"{head}+uncommitted changes"


def test_the_checkout_is_found_by_walking_up_to_git(tmp_path):
    (tmp_path / "repo" / ".git").mkdir(parents=True)
    inner = tmp_path / "repo" / "src" / "pkg"
    inner.mkdir(parents=True)
    assert find_checkout(inner) == tmp_path / "repo"
    assert find_checkout(tmp_path) != tmp_path / "repo"  # a folder beside .git is not in it


def test_outside_a_checkout_the_installed_version_is_named(monkeypatch):
    monkeypatch.setattr(provenance, "find_checkout", lambda start=None: None)
    assert code_version().startswith("unknown (no git checkout; bci-grasp ")


def test_package_versions_name_what_is_missing():
    versions = package_versions(("numpy", "no-such-package-here"))
    assert versions == {"python": platform.python_version(), "numpy": np.__version__,
                        "no-such-package-here": "absent"}


def test_cpu_model_names_generation_and_kernels(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\ncpu family\t: 25\nmodel\t\t: 17\n"
                    "model name\t: AMD EPYC\nprocessor\t: 1\nmodel name\t: other\n")
    kernels = torch.backends.cpu.get_cpu_capability()
    assert cpu_model(info) == f"AMD EPYC (family 25, model 17; torch kernels {kernels})"
    assert cpu_model(tmp_path / "absent").endswith(f"(torch kernels {kernels})")


def test_run_record_keeps_seed_arguments_and_code_version(tmp_path):
    record = run_record({"seed": 3, "out": tmp_path, "runs": [tmp_path / "a", "b"]}, rows=2)
    assert record["seed"] == 3 and record["rows"] == 2
    assert record["arguments"] == {"seed": 3, "out": str(tmp_path),
                                   "runs": [str(tmp_path / "a"), "b"]}
    assert record["code_version"] == code_version()
    assert record["cpu"] == cpu_model() and "torch kernels" in record["cpu"]
    assert json.loads(json.dumps(record)) == record  # JSON as it is, nothing lost
    assert run_record({"out": "x"})["seed"] is None
