"""bcirun.config: the configuration folder is found from the environment, the checkout or
the working directory, and a composed run resolves its paths into its output folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from bcirun.config import CONFIGS_ENV, compose_run_config, find_configs


def test_the_checkout_configs_are_found(monkeypatch):
    monkeypatch.delenv(CONFIGS_ENV, raising=False)
    assert (find_configs() / "train.yaml").is_file()


def test_the_environment_variable_wins_and_is_checked(monkeypatch, tmp_path):
    (tmp_path / "train.yaml").write_text("x: 1\n")
    monkeypatch.setenv(CONFIGS_ENV, str(tmp_path))
    assert find_configs() == tmp_path
    monkeypatch.setenv(CONFIGS_ENV, str(tmp_path / "missing"))
    with pytest.raises(FileNotFoundError, match="no train.yaml"):
        find_configs()


def test_a_composed_run_resolves_into_its_output_dir(tmp_path):
    cfg = compose_run_config(["seed=7"], tmp_path)
    assert cfg.seed == 7
    assert Path(cfg.hydra.runtime.output_dir) == tmp_path


def test_a_folder_without_train_yaml_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="train.yaml not found"):
        compose_run_config([], tmp_path, config_dir=tmp_path)
