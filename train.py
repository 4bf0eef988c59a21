"""Train and evaluate the BCI's decoders: ``python train.py experiment=NAME key=value ...``.

Composes ``configs/train.yaml`` with Hydra, writes the resolved config into the run folder,
and hands over to the function named by ``cfg.runner`` (set by the experiment: called with
``(cfg, output_dir)``, it returns a result with a Markdown ``table`` and a scalar
``objective``, which ``main`` returns for sweeps). ``-m`` sweeps (``-m data.subjects=[1],[2]
seed=0,1``) give one folder per job under ``multirun/``.
"""

from __future__ import annotations

import os
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.utils import get_method
from omegaconf import DictConfig, OmegaConf

from bcirun.files import atomic_write_text


def wandb_offline() -> bool:
    """True unless a Weights & Biases account is configured (key, netrc or WANDB_MODE)."""
    if os.environ.get("WANDB_MODE") == "online" or os.environ.get("WANDB_API_KEY"):
        return False
    netrc = Path.home() / ".netrc"
    return not (netrc.is_file() and "api.wandb.ai" in netrc.read_text(errors="ignore"))


OmegaConf.register_new_resolver("wandb_offline", wandb_offline, replace=True)


@hydra.main(version_base="1.3", config_path="configs", config_name="train")
def main(cfg: DictConfig) -> float:
    output_dir = Path(HydraConfig.get().runtime.output_dir)
    atomic_write_text(output_dir / "config_resolved.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    torch.set_num_threads(cfg.num_threads)
    result = get_method(cfg.runner)(cfg, output_dir)
    print(f"\n{result.table}\noutputs: {output_dir}")
    return result.objective


if __name__ == "__main__":
    main()
