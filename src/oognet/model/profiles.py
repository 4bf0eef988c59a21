"""OOGNet's architecture profiles: the sizes of each backbone's network (input size, anchors,
head widths, proposals, ROI sampling, stride of the merged map).

They live in one place, ``configs/model/oognet_profile/<backbone>.yaml``, which a Hydra run
composes into ``model.backbone`` and ``model.profile`` and which :func:`oognet.model.oognet`
reads here for its defaults when it is called from Python.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from bcirun.config import find_configs

PROFILE_GROUP = Path("model") / "oognet_profile"


def profile_folder() -> Path:
    """The folder of the profile files (``configs/model/oognet_profile``)."""
    return find_configs() / PROFILE_GROUP


def profile_names() -> tuple[str, ...]:
    """The backbones that have a profile, sorted."""
    return tuple(sorted(p.stem for p in profile_folder().glob("*.yaml")))


@cache
def _load(backbone: str) -> tuple[tuple[str, Any], ...]:
    path = profile_folder() / f"{backbone}.yaml"
    if not path.is_file():
        raise ValueError(f"backbone must be one of {profile_names()}, got {backbone!r}")
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    if not isinstance(node, dict) or node.get("backbone") != backbone \
            or not isinstance(node.get("profile"), dict):
        raise ValueError(f"{path}: needs backbone: {backbone} and a profile: mapping")
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in node["profile"].items())


def profile_sizes(backbone: str) -> dict[str, Any]:
    """The sizes of ``backbone``'s profile, in file order (lists as tuples).

    Parameters
    ----------
    backbone : str
        ``"resnet101"`` (the thesis) or ``"resnet18"`` (the CPU profile), the name of a file
        of ``configs/model/oognet_profile``.

    Returns
    -------
    dict
        Keyword arguments of :func:`oognet.model.oognet` (``min_size``, ``anchor_sizes``, ...).
    """
    return dict(_load(backbone))
