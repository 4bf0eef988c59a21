"""Grasp detection for the BCI's robot arm (thesis chapter 4.4): the multi-object RGB-D
grasp dataset, the OOGNet model, its loss and the mAPg evaluator, Mask R-CNN for the objects
and their centroids, and the Table 4.4 baselines.

Independent of :mod:`eegnets` and :mod:`system`. :mod:`oognet.data` (format, dataset,
datamodules, augmentation, importers), :mod:`oognet.sim` (pybullet scenes, Kinect-like camera,
antipodal grasp labels), :mod:`oognet.metrics` (rectangle metric, mAPg), :mod:`oognet.model`
(OOGNet, its export and :func:`~oognet.model.load_grasp_detector`), :mod:`oognet.detection`
(Mask R-CNN and :func:`~oognet.detection.load_object_detector`), :mod:`oognet.optim` (the
detectors' optimiser and schedule), :mod:`oognet.training` (Lightning modules and the runners
of ``train.py``), :mod:`oognet.baselines` and :mod:`oognet.evaluation` (Table 4.4).
"""
