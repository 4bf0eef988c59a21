"""Training of the grasp package's detectors with Lightning, and the runners ``train.py``
calls (``runner:`` of an experiment config): one Lightning base class
(:mod:`~oognet.training.module`), one runner (:mod:`~oognet.training.runner`), and what differs
per detector: OOGNet (:mod:`~oognet.training.grasp`, thesis 4.6.2-4.6.3) and Mask R-CNN
(:mod:`~oognet.training.maskrcnn`, 4.3.2).
"""
