"""DDP for real, on the CPU: ``train.py ... trainer=ddp trainer.accelerator=cpu
trainer.devices=2`` (gloo) trains an EEG decoder and OOGNet's CPU profile with two processes;
both ranks end with the same weights, evaluation covers the whole test set once, and the run
folder holds one row per fit. The SLURM launcher config composes.

What the ranks did is read from a probe: a Lightning callback registered through Lightning's
entry point group ``lightning.pytorch.callbacks_factory`` by a throw-away distribution on
``PYTHONPATH``, so ``train.py`` runs unchanged and Lightning's copies of it (rank 1) load the
probe too. Per rank it appends to ``rank<r>.jsonl`` the SHA-256 of every parameter when
training starts and ends, of the whole state when testing starts, and what each evaluation
counted (the EEG confusion matrix, OOGNet's ground-truth objects per class).
"""

from __future__ import annotations

import csv
import json
import os
import socket
import subprocess
import sys
from collections import Counter
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from hydra.utils import instantiate
from torch import distributed as dist
from torch import multiprocessing as mp
from torch.utils.data import DataLoader, DistributedSampler

from bcirun.config import compose_run_config
from bcirun.distributed import gather_in_dataset_order
from eegnets.decoder import EEGDecoder
from eegnets.epochs import Paradigm, load_subject_epochs
from eegnets.metrics import confusion_matrix
from oognet.data.datamodule import build_datamodule
from oognet.data.format import load_annotations

ROOT = Path(__file__).resolve().parents[1]
DDP_CPU = ["trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2",
           "trainer.sync_batchnorm=false", "num_threads=1"]
# 15 test trials (3 classes x 5) and 3 validation trials: odd, so DistributedSampler repeats
# one trial on rank 1 and the gathering must drop it.
EEG_SMALL = ["runs=1", "data.subjects=[1]", "data.source.n_sessions=2",
             "data.source.trials_per_session=15", "trainer.max_epochs=2"]
# OOGNet's CPU profile at 64 px on 8 scenes split 2 training / 3 validation / 3 test images
# (one image per rank and step; odd evaluation sets, so rank 1 gets a repeated image): one
# RPN epoch, one end-to-end epoch.
OOGNET_SMALL = ["model.profile.min_size=64", "model.profile.max_size=96",
                "model.profile.rois_per_image=32", "data.train_fraction=0.6",
                "data.val_fraction=0.5", "data.batch_size=1", "data.num_workers=0",
                "model.epochs.rpn=1", "model.epochs.end_to_end=1",
                "trainer.enable_progress_bar=false"]

PROBE = '''"""DDP probe of tests/test_ddp.py (written by the test)."""
import hashlib
import json
import os

from lightning.pytorch import Callback


def digests(named_tensors):
    return {name: hashlib.sha256(t.detach().cpu().contiguous().numpy().tobytes()).hexdigest()
            for name, t in named_tensors}


def evaluated(module):
    confusion = getattr(module, "test_confusion_", None)
    if confusion is not None:
        return {"confusion": confusion.tolist()}
    evaluation = getattr(module, "evaluation", None)
    if evaluation is not None:
        return {"n_ground_truth": {str(k): int(v) for k, v in evaluation.n_ground_truth.items()}}
    return {}


class Probe(Callback):
    def write(self, trainer, event, **record):
        path = os.path.join(os.environ["DDP_PROBE_DIR"], f"rank{trainer.global_rank}.jsonl")
        with open(path, "a") as f:
            f.write(json.dumps({"event": event, **record}) + "\\n")

    def on_train_start(self, trainer, pl_module):
        self.write(trainer, "train_start", params=digests(pl_module.named_parameters()))

    def on_train_end(self, trainer, pl_module):
        self.write(trainer, "train_end", params=digests(pl_module.named_parameters()))

    def on_validation_end(self, trainer, pl_module):
        if getattr(pl_module, "evaluation", None) is not None:
            self.write(trainer, "val", **evaluated(pl_module))

    def on_test_start(self, trainer, pl_module):
        self.write(trainer, "test_start", state=digests(pl_module.state_dict().items()))

    def on_test_end(self, trainer, pl_module):
        self.write(trainer, "test", **evaluated(pl_module))


def callbacks():
    return [Probe()] if os.environ.get("DDP_PROBE_DIR") else []
'''


def _install_probe(folder: Path) -> Path:
    """A distribution ``ddp_probe`` in ``folder`` whose entry point hands Lightning the probe."""
    folder.mkdir(parents=True)
    (folder / "ddp_probe.py").write_text(PROBE)
    info = folder / "ddp_probe-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ddp-probe\nVersion: 0\n")
    (info / "entry_points.txt").write_text(
        "[lightning.pytorch.callbacks_factory]\nddp_probe = ddp_probe:callbacks\n")
    return folder


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _slurm_task_env(rank: int, port: int) -> dict[str, str]:
    """What SLURM sets for task ``rank`` of a 2-task job step on one node (srun), as Lightning's
    SLURMEnvironment reads it."""
    return {"SLURM_NTASKS": "2", "SLURM_NTASKS_PER_NODE": "2", "SLURM_PROCID": str(rank),
            "SLURM_LOCALID": str(rank), "SLURM_NODEID": "0", "SLURM_JOB_ID": "4242",
            "SLURM_JOB_NAME": "train", "SLURM_NODELIST": "localhost", "MASTER_PORT": str(port)}


def _train_ddp(args: list[str], tmp_path: Path, slurm: bool = False
               ) -> tuple[Path, list[list[dict]], str]:
    """Run ``train.py args`` with the probe; the run folder, each rank's probe records and the
    ranks' stdout. ``slurm``: start both ranks here, as srun would (Lightning starts rank 1
    otherwise)."""
    out, probe_out = tmp_path / "run", tmp_path / "probe"
    probe_out.mkdir()
    probe = _install_probe(tmp_path / "probe_pkg")
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1",
           "DDP_PROBE_DIR": str(probe_out),
           "PYTHONPATH": os.pathsep.join([str(probe), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, str(ROOT / "train.py"), *args, *DDP_CPU, f"hydra.run.dir={out}"]
    port = _free_port()
    envs = [{**env, **_slurm_task_env(rank, port)} for rank in (0, 1)] if slurm else [env]
    procs = [subprocess.Popen(command, cwd=tmp_path, env=e, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for e in envs]
    try:
        outputs = [proc.communicate(timeout=400) for proc in procs]
    finally:
        for proc in procs:
            proc.kill()   # no-op for a finished process
    for proc, (_, stderr) in zip(procs, outputs, strict=True):
        assert proc.returncode == 0, stderr[-4000:]
    ranks = []
    for rank in (0, 1):
        path = probe_out / f"rank{rank}.jsonl"
        assert path.is_file(), f"rank {rank} left no probe records: {outputs[0][1][-2000:]}"
        ranks.append([json.loads(line) for line in path.read_text().splitlines()])
    return out, ranks, "".join(stdout for stdout, _ in outputs)


def _rows(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


def _events(records: list[dict], event: str) -> list[dict]:
    return [r for r in records if r["event"] == event]


def _check_same_weights(ranks: list[list[dict]], n_fits: int) -> None:
    """Both ranks recorded the same events, digests and counts; training moved the weights."""
    rank0, rank1 = ranks
    assert [r["event"] for r in rank0] == [r["event"] for r in rank1]
    assert rank0 == rank1   # every digest and every evaluation, event by event
    starts, ends = _events(rank0, "train_start"), _events(rank0, "train_end")
    assert len(starts) == len(ends) == n_fits
    for start, end in zip(starts, ends, strict=True):
        changed = [k for k in start["params"] if start["params"][k] != end["params"][k]]
        assert changed, "training left every parameter unchanged"


@pytest.mark.parametrize("slurm", [False, True], ids=["lightning_starts_rank_1", "srun_like"])
def test_eeg_decoder_trains_with_two_processes(slurm, tmp_path):
    out, ranks, _ = _train_ddp(["experiment=mi_csp_cnn", *EEG_SMALL], tmp_path, slurm)
    _check_same_weights(ranks, n_fits=1)
    (row,) = _rows(out / "metrics.csv")          # one row per fit, not one per rank
    assert int(row["n_test"]) == 15 and int(row["n_val"]) == 3
    (test,) = _events(ranks[0], "test")
    confusion = np.array(test["confusion"])
    # The whole test set once: 15 trials, not rank 0's 8 nor the 16 the sampler hands out.
    assert confusion.sum() == 15
    with (out / "confusion_matrix.csv").open() as f:
        written = np.array([[int(v) for k, v in r.items() if k != "true"]
                            for r in csv.DictReader(f)])
    np.testing.assert_array_equal(written, confusion)
    assert float(row["ca"]) == pytest.approx(100 * np.trace(confusion[:, :3]) / 15, abs=0.01)

    # The same checkpoint in one process gives the same confusion matrix.
    cfg = compose_run_config(["experiment=mi_csp_cnn", *EEG_SMALL], tmp_path / "again")
    epochs = load_subject_epochs(instantiate(cfg.data.source), 1,
                                 Paradigm.from_config(cfg.data.paradigm))
    held_out = epochs.session == int(row["held_out"])
    decoder = EEGDecoder.load_from_checkpoint(row["checkpoint"], map_location="cpu")
    pred = decoder.decide(decoder.predict_proba(epochs.X[held_out])).numpy()
    np.testing.assert_array_equal(confusion_matrix(epochs.y[held_out], pred, 3), confusion)


@pytest.fixture(scope="module")
def tiny_grasp_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """8 scenes rendered by the dataset generator (pybullet, a few seconds)."""
    from oognet.sim.generate import generate_dataset

    root = tmp_path_factory.mktemp("grasp") / "tiny"
    generate_dataset(root, n_images=8, seed=0, progress=False, n_preview=0)
    return root


def _objects_per_class(root: Path, image_ids: list[int]) -> dict[str, int]:
    """Annotated objects per category id (as strings) in the images ``image_ids``."""
    anns = load_annotations(root)["annotations"]
    return dict(Counter(str(a["category_id"]) for a in anns if a["image_id"] in set(image_ids)))


def test_oognet_cpu_profile_trains_with_two_processes(tiny_grasp_root, tmp_path):
    args = ["experiment=oognet_cpu", f"data.root={tiny_grasp_root}", *OOGNET_SMALL]
    out, ranks, stdout = _train_ddp(args, tmp_path)
    _check_same_weights(ranks, n_fits=2)          # the RPN stage, then end to end
    (row,) = _rows(out / "metrics.csv")
    assert stdout.count("| Model | mAPg (%) |") == 1   # rank 1 stopped before the table
    for name in ("oognet.pt", "oognet.torchscript.pt", "checkpoints/best.ckpt", "results.md"):
        assert (out / name).is_file(), name
    cfg = compose_run_config(args, tmp_path / "again")
    data = build_datamodule(cfg.data, cfg.seed)
    data.setup("fit")
    assert (int(row["n_val"]), int(row["n_test"])) == (len(data.val_set), len(data.test_set))
    assert (len(data.train_set), len(data.val_set), len(data.test_set)) == (2, 3, 3)
    # Each evaluation counted the objects of the whole validation / test set, each image once.
    (val,) = _events(ranks[0], "val")           # the one end-to-end epoch's
    (test,) = _events(ranks[0], "test")
    assert val["n_ground_truth"] == _objects_per_class(tiny_grasp_root, data.val_set.image_ids)
    assert test["n_ground_truth"] == _objects_per_class(tiny_grasp_root, data.test_set.image_ids)


def _gather_worker(rank: int, init_file: str, results: str) -> None:
    """One of 2 gloo ranks: for 5 and 6 items, the items its DistributedSampler hands it, and
    what ``gather_in_dataset_order`` gathers from them."""
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=2)
    try:
        got = {}
        for n_items in (5, 6):
            items = list(range(n_items))
            loader = DataLoader(items, batch_size=2, sampler=DistributedSampler(
                items, num_replicas=2, rank=rank, shuffle=False))
            local = [(int(i), f"item {int(i)}") for batch in loader for i in batch]
            got[n_items] = {"local": local,
                            "gathered": gather_in_dataset_order(local, loader)}
        Path(results, f"rank{rank}.json").write_text(json.dumps(got))
    finally:
        dist.destroy_process_group()


def test_gathering_restores_the_dataset_order_without_repeats(tmp_path):
    mp.start_processes(_gather_worker, args=(str(tmp_path / "pg"), str(tmp_path)), nprocs=2,
                       start_method="spawn")
    for rank in (0, 1):
        got = json.loads((tmp_path / f"rank{rank}.json").read_text())
        for n_items in (5, 6):
            # DistributedSampler pads 5 items to 6 with item 0: rank 0 gets 0 2 4, rank 1 1 3 0.
            padded = [*range(n_items), *range(n_items)][:n_items + n_items % 2]
            assert [i for i, _ in got[str(n_items)]["local"]] == padded[rank::2]
            expected = [[i, f"item {i}"] for i in range(n_items)]
            assert got[str(n_items)]["gathered"] == expected


def test_gathering_is_a_no_op_in_one_process():
    local = [3, 1, 2]
    loader = DataLoader(local)
    assert gather_in_dataset_order(local, loader) is local


# The plugin, when installed, merges its schema under our file of the same name (and warns that
# Hydra may stop doing so; the file holds every key, so it works either way).
@pytest.mark.filterwarnings("ignore:(?s).*validated against ConfigStore schema:UserWarning")
def test_slurm_launcher_config_composes(tmp_path):
    cfg = compose_run_config(["experiment=oognet", "trainer=ddp", "seed=1",
                              "hydra/launcher=submitit_slurm", "hydra.launcher.partition=gpu",
                              "hydra.launcher.tasks_per_node=4", "hydra.launcher.gpus_per_node=4",
                              "hydra.launcher.timeout_min=600"], tmp_path)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == ("hydra_plugins.hydra_submitit_launcher.submitit_launcher."
                                 "SlurmLauncher")
    assert (launcher.partition, launcher.tasks_per_node, launcher.gpus_per_node,
            launcher.timeout_min) == ("gpu", 4, 4, 600)
    assert (launcher.nodes, launcher.cpus_per_task, launcher.mem_gb) == (1, 8, 32)
    assert launcher.submitit_folder == f"{cfg.hydra.sweep.dir}/.submitit/%j"
    assert cfg.hydra.sweep.dir.startswith("multirun/oognet/")
    assert cfg.trainer.strategy == "ddp" and cfg.seed == 1
    default = compose_run_config([], tmp_path)   # without the override: Hydra's own launcher
    assert "BasicLauncher" in default.hydra.launcher._target_


@pytest.mark.filterwarnings("ignore:(?s).*validated against ConfigStore schema:UserWarning")
def test_slurm_launcher_config_sets_every_key_of_the_plugin(tmp_path):
    """The file names every field of the installed plugin's SlurmQueueConf, so it still works
    where Hydra no longer merges the plugin's schema under a config of the same name."""
    plugin = pytest.importorskip("hydra_plugins.hydra_submitit_launcher.config")
    from hydra.utils import get_class
    from omegaconf import OmegaConf

    text = (ROOT / "configs" / "hydra" / "launcher" / "submitit_slurm.yaml").read_text()
    keys = set(OmegaConf.create(text))
    assert keys == {f.name for f in fields(plugin.SlurmQueueConf)}
    cfg = compose_run_config(["hydra/launcher=submitit_slurm"], tmp_path)
    assert get_class(cfg.hydra.launcher._target_).__name__ == "SlurmLauncher"


def test_submitit_sweep_runs_each_job(tmp_path):
    """``-m`` through submitit's local executor (the plugin's ``submitit_local``): the same
    pickled Hydra job that ``submitit_slurm`` hands to sbatch, run here as subprocesses."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = tmp_path / "sweep"
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "-m", "seed=0,7", "hydra/launcher=submitit_local",
         "hydra.launcher.timeout_min=10", "trainer.fast_dev_run=true", "runs=1",
         "data.subjects=[1]", "data.source.n_sessions=2", "data.source.trials_per_session=12",
         "num_threads=1", f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, proc.stderr[-4000:]
    seeds = sorted(int(_rows(sweep / job / "metrics.csv")[0]["seed"]) for job in ("0", "1"))
    assert seeds == [1000, 1007]
    assert (sweep / ".submitit").is_dir()   # submitit's job folders, as on a cluster
