"""Compose the project's Hydra configuration outside ``train.py`` (scripts, tests), set up as
a run in ``output_dir`` would see it.

The configuration folder is found without assuming where the package is installed: the
``BCI_GRASP_CONFIGS`` environment variable, else ``configs/`` of the checkout holding this
code (an editable install), else the first ``configs/`` above the working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

from bcirun.provenance import find_checkout

CONFIGS_ENV = "BCI_GRASP_CONFIGS"


def _has_train_yaml(folder: Path) -> bool:
    return (folder / "train.yaml").is_file()


def find_configs() -> Path:
    """The project's ``configs/`` folder (see the module docstring for the search order).

    Raises ``FileNotFoundError`` naming each place looked at and the fix.
    """
    looked = []
    if os.environ.get(CONFIGS_ENV):
        env = Path(os.environ[CONFIGS_ENV]).expanduser()
        if _has_train_yaml(env):
            return env
        raise FileNotFoundError(f"{CONFIGS_ENV}={env} has no train.yaml")
    checkout = find_checkout()
    if checkout is not None:
        if _has_train_yaml(checkout / "configs"):
            return checkout / "configs"
        looked.append(str(checkout / "configs"))
    for folder in (Path.cwd(), *Path.cwd().parents):
        if _has_train_yaml(folder / "configs"):
            return folder / "configs"
    looked.append(f"configs/ above {Path.cwd()}")
    raise FileNotFoundError(
        f"the project's configs/train.yaml was not found (looked in: {', '.join(looked)}); "
        f"run from the bci-grasp checkout or set {CONFIGS_ENV}=/path/to/configs")


def compose_run_config(overrides: list[str], output_dir: str | Path,
                       config_dir: str | Path | None = None) -> DictConfig:
    """``configs/train.yaml`` with ``overrides``, as ``train.py`` would compose it for a run
    in ``output_dir``: ``${hydra:runtime.output_dir}`` resolves to ``output_dir``.

    Parameters
    ----------
    overrides : list of str
        Hydra overrides (``experiment=NAME``, ``key=value``).
    output_dir : str or Path
        The run folder the configuration's paths resolve into.
    config_dir : str or Path, optional
        The configuration folder; default :func:`find_configs`.

    Returns
    -------
    DictConfig
        The composed configuration, with its ``hydra`` node.
    """
    config_dir = Path(config_dir) if config_dir is not None else find_configs()
    if not _has_train_yaml(config_dir):
        raise FileNotFoundError(f"{config_dir}/train.yaml not found: pass the project's "
                                f"configs/ folder")
    with initialize_config_dir(str(config_dir.resolve()), version_base="1.3"):
        cfg = compose("train", overrides=[*overrides, f"hydra.run.dir={output_dir}"],
                      return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir)
    HydraConfig.instance().set_config(cfg)
    return cfg
