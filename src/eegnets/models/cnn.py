"""The EEG classification CNN of thesis Fig. 4.2 (4.3.1.3).

The 2-D input (L components x T samples, after CSP or PCA) passes three convolution +
max-pooling stages, global average pooling and flattening, then fully connected layers with
dropout. MI and P300 use two instances with different dimensions (3 and 2 outputs). The
thesis gives no kernel sizes; ours are configurable, with defaults chosen for 200 Hz data.

Design choices the thesis leaves open, and why:
- kernels are ``kernel_chans`` x ``kernel_time`` with "same" padding; by default 1 x k, i.e.
  temporal filters shared by all components: CSP/PCA components have no spatial order, so a
  kernel spanning neighbouring rows would mix unrelated components;
- pooling (max and the global average) acts along time only, keeping the component axis,
  and "Flatten" then turns the (F, L) map into the feature vector. Averaging over the
  components as well would discard which CSP filter carries the power change, the very
  information CSP provides (in trials on the synthetic data, accuracy fell to near chance);
- each stage is convolution, batch norm, max-pooling, then ELU: ELU is increasing, so it
  commutes with max-pooling (the same output, bit for bit) and runs on a pool-th of the
  samples. On this project's CPUs ELU's ``expm1`` is the slowest operator of the network
  (about 70 % of a single-trial decision with ELU before the pooling).

Shapes: ``N`` trials, ``L`` input components, ``T`` samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from math import prod

import torch
from torch import nn


class EEGCNN(nn.Module):
    """(N, L, T) -> (N, n_outputs) logits.

    Parameters
    ----------
    n_chans : int
        Input rows L (projected components or feature rows).
    n_outputs : int
        Classes, >= 2.
    n_times : int
        Samples per input, at least the product of ``pool_time``.
    n_filters, kernel_time, pool_time : sequence of int
        Filters, temporal kernel length and temporal max-pooling of the three convolution
        stages of Fig. 4.2.
    kernel_chans : int
        Kernel height over the input rows (1: each row filtered alone).
    hidden : sequence of int
        Widths of the fully connected layers.
    dropout : float
        Dropout after each fully connected hidden layer.
    """

    def __init__(self, n_chans: int, n_outputs: int, n_times: int,
                 n_filters: Sequence[int] = (16, 32, 64), kernel_time: Sequence[int] = (11, 7, 5),
                 pool_time: Sequence[int] = (4, 4, 4), kernel_chans: int = 1,
                 hidden: Sequence[int] = (64,), dropout: float = 0.5) -> None:
        super().__init__()
        if not (len(n_filters) == len(kernel_time) == len(pool_time) == 3):
            raise ValueError("Fig. 4.2 has three convolution stages: n_filters, kernel_time and "
                             f"pool_time need 3 entries each, got {n_filters}, {kernel_time}, "
                             f"{pool_time}")
        if n_chans < 1 or n_outputs < 2:
            raise ValueError(f"need n_chans >= 1 and n_outputs >= 2, got {n_chans}, {n_outputs}")
        self.min_times = prod(pool_time)
        if n_times < self.min_times:
            raise ValueError(f"epochs of {n_times} samples are shorter than the {self.min_times} "
                             f"samples this CNN needs (pool_time={tuple(pool_time)})")
        self.n_chans, self.n_outputs, self.n_times = n_chans, n_outputs, n_times
        kh = min(kernel_chans, n_chans)
        stages: list[nn.Module] = []
        in_ch = 1
        for out_ch, kt, pt in zip(n_filters, kernel_time, pool_time, strict=True):
            stages += [nn.Conv2d(in_ch, out_ch, (kh, kt), padding="same", bias=False),
                       nn.BatchNorm2d(out_ch), nn.MaxPool2d((1, pt)), nn.ELU()]
            in_ch = out_ch
        self.features = nn.Sequential(*stages, nn.AdaptiveAvgPool2d((n_chans, 1)), nn.Flatten())
        layers: list[nn.Module] = []
        width = in_ch * n_chans
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ELU(), nn.Dropout(dropout)]
            width = h
        layers.append(nn.Linear(width, n_outputs))
        self.classifier = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.ndim != 3 or x.shape[1] != self.n_chans or x.shape[2] < self.min_times:
            raise ValueError(f"EEGCNN expects (N, {self.n_chans}, >= {self.min_times}) input, "
                             f"got {tuple(x.shape)}")
        return self.classifier(self.features(x.unsqueeze(1)))
