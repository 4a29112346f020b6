"""Flow-matching loss and the total loss L_SDS + λ·L_flow."""

from __future__ import annotations

import pytest
import torch

from flexiclip.guidance.base import GuidanceOutput
from flexiclip.guidance.flow_loss import FLOW_WEIGHT, flow_matching_loss, total_loss
from flexiclip.guidance.target import TargetConfig, TargetGuidance


def _jacobians(seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(seed)
    spatial = torch.eye(2, dtype=torch.float64) + 0.1 * torch.randn(6, 10, 2, 2, generator=generator, dtype=torch.float64)
    correction = 0.05 * torch.randn(6, 10, 2, 2, generator=generator, dtype=torch.float64)
    return spatial.requires_grad_(True), correction.requires_grad_(True)


def test_terms_and_their_sum() -> None:
    spatial, correction = _jacobians()
    score = torch.tensor(0.25, dtype=torch.float64, requires_grad=True)
    out = GuidanceOutput(losses={"sds": torch.tensor(1.0), "flow_score": score}, logs={})
    losses = flow_matching_loss(out, spatial + correction, spatial)
    expected = correction.detach().square().sum(dim=(-2, -1)).mean()
    torch.testing.assert_close(losses["flow_jacobian"], expected)
    torch.testing.assert_close(losses["flow"], score.detach() + expected)
    assert losses["flow_score"] is score
    # the Jacobian term only pulls on the temporal correction J^R = J − J^P
    grad_spatial, grad_correction = torch.autograd.grad(losses["flow_jacobian"], (spatial, correction))
    assert torch.count_nonzero(grad_spatial) == 0
    torch.testing.assert_close(grad_correction, 2 * correction.detach() / (6 * 10))


def test_total_loss_weights_and_ablation_switch() -> None:
    sds = torch.tensor(2.0, requires_grad=True)
    flow = torch.tensor(0.5, requires_grad=True)
    losses = {"sds": sds, "flow": flow}
    assert FLOW_WEIGHT == 15.0
    torch.testing.assert_close(total_loss(losses), torch.tensor(2.0 + 15.0 * 0.5))
    torch.testing.assert_close(total_loss(losses, flow_weight=2.0), torch.tensor(3.0))
    without = total_loss(losses, use_flow=False)
    grad_sds, grad_flow = torch.autograd.grad(without, (sds, flow), allow_unused=True)
    assert grad_sds == 1.0 and grad_flow is None
    assert total_loss({"sds": sds}, use_flow=False) is sds


def test_missing_entries_are_reported() -> None:
    spatial, correction = _jacobians()
    with pytest.raises(ValueError, match="reference"):
        flow_matching_loss(GuidanceOutput(losses={"sds": torch.tensor(0.0)}, logs={}), spatial, spatial)
    with pytest.raises(ValueError, match="flow"):
        total_loss({"sds": torch.tensor(0.0)})
    with pytest.raises(ValueError, match="sds"):
        total_loss({"flow": torch.tensor(0.0)})
    with pytest.raises(ValueError, match="N, F, 2, 2"):
        flow_matching_loss(
            GuidanceOutput(losses={"flow_score": torch.tensor(0.0)}, logs={}), spatial, spatial[:, :3]
        )


def _descend(use_flow: bool) -> tuple[float, float, float]:
    """300 Adam steps on a toy "render": X_J = base + correction, X_{J^P} = base.

    Returns (initial |correction|, final |correction|, final target MSE of X_J).
    """
    generator = torch.Generator().manual_seed(0)
    target = torch.rand(3, 3, 6, 6, generator=generator, dtype=torch.float64)
    guide = TargetGuidance(target, TargetConfig(sigma=0.5))
    base = torch.rand(3, 3, 6, 6, generator=generator, dtype=torch.float64).requires_grad_(True)
    correction = (0.3 * torch.randn(3, 3, 6, 6, generator=generator, dtype=torch.float64)).requires_grad_(True)
    initial = correction.detach().abs().mean().item()
    spatial = torch.eye(2, dtype=torch.float64).expand(3, 4, 2, 2)
    optimiser = torch.optim.Adam([base, correction], lr=0.01)
    for _ in range(300):
        optimiser.zero_grad()
        out = guide(base + correction, reference=base, generator=generator)
        jac_correction = correction.mean(dim=(1, 2, 3)).reshape(3, 1, 1, 1).expand(3, 4, 2, 2)
        losses = {**out.losses, **flow_matching_loss(out, spatial + jac_correction, spatial)}
        loss = total_loss(losses, use_flow=use_flow)
        assert torch.isfinite(loss)
        loss.backward()
        optimiser.step()
    return initial, correction.detach().abs().mean().item(), out.logs["target_mse"]


def test_flow_loss_drives_the_correction_to_zero_and_the_switch_removes_it() -> None:
    initial, final, _ = _descend(use_flow=True)
    # the flow score (in noise-prediction units, the scale of the SDS term) and the
    # Jacobian term shrink the correction ~4x against the SDS pull (measured 0.25 → 0.06)
    assert final < 0.35 * initial
    initial, final, mse = _descend(use_flow=False)
    assert final > 0.5 * initial  # SDS alone does not care how X_J splits into base + correction
    assert mse < 1e-6


def test_total_loss_adds_weighted_extra_terms() -> None:
    losses = {"sds": torch.tensor(2.0), "flow": torch.tensor(0.5), "bone": torch.tensor(0.25)}
    torch.testing.assert_close(total_loss(losses, extra={"bone": 4.0}), torch.tensor(2.0 + 7.5 + 1.0))
    torch.testing.assert_close(total_loss(losses, use_flow=False, extra={"bone": 4.0}), torch.tensor(3.0))
    with pytest.raises(ValueError, match="bone"):
        total_loss({"sds": torch.tensor(0.0)}, use_flow=False, extra={"bone": 1.0})


@pytest.mark.parametrize("weight", [0.0, 0.25, 3.0])
def test_jacobian_weight_scales_only_the_jacobian_term(weight) -> None:
    spatial, correction = _jacobians(1)
    score = torch.tensor(0.25, dtype=torch.float64)
    out = GuidanceOutput(losses={"sds": torch.tensor(1.0), "flow_score": score}, logs={})
    plain = flow_matching_loss(out, spatial + correction, spatial)
    weighted = flow_matching_loss(out, spatial + correction, spatial, jacobian_weight=weight)
    torch.testing.assert_close(weighted["flow_jacobian"], plain["flow_jacobian"])  # reported unweighted
    torch.testing.assert_close(weighted["flow"], score + weight * plain["flow_jacobian"])
    (grad,) = torch.autograd.grad(weighted["flow"], correction)
    torch.testing.assert_close(grad, weight * 2 * correction.detach() / (6 * 10))
    with pytest.raises(ValueError, match="jacobian_weight"):
        flow_matching_loss(out, spatial + correction, spatial, jacobian_weight=-1.0)
