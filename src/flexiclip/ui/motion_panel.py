"""The Motion column's *Motion file* box (:mod:`flexiclip.ui.motion_files`) and the offline
prompt's note (:func:`flexiclip.ui.run_motion.offline_choice`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gradio as gr

from flexiclip.errors import FlexiClipError
from flexiclip.ui.handlers import Actions, session_of
from flexiclip.ui.motion_files import MOTION_UPLOAD_KINDS, import_motion
from flexiclip.ui.run_motion import offline_choice
from flexiclip.ui.workdir import Workdir


@dataclass
class MotionFilePanel:
    """The upload, its ``START:END`` box and its status line."""

    box: Any
    upload: Any
    motion_range: Any
    status: Any


def motion_file_panel(visible: bool = False) -> MotionFilePanel:
    """The *Motion file* column (shown when the source is "Motion file")."""
    with gr.Column(visible=visible) as box:
        upload = gr.File(label="Motion file: BVH, OpenPose JSON (several files or a .zip of the folder), COCO or "
                         "MediaPipe JSON", file_types=list(MOTION_UPLOAD_KINDS), file_count="multiple",
                         elem_id="motion-upload")
        motion_range = gr.Textbox(label="Seconds of the clip to use, START:END (empty: all of it)", value="",
                                  placeholder="0.5:2", elem_id="motion-range")
        status = gr.Markdown("", elem_id="motion-status")
    return MotionFilePanel(box, upload, motion_range, status)


def wire_motion_file(panel: MotionFilePanel, workdir: Workdir, actions: Actions, plain: Any) -> None:
    """Read an upload at once (its reason shown when refused); a cleared upload forgets it."""

    def on_upload(files, request: gr.Request):
        sess = session_of(workdir, request)
        sess.motion = None
        uploads = [str(f) for f in ([files] if isinstance(files, str) else files or [])]
        try:
            workdir.make_room(sess, need=2 * workdir.max_upload_bytes)  # the upload and what a zip unpacks to
            sess.motion = import_motion(sess, uploads, workdir.max_upload_bytes)
        except (FlexiClipError, OSError) as exc:
            return plain(actions.error(exc))
        return plain(sess.motion.describe() + "; the run retargets it onto the rig's named parts")

    def on_clear(request: gr.Request):
        session_of(workdir, request).motion = None
        return ""

    panel.upload.upload(on_upload, panel.upload, panel.status, api_visibility="private",
                        concurrency_limit=actions.limits.max_loads, concurrency_id="load")  # as clipart loads
    panel.upload.clear(on_clear, None, panel.status, api_visibility="private", queue=False)


def wire_prompt_note(prompt: Any, model: Any, info: Any, workdir: Workdir, actions: Actions, plain: Any,
                     gpu_note: str) -> None:
    """Under the prompt: the model it will use, or (none on this server) the motion it picks offline."""

    def on_prompt(text, typed, request: gr.Request):
        view = session_of(workdir, request).view
        if not actions.models.picks_offline(typed) or view is None or not (text or "").strip():
            return plain(actions.models.note(typed) + gpu_note)
        return plain(offline_choice(view, text)[1])

    prompt.change(on_prompt, [prompt, model], info, api_visibility="private", trigger_mode="always_last")
