"""EEG decoder networks. Every network takes ``n_chans``, ``n_outputs`` and ``n_times``."""

from eegnets.models.cnn import EEGCNN

__all__ = ["EEGCNN"]
