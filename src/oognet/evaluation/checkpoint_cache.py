"""Trained models of Table 4.4 kept on disk: a checkpoint is loaded instead of training only
when it was trained with the same settings (its ``spec``), otherwise the run stops and names
the settings that differ, so that a table never mixes models of two budgets."""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from bcirun.files import atomic_write, atomic_write_text
from oognet.curves import epoch_mean_losses
from oognet.model import load_oognet
from oognet.training.grasp import run_grasp_experiment


@dataclass
class Trained:
    """A model ready to score, how long it trained (s), whether it came from a checkpoint,
    and its mean training loss per epoch."""

    model: nn.Module
    train_s: float
    loaded: bool
    history: list[float]


def plain_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` as JSON would give it back (tuples -> lists), for comparisons."""
    return json.loads(json.dumps(spec))


def check_spec(path: Path, stored: dict[str, Any], spec: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the differing keys unless ``stored == spec``."""
    if stored != spec:
        diff = sorted(k for k in set(stored) | set(spec) if stored.get(k) != spec.get(k))
        raise ValueError(f"{path} was trained with other settings ({', '.join(diff)}); delete "
                         f"it or pass another --checkpoint-dir")


def load_or_train(path: Path, spec: dict[str, Any], build: Callable[[], nn.Module],
                  train: Callable[[nn.Module], list[float]], device: str) -> Trained:
    """The model of ``spec`` from the checkpoint at ``path``, or trained and saved there.

    Parameters
    ----------
    path : Path
        The checkpoint (``spec``, ``state_dict``, ``history``, ``train_s``).
    spec : dict
        The settings the model trains with; ``spec["seed"]`` seeds its initial weights.
    build : callable
        A new, untrained model.
    train : callable
        Trains the model in place and returns its mean loss per epoch.
    device : str
        Where the model is put.

    Returns
    -------
    Trained
        The model in eval mode.
    """
    spec = plain_spec(spec)
    torch.manual_seed(spec["seed"])  # the initial weights
    model = build().to(device)
    if path.is_file():
        payload = torch.load(path, map_location=device, weights_only=True)
        check_spec(path, payload["spec"], spec)
        model.load_state_dict(payload["state_dict"])
        print(f"loaded {path}")
        return Trained(model.eval(), payload["train_s"], True, payload["history"])
    start = time.perf_counter()
    history = train(model)
    train_s = time.perf_counter() - start
    payload = {"spec": spec, "state_dict": model.state_dict(), "history": history,
               "train_s": train_s}
    atomic_write(path, lambda p: torch.save(payload, p))
    return Trained(model.eval(), train_s, False, history)


def load_or_train_oognet(ckpt_dir: Path, name: str, spec: dict[str, Any], cfg: Any,
                         run_dir: Path, device: str) -> tuple[Trained, dict[str, Any] | None]:
    """OOGNet from ``ckpt_dir/<name>.pt`` (with its settings and per-epoch training loss in
    ``<name>.json``; files written before the loss was kept load with none), or trained by
    ``run_grasp_experiment`` in ``run_dir`` and copied there; with the run's metrics row
    (``None`` when loaded)."""
    spec = plain_spec(spec)
    path, meta_path = ckpt_dir / f"{name}.pt", ckpt_dir / f"{name}.json"
    if path.is_file() and meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        check_spec(path, meta["spec"], spec)
        print(f"loaded {path}")
        return Trained(load_oognet(path).to(device), meta["train_s"], True,
                       meta.get("history", [])), None
    result = run_grasp_experiment(cfg, run_dir)
    atomic_write(path, lambda p: shutil.copyfile(result.row["export"], p))
    history = epoch_mean_losses(run_dir / "logs")
    atomic_write_text(meta_path, json.dumps(
        {"spec": spec, "train_s": result.row["train_s"], "history": history}, indent=2))
    return Trained(load_oognet(path).to(device), result.row["train_s"], False,
                   history), result.row
