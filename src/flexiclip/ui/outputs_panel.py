"""The Run column's output options (:mod:`flexiclip.ui.outputs`): background, fit, sprite sheet, sticker."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gradio as gr

from flexiclip.ui.outputs import BACKGROUNDS, RunOutputs


@dataclass
class OutputsPanel:
    """The option widgets, in :meth:`values`' order."""

    background: Any
    fit: Any
    spritesheet: Any
    telegram: Any

    @property
    def inputs(self) -> list[Any]:
        return [self.background, self.fit, self.spritesheet, self.telegram]

    @staticmethod
    def values(background: str, fit: bool, spritesheet: bool, telegram: bool, motion_range: str = "") -> RunOutputs:
        """The widgets' values (and the motion file's range) as :class:`RunOutputs`."""
        return RunOutputs(background=background or "", fit=bool(fit), spritesheet=bool(spritesheet),
                          telegram=bool(telegram), motion_range=motion_range or "")


def outputs_panel() -> OutputsPanel:
    """The options (inside an accordion of the Run column)."""
    with gr.Accordion("Outputs (a transparent WebP always; more as chosen)", open=False):
        background = gr.Dropdown(list(BACKGROUNDS), value=BACKGROUNDS[0], allow_custom_value=True,
                                 label="GIF / MP4 background (transparent, white, black or #RRGGBB)",
                                 elem_id="background")
        with gr.Row():
            fit = gr.Checkbox(value=False, label="Fit: crop and scale to the clip's extent", elem_id="fit")
            spritesheet = gr.Checkbox(value=False, label="Sprite sheet (PNG + JSON + Godot .tres)",
                                      elem_id="spritesheet")
            telegram = gr.Checkbox(value=False, label="Telegram sticker (.tgs, .webm)", elem_id="telegram")
    return OutputsPanel(background, fit, spritesheet, telegram)
