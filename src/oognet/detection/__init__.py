"""Object detection and centroids by Mask R-CNN (thesis 4.3.2, eq. 4.3): the model
(:mod:`~oognet.detection.model`), its objects and centroids
(:mod:`~oognet.detection.instances`), their scores (:mod:`~oognet.detection.metrics`), the
model file (:mod:`~oognet.detection.checkpoint`) and the detector the online system loads
(:mod:`~oognet.detection.detector`). Training is :mod:`oognet.training.maskrcnn`.
"""

from oognet.detection.checkpoint import load_maskrcnn, save_maskrcnn
from oognet.detection.detector import DetectedObject, ObjectDetector, load_object_detector
from oognet.detection.instances import object_centroids
from oognet.detection.model import maskrcnn

__all__ = ["DetectedObject", "ObjectDetector", "load_maskrcnn", "load_object_detector",
           "maskrcnn", "object_centroids", "save_maskrcnn"]
