"""The timeline scrub's controls in the key-pose editor (:mod:`flexiclip.ui.timeline`).

A slider for clip time ``t ∈ [0, 1]`` picks the nearest frame of the run (its frame
count is the Run column's *Frames*); the picture shows the in-between pose there, drawn
over faint onion skins of the previous (green) and next (purple) key poses, and a text
box holds its keypoints as JSON (canvas px of the editor), for checks and scripts.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gradio as gr

from flexiclip.ui.handlers import Actions, session_of
from flexiclip.ui.workdir import Workdir


@dataclass
class Timeline:
    """The scrub's components (see :func:`timeline_panel`)."""

    t: Any
    status: Any
    image: Any
    keypoints: Any

    def wire(self, workdir: Workdir, actions: Actions, frames: Any, after: list[Any]) -> None:
        """Refresh the scrub when its slider or ``frames`` change, and after each event of ``after``
        (key poses clicked, loaded, deleted; the loop switched)."""
        outputs = [self.status, self.image, self.keypoints]

        def on_scrub(t, n, request: gr.Request):
            return actions.scrub(session_of(workdir, request), t, n)

        for trigger in (self.t.change, frames.change):
            trigger(on_scrub, [self.t, frames], outputs, api_visibility="private", trigger_mode="always_last")
        for event in after:
            event.then(on_scrub, [self.t, frames], outputs, api_visibility="private")


def timeline_panel() -> Timeline:
    """The scrub's slider, status line, picture and keypoint box (inside the key-pose column)."""
    t = gr.Slider(0, 1, value=0.25, step=0.01, label="Scrub: time in the run (the nearest frame is shown)",
                  elem_id="scrub-time")
    status = gr.Markdown("", elem_id="scrub-status")
    image = gr.Image(label="In-between at this time, over the previous (green) and next (purple) keys",
                     interactive=False, elem_id="scrub-image")
    keypoints = gr.Textbox(label="Keypoints shown (canvas px, JSON)", interactive=False, max_lines=2,
                           elem_id="scrub-keypoints")
    return Timeline(t, status, image, keypoints)
