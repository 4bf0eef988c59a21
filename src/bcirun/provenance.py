"""Where a result came from: the commit of the code that produced it, and the library
versions and CPU it ran with (a seeded run reproduces bit for bit on one machine, but not
always across library builds or CPUs)."""

from __future__ import annotations

import platform
import subprocess
from collections.abc import Mapping, Sequence
from datetime import datetime
from importlib import metadata
from pathlib import Path, PurePath
from typing import Any

# Packages whose builds change the numbers of a seeded run (augmentation, networks, scoring).
PROVENANCE_PACKAGES = ("torch", "torchvision", "numpy", "scipy", "opencv-python-headless",
                       "pycocotools", "lightning")


def find_checkout(start: Path | None = None) -> Path | None:
    """The git checkout holding ``start`` (default: this file, which lies in the checkout for
    an editable install), found by walking up to a folder with ``.git``; ``None`` outside one."""
    start = (start or Path(__file__)).resolve()
    for folder in (start, *start.parents):
        if (folder / ".git").exists():
            return folder
    return None


def code_version(repo: Path | None = None) -> str:
    """The commit of checkout ``repo`` (default: the one holding this code, else the one
    holding the working directory), with ``+uncommitted changes`` when the checkout differs
    from it: a changed tracked file, or a new file git does not ignore (new code not yet
    committed). Outside a git checkout: the installed package version, marked as such. Ties a
    table to the code that produced it."""
    repo = repo or find_checkout() or find_checkout(Path.cwd())
    if repo is None:
        try:
            version = metadata.version("bci-grasp")
        except metadata.PackageNotFoundError:
            version = "not installed"
        return f"unknown (no git checkout; bci-grasp {version})"
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain"], check=True,
                               capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError) as exc:
        return f"unknown ({repo} is not a git checkout: {exc})"
    return f"{head}+uncommitted changes" if dirty else head


def package_versions(packages: Sequence[str] = PROVENANCE_PACKAGES) -> dict[str, str]:
    """Python's version and that of each of ``packages`` (``"absent"`` when not installed),
    as a run record keeps them."""
    versions = {"python": platform.python_version()}
    for name in packages:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "absent"
    return versions


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name, family and model from ``cpuinfo`` (Linux; else what
    :mod:`platform` knows) and the vector instructions torch's CPU kernels use: one model name
    covers generations whose kernels sum in other orders (e.g. "AMD EPYC", AVX2 or AVX512).
    Without torch the kernels read ``torch kernels unknown``."""
    fields: dict[str, str] = {}
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    name = fields.get("model name") or platform.processor() or platform.machine()
    generation = (f"family {fields['cpu family']}, model {fields['model']}; "
                  if "cpu family" in fields and "model" in fields else "")
    try:
        import torch

        kernels = torch.backends.cpu.get_cpu_capability()
    except ImportError:
        kernels = "unknown"
    return f"{name} ({generation}torch kernels {kernels})"


def run_record(arguments: Mapping[str, Any], **extra: Any) -> dict[str, Any]:
    """The JSON run record a script writes beside its results: the seed (``arguments["seed"]``,
    ``None`` for a script without one), the arguments (paths as text), the code version
    (:func:`code_version`), when it was written, the CPU (:func:`cpu_model`: timings and
    float sums depend on it), and ``extra`` fields."""
    plain = {k: str(v) if isinstance(v, PurePath) else
             [str(x) if isinstance(x, PurePath) else x for x in v] if isinstance(v, list) else v
             for k, v in arguments.items()}
    return {"seed": arguments.get("seed"), "arguments": plain, "code_version": code_version(),
            "written": datetime.now().isoformat(timespec="seconds"), "cpu": cpu_model(), **extra}
