"""When a run has stopped improving: the early stop of :class:`~flexiclip.train.trainer.Trainer`.

The two kinds of prior give losses of different character, so they get different rules
(:func:`plateau_rule`):

* **Offline priors** (``target``, ``keyframes``): the loss is a closed-form distance to a
  fixed video, the same every time for the same parameters (only the flow score's noise
  level is drawn, and its term is tiny). It is compared raw, and a short patience
  suffices. Measured on the sample cliparts, these runs reach their lowest loss after
  25–30 steps and then get worse as the learning rate finishes its warm-up; a long
  patience only spends time making the result worse.
* **Diffusion prior** (``sds``): each step's loss is one noisy draw. It is smoothed by an
  exponential moving average, and the patience is long.

A run that starts from the rest pose (no key poses to fit the curves to) never stops before
the learning-rate warm-up has ended: with the tiny early learning rates a slow start
could look like a plateau. A run warm-started on its key poses starts near its answer
and may stop as soon as the patience has passed.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Patience of the offline priors' rule (steps without a ``tolerance`` gain).
OFFLINE_PATIENCE = 4
#: Patience of the diffusion prior's rule.
SDS_PATIENCE = 40
#: Exponential-moving-average factor of the diffusion prior's loss.
SDS_SMOOTHING = 0.9


@dataclass
class PlateauRule:
    """When to stop.

    Attributes
    ----------
    patience : int
        Steps without progress that end the run; 0 never stops.
    tolerance : float
        Relative gain below the best (smoothed) loss that counts as progress.
    smoothing : float
        Factor ``β`` of the moving average ``m ← β m + (1 − β) loss``; 0 compares raw losses.
    min_steps : int
        The run never stops before this step.
    """

    patience: int
    tolerance: float
    smoothing: float
    min_steps: int


@dataclass
class PlateauState:
    """Bookkeeping of :class:`PlateauRule` (saved in ``checkpoint.pt`` as a dict).

    ``ema`` is the (smoothed) latest loss (NaN before the first step), ``best`` the lowest
    one that counted as progress and ``best_step`` its step.
    """

    ema: float = float("nan")
    best: float = float("inf")
    best_step: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return {"ema": self.ema, "best": self.best, "best_step": self.best_step}

    @classmethod
    def from_dict(cls, state: dict[str, float] | None) -> PlateauState:
        state = state or {}
        return cls(float(state.get("ema", float("nan"))), float(state.get("best", float("inf"))),
                   float(state.get("best_step", 0.0)))

    def update(self, rule: PlateauRule, step: int, total: float) -> bool:
        """Take the loss ``total`` of step ``step``; True once the run has plateaued."""
        self.ema = total if self.ema != self.ema or rule.smoothing <= 0 else (
            rule.smoothing * self.ema + (1.0 - rule.smoothing) * total)
        if self.ema < self.best * (1.0 - rule.tolerance):
            self.best, self.best_step = self.ema, float(step)
        return (rule.patience > 0 and step >= max(rule.min_steps, rule.patience)
                and step - self.best_step >= rule.patience)


def plateau_rule(guidance: str, patience: int | None, tolerance: float, warmup_steps: int,
                 warm_started: bool) -> PlateauRule:
    """The early-stop rule of a run.

    Parameters
    ----------
    guidance : str
        ``"sds"``, ``"target"`` or ``"keyframes"``.
    patience : int or None
        ``OptimConfig.plateau_patience``: ``None`` picks the prior's default
        (:data:`OFFLINE_PATIENCE` or :data:`SDS_PATIENCE`), 0 never stops.
    tolerance : float
        ``OptimConfig.plateau_tolerance``.
    warmup_steps : int
        Length of the learning-rate warm-up.
    warm_started : bool
        Whether the trajectories start fitted to key poses.
    """
    offline = guidance != "sds"
    if patience is None:
        patience = OFFLINE_PATIENCE if offline else SDS_PATIENCE
    smoothing = 0.0 if offline else SDS_SMOOTHING
    min_steps = 0 if (offline and warm_started) else warmup_steps
    return PlateauRule(int(patience), float(tolerance), smoothing, int(min_steps))
