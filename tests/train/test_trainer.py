"""The trainer's total loss is `flow_loss.total_loss`: L_SDS (+ 15·L_flow) (+ w·keypoint for key poses)
(+ bone for ARAP)."""

from __future__ import annotations

import pytest
import torch

from flexiclip.train.components import build_components
from flexiclip.train.config import RunConfig
from flexiclip.train.trainer import Trainer

from tests._support.runs import KEYFRAMES, tiny_config

KP = RunConfig().optim.keypoint_weight


def trainer_losses(tmp_path, **options) -> dict[str, torch.Tensor]:
    cfg = tiny_config(tmp_path, size=32, frames=4, guidance="keyframes", keyframes=KEYFRAMES,
                      deformer=options.pop("deformer", "poisson"))
    cfg.trajectory.init_scale = 1.0  # a visible motion, so that every term is non-zero
    for name, value in options.items():
        setattr(cfg.optim, name, value)
    with torch.no_grad():
        return Trainer(cfg, build_components(cfg), tmp_path).losses()


@pytest.mark.parametrize("use_flow", [True, False], ids=["flow", "no-flow"])
def test_total_is_sds_plus_15_flow_or_sds_alone(tmp_path, use_flow):
    losses = trainer_losses(tmp_path, use_flow=use_flow)
    assert float(losses["sds"]) > 0
    if use_flow:
        assert float(losses["flow"]) > 0 and RunConfig().optim.flow_weight == 15.0
        torch.testing.assert_close(losses["total"], losses["sds"] + 15.0 * losses["flow"] + KP * losses["keypoint"],
                                   rtol=0, atol=0)
        torch.testing.assert_close(losses["flow"], losses["flow_score"] + losses["flow_jacobian"])
    else:
        assert "flow" not in losses
        torch.testing.assert_close(losses["total"], losses["sds"] + KP * losses["keypoint"], rtol=0, atol=0)


def test_flow_jacobian_weight_reaches_the_total(tmp_path):
    assert RunConfig().optim.flow_jacobian_weight == 1.0  # the paper: score term + ‖J − J^P‖²
    losses = trainer_losses(tmp_path, flow_jacobian_weight=4.0)
    assert float(losses["flow_jacobian"]) > 0
    torch.testing.assert_close(losses["flow"], losses["flow_score"] + 4.0 * losses["flow_jacobian"], rtol=0, atol=0)
    torch.testing.assert_close(losses["total"], losses["sds"] + 15.0 * losses["flow"] + KP * losses["keypoint"],
                               rtol=0, atol=0)


def test_arap_total_adds_the_weighted_bone_loss(tmp_path):
    losses = trainer_losses(tmp_path, deformer="arap", bone_weight=3.0)
    assert float(losses["bone"]) > 0 and "flow" not in losses
    torch.testing.assert_close(losses["total"], losses["sds"] + KP * losses["keypoint"] + 3.0 * losses["bone"],
                               rtol=0, atol=0)


def test_keypoint_term_is_off_without_key_poses_and_weighted_with_them(tmp_path):
    assert RunConfig().optim.keypoint_weight == KP > 0
    assert float(trainer_losses(tmp_path)["keypoint"]) > 0  # the trajectories are not at the key poses yet
    losses = trainer_losses(tmp_path, keypoint_weight=0.0)  # weight 0: the term is not built at all
    assert "keypoint" not in losses
    torch.testing.assert_close(losses["total"], losses["sds"] + 15.0 * losses["flow"], rtol=0, atol=0)
