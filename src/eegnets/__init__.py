"""EEG decoding for the BCI: synthetic and real recordings, preprocessing, spatial
projections (CSP, PCA), CNN decoders and the thesis' classifier metrics.

Independent of :mod:`oognet` and :mod:`system`.
"""
