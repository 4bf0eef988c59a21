"""Counted cost of a call (bcirun.cost): FLOPs and bytes of hand-computed operators, views
moving nothing, and the roofline and host-overhead bounds."""

from __future__ import annotations

import pytest
import torch

from bcirun.cost import Cost, Device, measure_cost


def test_a_matrix_product_and_a_convolution_cost_what_they_compute_and_touch():
    a, b = torch.randn(64, 128), torch.randn(128, 32)
    product = measure_cost(lambda: a @ b)
    assert product == Cost(flops=2 * 64 * 128 * 32, bytes_moved=4 * (64 * 128 + 128 * 32 + 64 * 32),
                           operators=1)
    x = torch.randn(1, 3, 16, 16)
    conv = torch.nn.Conv2d(3, 8, 3, padding=1, bias=False)
    # the view after it moves nothing and is not an operator of the count
    c = measure_cost(lambda: conv(x).view(-1))
    assert c.flops == 2 * 8 * 3 * 9 * 16 * 16
    assert c.bytes_moved == 4 * (3 * 16 * 16 + 8 * 3 * 9 + 8 * 16 * 16) and c.operators == 1
    # element-wise work moves bytes but counts no FLOPs
    relu = measure_cost(lambda: torch.relu(x))
    assert (relu.flops, relu.bytes_moved) == (0, 2 * 4 * x.numel())


def test_bounds_are_the_slower_of_compute_and_memory_and_the_host_time():
    gpu = Device("toy", "fp32", peak_tflops=1.0, bandwidth_tb_s=0.1)
    compute_bound = Cost(flops=10**12, bytes_moved=10**9, operators=100)
    assert compute_bound.bound_ms(gpu) == pytest.approx(1000.0)
    memory_bound = Cost(flops=10**9, bytes_moved=10**12, operators=100)
    assert memory_bound.bound_ms(gpu) == pytest.approx(10_000.0)
    assert memory_bound.bound_ms(gpu, bytes_scale=0.5) == pytest.approx(5_000.0)
    assert compute_bound.host_ms(us_per_operator=10.0) == pytest.approx(1.0)
    assert (gpu.traffic_scale, Device("bf16 toy", "bf16", 1.0, 0.1).traffic_scale) == (1.0, 0.5)
