"""The flow-matching loss (paper §3.4) and the total loss ``L_SDS + λ·L_flow``.

``L_flow = E_t' ‖score(X_J) − score(X_{J^P})‖² + E_t ‖J_t − J^P_t‖²``:

* the score term comes from the guidance (``GuidanceOutput.losses["flow_score"]``),
  computed at one shared draw ``(t', ε)`` with the ``X_{J^P}`` side detached;
* the Jacobian term is the mean over frames and faces of the squared Frobenius norm
  of the temporal correction ``J_t − J^P_t`` (``= J^R_t``), keeping the correction small
  so that the Bézier trajectories carry the motion. The paper adds the two terms with
  equal weight; ``jacobian_weight`` (``OptimConfig.flow_jacobian_weight``, default 1 =
  the paper) scales this one alone, for tuning.

Total (:func:`total_loss`, the trainer's only loss combination): ``L_SDS + λ L_flow``
with ``λ = 15`` (the paper); ``use_flow=False`` is the "w/o flow-matching loss"
ablation (only ``L_SDS``). The run's settings are ``OptimConfig.flow_weight`` and
``OptimConfig.use_flow`` (``flexiclip.train.config``).
"""

from __future__ import annotations

from collections.abc import Mapping

from torch import Tensor

from flexiclip.guidance.base import GuidanceOutput

#: The paper's weight λ of the flow-matching loss.
FLOW_WEIGHT = 15.0
#: The paper's weight μ of the Jacobian term inside the flow-matching loss.
FLOW_JACOBIAN_WEIGHT = 1.0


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


def flow_matching_loss(guidance_output: GuidanceOutput, jacobians: Tensor, jac_spatial: Tensor,
                       jacobian_weight: float = FLOW_JACOBIAN_WEIGHT) -> dict[str, Tensor]:
    """The two terms of ``L_flow`` and their (weighted) sum.

    Parameters
    ----------
    guidance_output:
        Output of a guidance called with ``reference=X_{J^P}`` (must hold
        ``losses["flow_score"]``).
    jacobians, jac_spatial:
        ``(N, F, 2, 2)`` ``J_t`` and ``J^P_t``.
    jacobian_weight:
        Weight ``μ ≥ 0`` of the Jacobian term: ``flow = flow_score + μ·flow_jacobian``
        (the paper: 1).

    Returns
    -------
    dict
        ``"flow_score"``, ``"flow_jacobian"`` (:func:`jacobian_deviation`, unweighted) and
        ``"flow"`` (``flow_score + μ·flow_jacobian``), ``()`` tensors.
    """
    if not jacobian_weight >= 0:
        raise ValueError(f"jacobian_weight must be >= 0, got {jacobian_weight}")
    if "flow_score" not in guidance_output.losses:
        raise ValueError("guidance output has no 'flow_score': call the guidance with reference=X_{J^P}")
    score = guidance_output.losses["flow_score"]
    deviation = jacobian_deviation(jacobians, jac_spatial)
    return {"flow_score": score, "flow_jacobian": deviation, "flow": score + jacobian_weight * deviation}


def total_loss(losses: dict[str, Tensor], flow_weight: float = FLOW_WEIGHT, use_flow: bool = True,
               extra: Mapping[str, float] | None = None) -> Tensor:
    """``L_SDS + λ L_flow + Σ_k w_k L_k`` (``L_SDS`` + extras alone when ``use_flow`` is ``False``).

    The one place the trainer's losses are combined.

    Parameters
    ----------
    losses:
        Must hold ``"sds"``, ``"flow"`` when ``use_flow``, and every key of ``extra``
        (other keys are ignored).
    flow_weight:
        ``λ`` (paper: 15).
    use_flow:
        Include the flow-matching loss.
    extra:
        Further weighted terms, name → weight (e.g. the ARAP baseline's
        ``{"bone": 1.0}``).
    """
    if "sds" not in losses:
        raise ValueError("losses need an 'sds' entry")
    total = losses["sds"]
    if use_flow:
        if "flow" not in losses:
            raise ValueError("use_flow=True needs a 'flow' entry (see flow_matching_loss)")
        total = total + flow_weight * losses["flow"]
    for name, weight in (extra or {}).items():
        if name not in losses:
            raise ValueError(f"extra loss {name!r} is not among the losses")
        total = total + weight * losses[name]
    return total
