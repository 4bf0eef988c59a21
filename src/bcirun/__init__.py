"""Run tooling shared by ``eegnets``, ``oognet`` and ``system``: files written atomically,
CSV/JSON/Markdown tables, one timing helper for every latency and fps figure, provenance of a
result, and Hydra composition of ``configs/`` outside ``train.py``.

This package imports none of the three project packages, so each of them may import it.
"""
