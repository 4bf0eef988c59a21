"""The online BCI system (thesis chapters 2-4): robot simulation, kinematics, controllers
and the pipeline chaining EEG decoding, object detection and grasp execution.

May import :mod:`eegnets` and :mod:`oognet`. Its contents arrive with the controller and
online-system issues; the package exists now so that the layout is fixed.
"""
