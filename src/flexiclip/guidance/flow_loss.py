"""The flow-matching loss (paper §3.4) and the total loss ``L_SDS + λ·L_flow``.

``L_flow = E_t' ‖score(X_J) − score(X_{J^P})‖² + E_t ‖J_t − J^P_t‖²``:

* the score term comes from the guidance (``GuidanceOutput.losses["flow_score"]``),
  computed at one shared draw ``(t', ε)`` with the ``X_{J^P}`` side detached;
* the Jacobian term is the mean over frames and faces of the squared Frobenius norm
  of the temporal correction ``J_t − J^P_t`` (``= J^R_t``), keeping the correction small
  so that the Bézier trajectories carry the motion.

Total: ``L_SDS + λ L_flow`` with ``λ = 15`` (the paper); ``use_flow=False`` is the
"w/o flow-matching loss" ablation (only ``L_SDS``).
"""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

from flexiclip.guidance.base import GuidanceOutput

#: The paper's weight λ of the flow-matching loss.
FLOW_WEIGHT = 15.0


@dataclass
class FlowLossConfig:
    """Configuration of the flow-matching loss.

    Attributes
    ----------
    enabled:
        ``False`` drops ``L_flow`` from the total (ablation "w/o flow matching").
    weight:
        ``λ`` in ``L_SDS + λ L_flow`` (paper: 15).
    """

    enabled: bool = True
    weight: float = FLOW_WEIGHT


def jacobian_deviation(jacobians: Tensor, jac_spatial: Tensor) -> Tensor:
    """``mean_{t,f} ‖J_t[f] − J^P_t[f]‖_F²`` as a ``()`` tensor.

    Parameters
    ----------
    jacobians:
        ``(N, F, 2, 2)`` total Jacobians ``J_t = J^P_t + J^R_t``.
    jac_spatial:
        ``(N, F, 2, 2)`` spatial Jacobians ``J^P_t``.
    """
    if jacobians.shape != jac_spatial.shape or jacobians.ndim < 2 or tuple(jacobians.shape[-2:]) != (2, 2):
        raise ValueError(
            f"jacobians {tuple(jacobians.shape)} and jac_spatial {tuple(jac_spatial.shape)} must both be (N, F, 2, 2)"
        )
    return (jacobians - jac_spatial).square().sum(dim=(-2, -1)).mean()


def flow_matching_loss(guidance_output: GuidanceOutput, jacobians: Tensor, jac_spatial: Tensor) -> dict[str, Tensor]:
    """The two terms of ``L_flow`` and their sum.

    Parameters
    ----------
    guidance_output:
        Output of a guidance called with ``reference=X_{J^P}`` (must hold
        ``losses["flow_score"]``).
    jacobians, jac_spatial:
        ``(N, F, 2, 2)`` ``J_t`` and ``J^P_t``.

    Returns
    -------
    dict
        ``"flow_score"``, ``"flow_jacobian"`` (:func:`jacobian_deviation`) and
        ``"flow"`` (their sum), ``()`` tensors.
    """
    if "flow_score" not in guidance_output.losses:
        raise ValueError("guidance output has no 'flow_score': call the guidance with reference=X_{J^P}")
    score = guidance_output.losses["flow_score"]
    deviation = jacobian_deviation(jacobians, jac_spatial)
    return {"flow_score": score, "flow_jacobian": deviation, "flow": score + deviation}


def total_loss(losses: dict[str, Tensor], flow_weight: float = FLOW_WEIGHT, use_flow: bool = True) -> Tensor:
    """``L_SDS + λ L_flow`` (or ``L_SDS`` alone when ``use_flow`` is ``False``).

    Parameters
    ----------
    losses:
        Must hold ``"sds"``, and ``"flow"`` when ``use_flow`` (other keys are ignored).
    flow_weight:
        ``λ`` (paper: 15).
    use_flow:
        Include the flow-matching loss.
    """
    if "sds" not in losses:
        raise ValueError("losses need an 'sds' entry")
    if not use_flow:
        return losses["sds"]
    if "flow" not in losses:
        raise ValueError("use_flow=True needs a 'flow' entry (see flow_matching_loss)")
    return losses["sds"] + flow_weight * losses["flow"]
