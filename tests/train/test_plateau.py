"""The early-stop rules: raw and short for the offline priors, smoothed and long for SDS."""

from __future__ import annotations

import math

import pytest

from flexiclip.train.plateau import (OFFLINE_PATIENCE, SDS_PATIENCE, PlateauRule, PlateauState,
                                     plateau_rule)


def first_stop(rule: PlateauRule, losses: list[float], state: PlateauState | None = None, start: int = 1) -> int | None:
    state = state or PlateauState()
    for step, loss in enumerate(losses, start=start):
        if state.update(rule, step, loss):
            return step
    return None


def test_defaults_by_prior() -> None:
    warm = plateau_rule("keyframes", None, 0.01, warmup_steps=50, warm_started=True)
    assert (warm.patience, warm.smoothing, warm.min_steps) == (OFFLINE_PATIENCE, 0.0, 0)
    cold = plateau_rule("target", None, 0.01, warmup_steps=50, warm_started=False)
    assert (cold.patience, cold.min_steps) == (OFFLINE_PATIENCE, 50)
    sds = plateau_rule("sds", None, 0.01, warmup_steps=50, warm_started=True)
    assert (sds.patience, sds.min_steps) == (SDS_PATIENCE, 50) and 0 < sds.smoothing < 1
    assert plateau_rule("sds", 7, 0.01, 50, False).patience == 7  # an explicit patience wins


def test_a_flat_warm_started_loss_stops_after_the_patience() -> None:
    rule = plateau_rule("keyframes", None, 0.01, warmup_steps=50, warm_started=True)
    # 5 % gains for 4 steps, then flat within the tolerance
    losses = [1.0, 0.95, 0.90, 0.85] + [0.85 * (1 - 0.002 * (i % 3)) for i in range(30)]
    assert first_stop(rule, losses) == 4 + OFFLINE_PATIENCE


def test_steady_progress_never_stops() -> None:
    rule = plateau_rule("keyframes", None, 0.01, warmup_steps=0, warm_started=True)
    assert first_stop(rule, [0.985**i for i in range(200)]) is None  # 1.5 % per step
    # progress of 1 % every few steps still counts: 0.3 % per step is 1 % in 4 steps
    assert first_stop(rule, [0.997**i for i in range(200)]) is None


def test_a_cold_start_waits_for_the_warm_up() -> None:
    rule = plateau_rule("target", None, 0.01, warmup_steps=50, warm_started=False)
    assert first_stop(rule, [1.0] * 100) == 50


def test_sds_smooths_its_noisy_loss() -> None:
    rule = plateau_rule("sds", None, 0.01, warmup_steps=50, warm_started=True)
    # a loss falling 0.5 % per step under ±20 % noise keeps counting as progress
    falling = [0.995**i * (1.0 + 0.2 * math.sin(2.1 * i)) for i in range(150)]
    assert first_stop(rule, falling) is None
    assert first_stop(rule, [1.0 + 0.1 * math.sin(i) for i in range(200)]) is not None  # flat: stops


def test_patience_zero_never_stops() -> None:
    rule = plateau_rule("keyframes", 0, 0.01, warmup_steps=0, warm_started=True)
    assert first_stop(rule, [1.0] * 100) is None


@pytest.mark.parametrize("guidance", ["keyframes", "sds"])
def test_a_resumed_state_decides_as_the_uninterrupted_one(guidance: str) -> None:
    rule = plateau_rule(guidance, 5, 0.01, warmup_steps=10, warm_started=True)
    losses = [1.0 / (1 + 0.3 * i) + 0.01 * (i % 4) for i in range(40)] + [0.2] * 60
    whole = first_stop(rule, losses)
    state = PlateauState()
    assert first_stop(rule, losses[:12], state) is None
    resumed = PlateauState.from_dict(state.as_dict())
    assert whole is not None and first_stop(rule, losses[12:], resumed, start=13) == whole


def test_the_saved_state_keeps_its_names_and_an_old_checkpoint_without_it_starts_afresh() -> None:
    saved = {"ema": 0.5, "best": 0.4, "best_step": 7.0}  # what checkpoint.pt files hold under "plateau"
    state = PlateauState.from_dict(saved)
    assert (state.ema, state.best, state.best_step) == (0.5, 0.4, 7.0)
    assert state.as_dict() == saved
    for old in (None, {}):  # a checkpoint written before the plateau rule
        fresh = PlateauState.from_dict(old)
        assert math.isnan(fresh.ema) and fresh.best == math.inf and fresh.best_step == 0.0


def test_sds_compares_the_smoothed_loss_not_the_raw_one() -> None:
    """One lucky low draw must not freeze the best: smoothed, a slow steady fall keeps counting."""
    rule = plateau_rule("sds", None, 0.01, warmup_steps=50, warm_started=True)
    losses = [0.997**i for i in range(150)]
    losses[4] = 0.5  # a single outlier far below the trend
    assert first_stop(rule, losses) is None
    raw = PlateauRule(rule.patience, rule.tolerance, 0.0, rule.min_steps)
    assert first_stop(raw, losses) == 50  # raw, nothing beats the outlier: stops at the warm-up's end


def test_patience_one_stops_on_the_first_step_without_progress() -> None:
    rule = plateau_rule("keyframes", 1, 0.01, warmup_steps=0, warm_started=True)
    assert first_stop(rule, [1.0, 0.9, 0.8, 0.8]) == 4


def test_with_zero_tolerance_an_equal_loss_is_no_progress() -> None:
    rule = plateau_rule("keyframes", 3, 0.0, warmup_steps=0, warm_started=True)
    assert first_stop(rule, [1.0] * 20) == 4  # best at step 1; steps 2-4 only equal it
