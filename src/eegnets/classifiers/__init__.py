"""Classifiers of the thesis: scikit-learn classifiers by name, the staged SVMs of 2.4.2.4
and 2.4.3.3, and the type-2 fuzzy classifiers of Table 4.1."""

from eegnets.classifiers.fuzzy import GeneralType2FuzzyClassifier, IntervalType2FuzzyClassifier
from eegnets.classifiers.registry import CLASSIFIERS, make_classifier
from eegnets.classifiers.staged import (
    CascadeClassifier,
    hierarchical_ssvep_svm,
    two_stage_mi_svm,
)

__all__ = ["CLASSIFIERS", "CascadeClassifier", "GeneralType2FuzzyClassifier",
           "IntervalType2FuzzyClassifier", "hierarchical_ssvep_svm", "make_classifier",
           "two_stage_mi_svm"]
