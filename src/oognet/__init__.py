"""Grasp detection for the BCI's robot arm (thesis chapter 4.4): the multi-object RGB-D
grasp dataset, the OOGNet model, its loss and the mAPg evaluator.

Independent of :mod:`eegnets` and :mod:`system`. Its contents arrive with the grasp-data
and OOGNet issues; the package exists now so that the layout is fixed.

Grasp data (issue 4): :mod:`oognet.data` (format, dataset, datamodule, augmentation,
importers), :mod:`oognet.sim` (pybullet scenes, Kinect-like camera, antipodal grasp labels)
and :mod:`oognet.metrics` (rectangle metric, mAPg).
"""
