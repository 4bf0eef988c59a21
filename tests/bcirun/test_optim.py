"""The optimiser factory of the ``optimizer:`` config nodes (:mod:`bcirun.optim`)."""

from __future__ import annotations

import pytest
import torch

from bcirun.optim import make_optimizer


def _param() -> torch.nn.Parameter:
    return torch.nn.Parameter(torch.ones(3))


def test_sgd_takes_momentum_and_adamw_ignores_it():
    sgd = make_optimizer([_param()], "sgd", lr=0.1, weight_decay=0.01, momentum=0.9)
    assert isinstance(sgd, torch.optim.SGD)
    assert sgd.param_groups[0]["momentum"] == 0.9 and sgd.param_groups[0]["weight_decay"] == 0.01
    adamw = make_optimizer([_param()], "adamw", lr=0.1, weight_decay=0.01, momentum=0.9)
    assert isinstance(adamw, torch.optim.AdamW) and "momentum" not in adamw.param_groups[0]


def test_one_sgd_step_moves_against_the_gradient():
    p = _param()
    opt = make_optimizer([p], "sgd", lr=0.5)
    (2 * p).sum().backward()
    opt.step()
    torch.testing.assert_close(p.detach(), torch.zeros(3))


@pytest.mark.parametrize(("name", "lr", "message"), [("lbfgs", 0.1, "model.optimizer.name"),
                                                      ("sgd", 0.0, "model.optimizer.lr")])
def test_bad_settings_name_the_config_field(name, lr, message):
    with pytest.raises(ValueError, match=message):
        make_optimizer([_param()], name, lr=lr)
