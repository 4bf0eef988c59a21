"""One-image inference of each Table 4.4 row, from a dataset sample to the evaluator's
:class:`~oognet.metrics.mapg.Predictions` (pre-processing, the network(s), post-processing
and the copy to the CPU), and the validation scores a learning rate is chosen by."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import nn

from oognet.baselines.association import associate
from oognet.baselines.common import predict_grasps
from oognet.baselines.detector import detect
from oognet.data.dataset import GraspDataset, Sample
from oognet.metrics.mapg import Predictions, coco_detection_map, evaluate
from oognet.training.grasp import ground_truth_of, predictions_of

Infer = Callable[[Sample], Predictions]


def combined_infer(detector: nn.Module, grasp_model: nn.Module, modality: str,
                   input_size: int) -> Infer:
    """Faster R-CNN + a dense grasp model + the association of 4.7.3, for one sample."""
    def infer(sample: Sample) -> Predictions:
        det = detect(detector, [sample])[0]
        grasps, scores = predict_grasps(grasp_model, [sample], modality, input_size)[0]
        return associate(det["boxes"], det["labels"], det["scores"], grasps, scores)
    return infer


def oognet_infer(model: nn.Module, device: str) -> Infer:
    """OOGNet on one sample (its own transform resizes to its input size)."""
    def infer(sample: Sample) -> Predictions:
        with torch.no_grad():
            det = model([sample["rgb"].to(device)], [sample["depth3"].to(device)])[0]
        return predictions_of(det)
    return infer


def held_out_samples(dataset: GraspDataset) -> list[Sample]:
    """The split in memory, without the masks and metric depth nobody here reads."""
    samples = []
    for i in range(len(dataset)):
        s = dataset[i]
        s.pop("depth_m")
        s["target"].pop("masks")
        samples.append(s)
    return samples


def validation_box_ap50(detector: nn.Module, samples: Sequence[Sample]) -> float:
    """Box AP@.5 (pycocotools, grasps ignored) of ``detector`` on ``samples``, in [0, 1]."""
    preds = []
    for s in samples:
        det = {k: v.cpu().numpy() for k, v in detect(detector, [s])[0].items()}
        preds.append(Predictions(boxes=det["boxes"], labels=det["labels"], scores=det["scores"],
                                 grasps=np.zeros((len(det["boxes"]), 5))))
    return coco_detection_map([ground_truth_of(s) for s in samples], preds)[1]


def validation_mapg(model: nn.Module, samples: Sequence[Sample], device: str) -> float:
    """mAPg (4.7.3) of OOGNet ``model`` on ``samples``, in [0, 1]."""
    infer = oognet_infer(model, device)
    return evaluate([ground_truth_of(s) for s in samples], [infer(s) for s in samples]).mapg
