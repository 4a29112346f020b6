"""WarmupAdam: torch.optim.Adam + LambdaLR's warm-up, step for step, and its checkpoint state."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch

from flexiclip.train.adam import WarmupAdam


def _params(seed: int) -> list[torch.nn.Parameter]:
    g = torch.Generator().manual_seed(seed)
    return [torch.nn.Parameter(torch.randn(*shape, generator=g)) for shape in ((5, 3), (7,), (2, 2, 2))]


def _grads(step: int, params: list[torch.nn.Parameter]) -> list[torch.Tensor | None]:
    g = torch.Generator().manual_seed(1000 + step)
    grads: list[torch.Tensor | None] = [torch.randn(p.shape, generator=g) * 10.0 ** (step % 3 - 1) for p in params]
    if step % 4 == 2:  # a parameter without gradient this step: skipped, yet the warm-up goes on
        grads[1] = None
    return grads


@pytest.mark.parametrize("warmup", [1, 7])
def test_matches_torch_adam_with_lambda_lr_step_for_step(warmup: int) -> None:
    ours, theirs = _params(0), _params(0)
    groups = lambda ps: [{"params": ps[:2], "lr": 0.05}, {"params": ps[2:], "lr": 1e-3}]  # noqa: E731
    adam = WarmupAdam(groups(ours), warmup_steps=warmup)
    ref = torch.optim.Adam(groups(theirs))
    sched = torch.optim.lr_scheduler.LambdaLR(ref, lambda s: min(1.0, (s + 1) / warmup))
    for step in range(25):
        for ps in (ours, theirs):
            for p, g in zip(ps, _grads(step, ps)):
                p.grad = None if g is None else g.clone()
        adam.step()
        ref.step()
        sched.step()
        for a, b in zip(ours, theirs):
            torch.testing.assert_close(a, b, rtol=0, atol=1e-7)
    assert max((a - b).abs().max().item() for a, b in zip(ours, theirs)) == 0.0  # same arithmetic, bit for bit
    assert (ours[0] - _params(0)[0]).abs().max() > 0.1  # it moved


def test_state_dict_round_trip_continues_identically_and_reads_torch_adam_state() -> None:
    base = _params(1)
    adam = WarmupAdam([{"params": base, "lr": 0.01}], warmup_steps=5)
    for step in range(3):
        for p, g in zip(base, _grads(step, base)):
            p.grad = g
        adam.step()
    saved = adam.state_dict()
    assert saved["param_groups"][0]["params"] == [0, 1, 2]
    copy = [torch.nn.Parameter(p.detach().clone()) for p in base]
    resumed = WarmupAdam([{"params": copy, "lr": 0.01}], warmup_steps=5)
    resumed.load_state_dict(saved, steps_done=adam.steps_done)
    # a torch.optim.Adam state of the same run (checkpoints of earlier releases) loads the same way
    ref_params = _params(1)
    ref = torch.optim.Adam([{"params": ref_params, "lr": 0.01}])
    for step in range(3):
        for p, g in zip(ref_params, _grads(step, ref_params)):
            p.grad = g
        ref.step()
    from_torch = WarmupAdam([{"params": [torch.nn.Parameter(p.detach().clone()) for p in ref_params], "lr": 0.01}],
                            warmup_steps=3)
    from_torch.load_state_dict(ref.state_dict(), steps_done=3)
    for step in range(3, 8):
        for opt in (adam, resumed, from_torch, ref):
            ps = opt.param_groups[0]["params"]
            for p, g in zip(ps, _grads(step, ps)):
                p.grad = g
            opt.step()
    for a, b in zip(base, copy):
        assert torch.equal(a, b)
    for a, b in zip(from_torch.param_groups[0]["params"], ref_params):  # warm-up over: same lr as torch's
        torch.testing.assert_close(a, b, rtol=0, atol=1e-7)
    with pytest.raises(ValueError):
        WarmupAdam([{"params": _params(2)[:2], "lr": 0.01}]).load_state_dict(saved, steps_done=3)


def test_training_does_not_import_the_compiler() -> None:
    code = ("import sys, torch\n"
            "from flexiclip.train.adam import WarmupAdam\n"
            "p = torch.nn.Parameter(torch.ones(3)); opt = WarmupAdam([{'params': [p], 'lr': 0.1}], 5)\n"
            "(p * p).sum().backward(); torch.nn.utils.clip_grad_norm_([p], 1.0); opt.step(); opt.state_dict()\n"
            "print('torch._dynamo' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
