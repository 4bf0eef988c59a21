"""The CNN of Fig. 4.2 and the projection + CNN decoder."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from eegnets.decoder import EEGDecoder
from eegnets.metrics import REJECTED
from eegnets.models import EEGCNN


@pytest.mark.parametrize(("n_chans", "n_outputs", "n_times", "pool"),
                         [(6, 3, 601, (8, 4, 4)), (2, 2, 201, (4, 4, 4)), (1, 2, 64, (4, 4, 4))])
def test_cnn_output_shape(n_chans, n_outputs, n_times, pool):
    net = EEGCNN(n_chans, n_outputs, n_times, pool_time=pool)
    assert net(torch.randn(5, n_chans, n_times)).shape == (5, n_outputs)


def test_cnn_keeps_the_component_axis():
    """Swapping two input components changes the output: the features know which CSP filter
    carries the power (global pooling is over time only)."""
    torch.manual_seed(0)
    net = EEGCNN(4, 3, 128, pool_time=(4, 4, 4)).eval()
    x = torch.randn(2, 4, 128)
    x[:, 0] *= 5
    assert not torch.allclose(net(x), net(x[:, [1, 0, 2, 3]]), atol=1e-4)


def test_cnn_rejects_short_or_misshaped_input():
    with pytest.raises(ValueError, match="shorter than the 128 samples"):
        EEGCNN(6, 3, 100, pool_time=(8, 4, 4))
    with pytest.raises(ValueError, match="three convolution stages"):
        EEGCNN(6, 3, 600, n_filters=(8, 16))
    net = EEGCNN(6, 3, 600)
    with pytest.raises(ValueError, match=r"\(N, 6, >= 64\)"):
        net(torch.randn(2, 5, 600))


def _decoder(threshold=None):
    return EEGDecoder(ch_names=["C3", "C4", "Cz"], class_names=["left", "right", "feet"],
                      sfreq=200.0, n_times=200, n_components=2,
                      net={"pool_time": [4, 4, 4]}, reject_threshold=threshold)


def test_decoder_applies_its_projection():
    dec = _decoder()
    w = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 2.0]])
    dec.set_projection(w, np.array([0.5, 0.0]))
    x = torch.randn(3, 3, 200)
    z = torch.einsum("lc,nct->nlt", torch.tensor(w, dtype=torch.float32), x)
    z[:, 0] += 0.5
    dec.eval()
    torch.testing.assert_close(dec(x), dec.net(z))
    with pytest.raises(ValueError, match="projection must be"):
        dec.set_projection(np.zeros((3, 3)), np.zeros(3))


def test_predict_proba_decides_in_eval_mode_and_keeps_the_callers_mode():
    dec = _decoder()
    x = torch.randn(4, 3, 200)
    dec.eval()
    with torch.no_grad():
        expected = torch.softmax(dec(x), -1)
    dec.train()                                       # dropout on: a forward would differ
    torch.testing.assert_close(dec.predict_proba(x.numpy()), expected)
    assert dec.training and dec.net.training          # the caller's mode is back
    dec.eval()
    torch.testing.assert_close(dec.predict_proba(x), expected)
    assert not dec.training


def test_elu_after_the_max_pooling_gives_the_output_of_elu_before_it():
    torch.manual_seed(0)
    net = EEGCNN(n_chans=4, n_outputs=3, n_times=256, pool_time=(4, 4, 4)).eval()
    elu_first = copy.deepcopy(net)
    f = elu_first.features
    for i in (2, 6, 10):                      # (conv, bn, pool, elu) -> (conv, bn, elu, pool)
        assert isinstance(f[i], torch.nn.MaxPool2d) and isinstance(f[i + 1], torch.nn.ELU)
        f[i], f[i + 1] = f[i + 1], f[i]
    x = 3 * torch.randn(8, 4, 256)
    with torch.no_grad():
        assert torch.equal(net(x), elu_first(x))


def test_decoder_names_expected_input():
    with pytest.raises(ValueError, match=r"\(N, 3, 200\) for channels \['C3', 'C4', 'Cz'\]"):
        _decoder()(torch.randn(1, 3, 150))


def test_no_mi_rule():
    dec = _decoder(threshold=0.5)
    probs = torch.tensor([[0.6, 0.3, 0.1], [0.45, 0.45, 0.1], [0.2, 0.2, 0.6]])
    assert dec.decide(probs).tolist() == [0, REJECTED, 2]
    assert _decoder(None).decide(probs).tolist() == [0, 0, 2]
