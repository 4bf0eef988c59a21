"""Compose the project's Hydra configuration outside ``train.py`` (scripts, tests), set up
as a run in ``output_dir`` would see it."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, open_dict

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def compose_run_config(overrides: list[str], output_dir: str | Path,
                       config_dir: str | Path = CONFIGS) -> DictConfig:
    """``configs/train.yaml`` with ``overrides``; ``${hydra:runtime.output_dir}`` resolves to
    ``output_dir`` (an editable install keeps ``configs/`` beside ``src/``)."""
    config_dir = Path(config_dir)
    if not (config_dir / "train.yaml").is_file():
        raise FileNotFoundError(f"{config_dir}/train.yaml not found: pass config_dir")
    with initialize_config_dir(str(config_dir), version_base="1.3"):
        cfg = compose("train", overrides=[*overrides, f"hydra.run.dir={output_dir}"],
                      return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(output_dir)
    HydraConfig.instance().set_config(cfg)
    return cfg
