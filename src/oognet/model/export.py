"""Saving, exporting and loading OOGNet (thesis 4.4) for use outside training.

Shapes: ``H`` x ``W`` the input image, ``R`` detections.

Two files, both written to a temporary sibling and renamed into place (``os.replace``), so a
crash never leaves a half-written file under the final name:

* the **checkpoint** (:func:`save_oognet`, ``torch.save``): the factory config, the state dict
  (with the target normalisation buffers of the ROI heads, 4.4.3), the class names, the image
  normalisation, the input convention and optionally the resolved run config. Rebuilt with
  :func:`load_oognet`; needs this package.
* the **exported program** (:func:`export_oognet`, TorchScript by ``torch.jit.script``): the
  inference path as a self-contained program, called like OOGNet in eval mode,
  ``program(rgb, depth)`` with lists of ``(3, H, W)`` uint8 images. The same metadata is
  embedded as the extra file ``oognet.json``. (``torch.export`` cannot take the model:
  torchvision's NMS has data-dependent output sizes.)

:func:`load_grasp_detector` opens either file and returns a :class:`GraspDetector`, which takes
a camera's RGB image and depth in metres, preprocesses them as the dataset does (4.6.2) and
returns :class:`ObjectGrasp` records. The online system uses this loader.
"""

from __future__ import annotations

import contextlib
import copy
import json
import os
import pickle
import warnings
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from bcirun.files import atomic_write
from oognet.data.dataset import depth_to_3channel
from oognet.model.inference import optimise_for_inference
from oognet.model.model import OOGNet, merge_rgbd, oognet

CHECKPOINT_FORMAT = "oognet-checkpoint/2"
# /1 (before class names, normalisation and run config were stored) still loads.
READABLE_CHECKPOINT_FORMATS = ("oognet-checkpoint/1", CHECKPOINT_FORMAT)
PROGRAM_FORMAT = "oognet-torchscript/1"
METADATA_FILE = "oognet.json"  # extra file inside the TorchScript archive

# What the model takes and returns; stored with every file for consumers of the program.
INPUT_CONVENTION = {
    "call": "program(rgb: list[Tensor], depth: list[Tensor]) -> list[dict[str, Tensor]]",
    "rgb": "uint8 (3, H, W), RGB order, 0-255",
    "depth": "uint8 (3, H, W): oognet.data.dataset.depth_to_3channel of the depth in metres "
             "(NaN holes -> 0, scaled to 0-255 by the image's largest depth, grey repeated "
             "3 times; thesis 4.6.2)",
    "outputs": "per image: boxes (R, 4) x1y1x2y2 px, labels (R,) int64 in 1..K (class_names"
               "[label - 1]), scores (R,) descending, grasps (R, 5) x, y, w, h px and theta "
               "rad, all in the input image's pixels",
}


@contextlib.contextmanager
def _torchscript() -> Iterator[None]:
    """Silence the deprecation notice of ``torch.jit`` (it points to ``torch.export``, which
    cannot take the detection model: NMS has data-dependent output sizes)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=FutureWarning, module=r"torch\.jit")
        yield


def _metadata(model: OOGNet, run_config: dict[str, Any] | None) -> dict[str, Any]:
    """Everything but the weights: config, class names, normalisation, input convention."""
    if not isinstance(model, OOGNet):
        raise TypeError(f"model must be an OOGNet, got {type(model).__name__}")
    if not model.config:
        raise ValueError("model has no config; build it with oognet.model.oognet()")
    heads = model.roi_heads
    return {"config": model.config, "class_names": model.config.get("class_names"),
            "normalisation": {
                "image_mean": list(model.transform.image_mean),
                "image_std": list(model.transform.image_std),
                **{name: getattr(heads, name).tolist()
                   for name in ("box_mean", "box_std", "grasp_mean", "grasp_std")}},
            "input": INPUT_CONVENTION, "run_config": run_config}


def save_oognet(model: OOGNet, path: str | os.PathLike[str],
                run_config: dict[str, Any] | None = None) -> Path:
    """Write ``model``'s checkpoint to ``path`` atomically (see the module docstring).

    ``run_config`` is the resolved run configuration (plain containers, e.g.
    ``OmegaConf.to_container(cfg, resolve=True)``), kept for provenance.
    """
    payload = {"format": CHECKPOINT_FORMAT, **_metadata(model, run_config),
               "state_dict": model.state_dict()}
    return atomic_write(path, lambda tmp: torch.save(payload, tmp))


def load_torch_file(path: Path, map_location: str | torch.device = "cpu") -> Any:
    """``torch.load`` (tensors and plain containers only) with errors that name the file."""
    try:
        return torch.load(path, map_location=map_location, weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, EOFError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path}: cannot read it as a PyTorch file (corrupt or truncated?): "
                         f"{err}") from err


def read_checkpoint(path: str | os.PathLike[str],
                    map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The payload of a checkpoint written by :func:`save_oognet`, format checked."""
    path = Path(path)
    payload = load_torch_file(path, map_location)
    fmt = payload.get("format") if isinstance(payload, dict) else None
    if fmt not in READABLE_CHECKPOINT_FORMATS:
        raise ValueError(f"{path}: not an OOGNet checkpoint (format {fmt!r}; this code reads "
                         f"{READABLE_CHECKPOINT_FORMATS})")
    return payload


def load_oognet(path: str | os.PathLike[str], map_location: str | torch.device = "cpu",
                ) -> OOGNet:
    """Rebuild the model saved by :func:`save_oognet`, in eval mode. No ResNet weights file is
    needed: every weight comes from the checkpoint.

    Parameters
    ----------
    path : str or PathLike
        The checkpoint (a run's ``oognet.pt``).
    map_location : str or torch.device
        Where the tensors are loaded.

    Returns
    -------
    OOGNet
        Rebuilt by :func:`oognet.model.oognet` from the stored config, with the stored
        weights and target statistics.
    """
    return _model_from(read_checkpoint(path, map_location))


def _model_from(payload: dict[str, Any]) -> OOGNet:
    """The eval-mode model of a checkpoint payload."""
    model = oognet(**payload["config"], pretrained=False)
    model.load_state_dict(payload["state_dict"])
    return model.eval()


class _DetectionProgram(nn.Module):
    """The exported entry point: ``(rgb, depth)`` lists -> OOGNet's eval outputs."""

    def __init__(self, model: OOGNet) -> None:
        super().__init__()
        self.model = model

    def forward(self, rgb: list[Tensor], depth: list[Tensor]) -> list[dict[str, Tensor]]:
        if len(rgb) != len(depth):
            raise ValueError("need one depth image per RGB image")
        return self.model.detect([merge_rgbd(rgb[i], depth[i]) for i in range(len(rgb))])


def _example_inputs(size: tuple[int, int], seed: int = 0) -> tuple[list[Tensor], list[Tensor]]:
    """A seeded random RGB and depth image of ``size`` (h, w), uint8 ``(3, h, w)``."""
    g = torch.Generator().manual_seed(seed)
    rgb = torch.randint(0, 256, (3, *size), generator=g, dtype=torch.uint8)
    grey = torch.randint(0, 256, (1, *size), generator=g, dtype=torch.uint8)
    return [rgb], [grey.expand(3, -1, -1).contiguous()]


def _same_detections(a: list[dict[str, Tensor]], b: list[dict[str, Tensor]]) -> bool:
    return len(a) == len(b) and all(
        da.keys() == db.keys() and all(da[k].shape == db[k].shape and torch.allclose(
            da[k].float(), db[k].float(), atol=1e-4) for k in da)
        for da, db in zip(a, b, strict=True))


def export_oognet(model: OOGNet, path: str | os.PathLike[str],
                  example_size: tuple[int, int] = (480, 640),
                  run_config: dict[str, Any] | None = None) -> Path:
    """Export ``model``'s inference path as a TorchScript program to ``path``, atomically.

    ``model`` is copied (to CPU, eval mode) and scripted; it is not changed. Before writing,
    the program and the eager model are run on a seeded random image of ``example_size``
    (h, w) pixels and must agree, else ``RuntimeError``. The metadata of :func:`save_oognet`
    (plus ``example_size``) is embedded as the extra file ``oognet.json``.
    """
    meta = {"format": PROGRAM_FORMAT, **_metadata(model, run_config),
            "example_size": [int(s) for s in example_size]}
    eager = copy.deepcopy(model).cpu().eval()
    with _torchscript():
        program = torch.jit.script(_DetectionProgram(copy.deepcopy(eager)))
    rgb, depth = _example_inputs(tuple(example_size))
    with torch.no_grad():
        if not _same_detections(eager(rgb, depth), program(rgb, depth)):
            raise RuntimeError("the scripted program and the eager model disagree on the "
                               f"example image of {tuple(example_size)} px; not exported")
    extra = {METADATA_FILE: json.dumps(meta)}

    def write(tmp: Path) -> None:
        with _torchscript():
            torch.jit.save(program, str(tmp), _extra_files=extra)

    return atomic_write(path, write)


@dataclass(frozen=True)
class ObjectGrasp:
    """One detected object and its grasp, in the pixels of the input image.

    ``box``: x1, y1, x2, y2 px. ``grasp``: centre x, y px, opening w px, plate height h px,
    θ rad from the image +x axis towards +y (eq. 4.7, Fig. 4.4). ``label`` is 1..K and
    ``class_name`` its name.
    """

    class_name: str
    label: int
    score: float
    box: tuple[float, float, float, float]
    grasp: tuple[float, float, float, float, float]


def detector_inputs(rgb: np.ndarray, depth_m: np.ndarray) -> tuple[Tensor, Tensor]:
    """A camera frame as the dataset gives it to OOGNet (:class:`~oognet.data.dataset.
    GraspDataset`, 4.6.2): ``rgb`` ``(H, W, 3)`` uint8 and ``depth_m`` ``(H, W)`` metres with
    NaN holes -> uint8 ``(3, H, W)`` RGB and 3-channel depth (:func:`depth_to_3channel`)."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
            or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be an (H, W, 3) uint8 array, got "
                         f"{getattr(rgb, 'shape', None)} {getattr(rgb, 'dtype', type(rgb))}")
    if not isinstance(depth_m, np.ndarray) or depth_m.shape != rgb.shape[:2] \
            or not np.issubdtype(depth_m.dtype, np.floating):
        raise ValueError(f"depth_m must be a float (H, W) = {rgb.shape[:2]} array in metres, "
                         f"got {getattr(depth_m, 'shape', None)} "
                         f"{getattr(depth_m, 'dtype', type(depth_m))}")
    return (torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1))),
            torch.from_numpy(np.ascontiguousarray(depth_to_3channel(depth_m).transpose(2, 0, 1))))


Predict = Callable[[list[Tensor], list[Tensor]], list[dict[str, Tensor]]]


class GraspDetector:
    """OOGNet behind one call: ``detector(rgb, depth_m) -> list[ObjectGrasp]``, best first.

    ``predict`` is an eval-mode :class:`OOGNet` or an exported program (same call);
    ``metadata`` what the file stored (``config``, ``class_names``, ``normalisation``,
    ``input``, ``run_config``). Detections scoring below ``min_score`` are dropped.
    """

    def __init__(self, predict: Predict, metadata: dict[str, Any],
                 device: str | torch.device = "cpu", min_score: float = 0.0) -> None:
        names = metadata.get("class_names")
        if not names:
            raise ValueError("the model file has no class names; save the model built with "
                             "oognet(..., class_names=[...]) again")
        self.predict, self.metadata = predict, metadata
        self.class_names: list[str] = list(names)
        self.device, self.min_score = torch.device(device), min_score

    def __call__(self, rgb: np.ndarray, depth_m: np.ndarray) -> list[ObjectGrasp]:
        c, d = detector_inputs(rgb, depth_m)
        with torch.no_grad():
            det = self.predict([c.to(self.device)], [d.to(self.device)])[0]
        det = {k: v.cpu() for k, v in det.items()}
        return [ObjectGrasp(class_name=self.class_names[int(lab) - 1], label=int(lab),
                            score=float(s), box=tuple(b.tolist()), grasp=tuple(g.tolist()))
                for b, lab, s, g in zip(det["boxes"], det["labels"], det["scores"],
                                        det["grasps"], strict=True)
                if float(s) >= self.min_score]


def _program_metadata(path: Path) -> dict[str, Any] | None:
    """The embedded metadata if ``path`` is an exported program, None if it is another zip
    archive; ``ValueError`` if it is no zip archive at all."""
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path}: neither an OOGNet checkpoint (save_oognet) nor an exported "
                         f"program (export_oognet): not a PyTorch zip archive (corrupt or "
                         f"truncated?)")
    with zipfile.ZipFile(path) as z:
        names = [n for n in z.namelist() if n.endswith(f"/extra/{METADATA_FILE}")]
        if not names:
            return None
        try:
            meta = json.loads(z.read(names[0]))
        except (zipfile.BadZipFile, json.JSONDecodeError, OSError) as err:
            raise ValueError(f"{path}: unreadable {METADATA_FILE} ({err})") from err
    if meta.get("format") != PROGRAM_FORMAT:
        raise ValueError(f"{path}: exported program of format {meta.get('format')!r}; this "
                         f"code reads {PROGRAM_FORMAT!r}")
    return meta


def load_grasp_detector(path: str | os.PathLike[str], device: str | torch.device = "cpu",
                        min_score: float = 0.0, fast: bool = True,
                        precision: str = "float32", engine: str = "torch") -> GraspDetector:
    """A :class:`GraspDetector` from an exported program (:func:`export_oognet`) or a
    checkpoint (:func:`save_oognet`), on ``device``. Anything else raises ``ValueError``
    naming the file; a missing file ``FileNotFoundError``.

    Parameters
    ----------
    path : str or PathLike
        A run's ``oognet.torchscript.pt`` or ``oognet.pt``.
    device : str or torch.device
        Where the model runs.
    min_score : float
        Detections scoring below it are dropped.
    fast : bool
        For a checkpoint: run its fast inference copy
        (:func:`oognet.model.inference.optimise_for_inference`; the same detections and
        grasps up to float rounding, the grasp branch run only on the detections of at least
        ``min_score``). An exported program runs as it was exported.
    precision : {"float32", "bfloat16"}
        The fast copy's number format (``"bfloat16"`` changes outputs by its rounding).
    engine : {"torch", "onnxruntime"}
        What runs the fast copy's heavy parts (``"onnxruntime"``: float32 on the CPU, the
        ``onnx`` extra).

    Returns
    -------
    GraspDetector
        ``detector(rgb, depth_m)`` -> :class:`ObjectGrasp` list, best first.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    meta = _program_metadata(path)
    if (precision != "float32" or engine != "torch") and (meta is not None or not fast):
        raise ValueError(f"{path}: precision={precision!r}, engine={engine!r} need a checkpoint "
                         f"loaded with fast=True (an exported program and the eager model run "
                         f"in float32 in torch)")
    if engine == "onnxruntime" and torch.device(device).type != "cpu":
        raise ValueError(f"{path}: engine='onnxruntime' runs on the CPU, not on {device}")
    if meta is not None:
        try:
            with _torchscript():
                program = torch.jit.load(str(path), map_location=device)
        except RuntimeError as err:
            raise ValueError(f"{path}: corrupt exported program ({err})") from err
        return GraspDetector(program, meta, device, min_score)
    payload = read_checkpoint(path)
    meta = {k: v for k, v in payload.items() if k not in ("state_dict", "format")}
    meta.setdefault("class_names", payload["config"].get("class_names"))  # format /1
    model = _model_from(payload)
    if fast:
        model = optimise_for_inference(model, precision=precision, min_score=min_score,
                                       engine=engine)
    return GraspDetector(model.to(device), meta, device, min_score)
