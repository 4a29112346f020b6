"""The body-part labels' editor on the page (:mod:`flexiclip.ui.labels_editor`): a box of
``chain -> label`` rows under the mesh preview and an *Apply labels* button; the built-in
motion's *Body part* box lists the rig's parts."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gradio as gr

from flexiclip.ui.handlers import Actions, ClipartShown, session_of
from flexiclip.ui.labels_editor import label_rows, part_names
from flexiclip.ui.workdir import Workdir


def labels_panel() -> tuple[Any, Any]:
    """The rows box and the Apply button."""
    box = gr.Textbox(label="Body parts (keypoints from the attachment out -> name; edit and apply)", lines=4,
                     max_lines=16, elem_id="part-labels")
    button = gr.Button("Apply labels", elem_id="apply-labels")
    return box, button


def wire_labels(workdir: Workdir, actions: Actions, box: Any, button: Any, part: Any, shown: list[Any],
                after: list[Any], show: Callable[[ClipartShown], tuple]) -> None:
    """Apply edited rows (the outputs ``shown``, filled by ``show`` as after a load); after each event
    of ``after`` and after an apply, refresh the rows and the part choices from the session's rig."""

    def current(request: gr.Request):
        view = session_of(workdir, request).view
        if view is None:
            return gr.update(), gr.update()
        body = view.body
        names = ", ".join(part_names(body)) or "none found"
        return label_rows(body), gr.update(info=f"parts of this rig: {names}")

    def on_apply(text, request: gr.Request):
        return show(actions.relabel(session_of(workdir, request), text))

    applied = button.click(on_apply, box, shown, api_visibility="private")
    for event in [*after, applied]:
        event.then(current, None, [box, part], api_visibility="private")
