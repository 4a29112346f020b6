"""Adam with a linear learning-rate warm-up, for the optimisation loop.

The same arithmetic as ``torch.optim.Adam`` (its single-tensor CPU path, no
weight decay, no AMSGrad) driven by ``LambdaLR(lambda s: min(1, (s + 1) / W))``:
step ``k`` (1-based) uses ``lr · min(1, k / W)``. It exists because every method
of ``torch.optim.Optimizer`` is wrapped to import ``torch._dynamo`` on first use,
about 1.5 s of a 30-step run on a 2-core machine, for a compiler this loop never
uses. ``state_dict`` has ``torch.optim.Adam``'s layout (tensors, numbers and
lists only, so checkpoints load with ``weights_only=True``), and checkpoints of
runs made with ``torch.optim.Adam`` load into it.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

__all__ = ["WarmupAdam"]


class WarmupAdam:
    """Adam over parameter groups, each with its own learning rate, and a shared warm-up.

    Parameters
    ----------
    groups : list of dict
        ``{"params": [Tensor, ...], "lr": float}`` per group.
    warmup_steps : int
        ``W``: the learning rate ramps linearly from ``lr / W`` at the first step
        to ``lr`` at step ``W`` (``1``: no warm-up).
    betas : tuple of float
        Decay rates of the first and second moment estimates.
    eps : float
        Term added to the denominator.

    Attributes
    ----------
    steps_done : int
        Calls of :meth:`step` so far (sets the warm-up, also for parameters that
        had no gradient at some step, like ``LambdaLR``'s ``last_epoch``).
    """

    def __init__(self, groups: list[dict[str, Any]], warmup_steps: int = 1,
                 betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8) -> None:
        if not groups or not all(g["params"] for g in groups):
            raise ValueError("the optimiser got an empty parameter group")
        self.param_groups: list[dict[str, Any]] = [{"params": list(g["params"]), "lr": float(g["lr"])}
                                                   for g in groups]
        self.warmup_steps = max(1, int(warmup_steps))
        self.betas = (float(betas[0]), float(betas[1]))
        self.eps = float(eps)
        self.steps_done = 0
        self.state: dict[Tensor, dict[str, Tensor]] = {}

    def learning_rates(self) -> list[float]:
        """The learning rate of each group at the next :meth:`step`."""
        ramp = min(1.0, (self.steps_done + 1) / self.warmup_steps)
        return [g["lr"] * ramp for g in self.param_groups]

    def zero_grad(self, set_to_none: bool = True) -> None:
        for group in self.param_groups:
            for p in group["params"]:
                if set_to_none:
                    p.grad = None
                elif p.grad is not None:
                    p.grad.zero_()

    @torch.no_grad()
    def step(self) -> None:
        """One Adam update of every parameter that has a gradient."""
        beta1, beta2 = self.betas
        for group, lr in zip(self.param_groups, self.learning_rates()):
            for p in group["params"]:
                if p.grad is None:
                    continue
                grad = p.grad
                state = self.state.get(p)
                if state is None:
                    state = self.state[p] = {
                        "step": torch.tensor(0.0),
                        "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
                        "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format),
                    }
                state["step"] += 1
                step = state["step"].item()
                state["exp_avg"].lerp_(grad, 1 - beta1)
                state["exp_avg_sq"].mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
                step_size = lr / (1 - beta1**step)
                denom = (state["exp_avg_sq"].sqrt() / (1 - beta2**step) ** 0.5).add_(self.eps)
                p.addcdiv_(state["exp_avg"], denom, value=-step_size)
        self.steps_done += 1

    # -- checkpoints (torch.optim.Adam's layout) ----------------------------------------
    def _indexed(self) -> list[Tensor]:
        return [p for g in self.param_groups for p in g["params"]]

    def state_dict(self) -> dict[str, Any]:
        """``{"state": {index: {step, exp_avg, exp_avg_sq}}, "param_groups": [...]}``."""
        index = {id(p): i for i, p in enumerate(self._indexed())}
        groups, start = [], 0
        for group, lr in zip(self.param_groups, self.learning_rates()):
            n = len(group["params"])
            groups.append({"lr": lr, "initial_lr": group["lr"], "betas": self.betas, "eps": self.eps,
                           "weight_decay": 0, "amsgrad": False, "params": list(range(start, start + n))})
            start += n
        state = {index[id(p)]: {k: v.clone() for k, v in s.items()} for p, s in self.state.items()}
        return {"state": state, "param_groups": groups}

    def load_state_dict(self, state_dict: dict[str, Any], steps_done: int) -> None:
        """Restore :meth:`state_dict` output (or ``torch.optim.Adam``'s) and the step count.

        Raises
        ------
        ValueError
            If the groups or parameter shapes differ from this optimiser's.
        """
        groups = state_dict["param_groups"]
        if [len(g["params"]) for g in groups] != [len(g["params"]) for g in self.param_groups]:
            raise ValueError("the optimiser state has other parameter groups than this run")
        params = self._indexed()
        flat_ids = [i for g in groups for i in g["params"]]
        restored: dict[Tensor, dict[str, Tensor]] = {}
        for key, saved in state_dict["state"].items():
            p = params[flat_ids.index(int(key))]
            for name in ("exp_avg", "exp_avg_sq"):
                if saved[name].shape != p.shape:
                    raise ValueError(f"optimiser state of shape {tuple(saved[name].shape)} for a parameter "
                                     f"of shape {tuple(p.shape)}")
            restored[p] = {"step": saved["step"].detach().clone().to(torch.float32).cpu(),
                           "exp_avg": saved["exp_avg"].detach().clone().to(p),
                           "exp_avg_sq": saved["exp_avg_sq"].detach().clone().to(p)}
        self.state = restored
        self.steps_done = int(steps_done)
