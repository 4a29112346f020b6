"""The Gradio Blocks page of ``flexiclip ui``: clipart → motion → run → result.

Layout (left to right): **1 Clipart** (upload or bundled example, rig preview where a
click moves / adds / removes a keypoint), **2 Motion** (built-in motion or bundled clip,
pose editor, text prompt, or motion file), **3 Run** (frames, size, steps, seed, fps, output
options, Animate / Cancel, progress, GIF, animated SVG, MP4, contact sheet, downloads).
The ``animate`` API endpoint takes
``(clipart file, motion name or "", prompt, frames, size, steps, seed[, rig_files[, motion_file]])``
and returns ``(GIF file, run zip)``.
"""

from __future__ import annotations

import re
from typing import Any

import gradio as gr

from flexiclip.errors import FlexiClipError
from flexiclip.ui.handlers import RIG_MODES, Actions, ClipartShown, bundled_examples, session_of
from flexiclip.ui.motion_panel import motion_file_panel, wire_motion_file, wire_prompt_note
from flexiclip.ui.motion_sources import gpu_note
from flexiclip.ui.outputs_panel import OutputsPanel, outputs_panel
from flexiclip.ui.run_motion import SOURCES, library_choices
from flexiclip.ui.rig_uploads import RIG_EXTENSIONS
from flexiclip.ui.labels_panel import labels_panel, wire_labels
from flexiclip.ui.run_states import Watched
from flexiclip.ui.timeline_panel import timeline_panel
from flexiclip.ui.runs import DEFAULTS, LIMITS, RunCancelled, RunFiles
from flexiclip.ui.workdir import Workdir

TOUR = """# FlexiClip
**1** Upload a clipart (SVG, PNG, WebP, JPEG) or pick an example, then *Load*: the mesh, numbered
keypoints and skeleton appear. Click a keypoint, then its new place, to fix the rig.
**2** Choose the motion: a built-in one or a mocap clip, key poses (pick a time, click a keypoint, click where it
goes), a text prompt, or a motion file (BVH, OpenPose, COCO, MediaPipe).
**3** *Animate* (one run at a time on this server; the page shows your place in the queue)."""


#: Small results (64 px) fill their box instead of sitting in a corner.
CSS = """#result-gif img, #result-svg img { width: 100%; height: 100%; object-fit: contain; }
#result-gif img { image-rendering: pixelated; }
#rig-image .image-container, #pose-image .image-container, #result-gif .image-container,
#result-svg .image-container,
#scrub-image .image-container { padding-top: 2.2em; }"""  # the panel label sits above the picture, not on it


def plain(text: str) -> str:
    """``text`` shown as it is in a Markdown box: HTML and Markdown characters escaped, never dropped
    (an error about ``<script>`` keeps its ``<script>``)."""
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return re.sub(r"([\\`*_{}\[\]()#+\-.!|~])", r"\\\1", text)


def _shown(s: ClipartShown) -> tuple[Any, Any, Any, Any]:
    keep = gr.update()
    return (plain(s.status), s.rig_image if s.rig_image else keep, s.pose_image if s.pose_image else keep,
            s.keys if s.keys is not None else keep)


def _progress_reporter(progress: gr.Progress):
    def report(text: str, fraction: float | None) -> None:
        progress(fraction, desc=text)

    return report


def build_app(workdir: Workdir, actions: Actions) -> gr.Blocks:
    """The page; ``actions`` does the work (see :mod:`flexiclip.ui.handlers`)."""
    motions = library_choices()  # built-in motions, then the bundled mocap clips
    examples = list(bundled_examples())
    age = max(60, int(workdir.idle_seconds))  # Gradio's cached uploads live as long as an idle session
    with gr.Blocks(title="FlexiClip", delete_cache=(min(600, age), age)) as demo:
        gr.Markdown(TOUR)
        status = gr.Markdown("Load a clipart to begin.", elem_id="status")
        with gr.Row():
            with gr.Column(scale=1):
                gr.Markdown("### 1 Clipart")
                upload = gr.File(label="Clipart (SVG, PNG, WebP, JPEG)", file_types=[".svg", ".png", ".webp", ".jpg",
                                                                                    ".jpeg"], elem_id="clipart-upload")
                rig_upload = gr.File(label="Rig (optional): rig.json, or AniClipart keypoint SVG + skeleton TXT "
                                     "(+ layer JSON)", file_types=list(RIG_EXTENSIONS), file_count="multiple",
                                     elem_id="rig-upload")
                first = "pip" if "pip" in examples else (examples[0] if examples else None)
                example = gr.Dropdown(examples, value=first, label="or a bundled example", elem_id="example")
                load_btn = gr.Button("Load", variant="primary", elem_id="load")
                rig_mode = gr.Radio(list(RIG_MODES), value=RIG_MODES[0], label="Click on the rig to")
                rig_img = gr.Image(label="Mesh, keypoints and skeleton", interactive=False, elem_id="rig-image")
                labels_box, labels_btn = labels_panel()
            with gr.Column(scale=1):
                gr.Markdown("### 2 Motion")
                source = gr.Radio(list(SOURCES), value=SOURCES[0] if motions else SOURCES[1], label="Motion from",
                                  elem_id="source")
                with gr.Column(visible=bool(motions)) as builtin_box:
                    motion = gr.Dropdown(list(motions), value=next(iter(motions), None), label="Built-in motion",
                                         info=" · ".join(f"{k}: {v}" for k, v in motions.items()) or None)
                    cycles = gr.Slider(1, 4, value=1, step=1, label="Cycles")
                    amplitude = gr.Slider(0.1, 2, value=1, step=0.1, label="Amplitude")
                    part = gr.Textbox(label="Body part (optional, as --part: left arm, tail ...)", value="",
                                      elem_id="part")
                with gr.Column(visible=not motions) as poses_box:
                    key_t = gr.Slider(0, 1, value=0.5, step=0.05, label="Key time (0 = start, 1 = end)",
                                      elem_id="key-time")
                    pose_img = gr.Image(label="Pose at this key time (click a keypoint, then its new place)",
                                        interactive=False, elem_id="pose-image")
                    keys = gr.Dataframe(headers=["t", "moved keypoints (dx, dy px)"], value=[], interactive=False,
                                        label="Key poses", elem_id="key-table")
                    with gr.Row():
                        delete_btn = gr.Button("Delete key at this time")
                        loop = gr.Checkbox(value=True, label="Loop (return to the first pose)")
                    with gr.Row():
                        save_btn = gr.Button("Save keyframes.json")
                        keys_upload = gr.File(label="Load keyframes.json", file_types=[".json"], elem_id="keys-upload")
                    keys_file = gr.File(label="keyframes.json", interactive=False, visible=False)
                    timeline = timeline_panel()
                with gr.Column(visible=False) as prompt_box:
                    prompt = gr.Textbox(label="Text prompt", placeholder="a man dancing")
                    model = gr.Textbox(value="", label="Text-to-video model (a folder of the server's models)",
                                       placeholder="empty: a built-in motion picked from the prompt (no model here)"
                                       if actions.models.picks_offline("")
                                       else f"empty: the server's model ({actions.models.default_label})")
                    model_info = gr.Markdown(plain(actions.models.note("") + gpu_note()))
                motion_files = motion_file_panel()
            with gr.Column(scale=1):
                gr.Markdown("### 3 Run")
                with gr.Row():
                    frames = gr.Number(DEFAULTS["frames"], label="Frames", precision=0, minimum=LIMITS["frames"][0],
                                       maximum=LIMITS["frames"][1], elem_id="frames")
                    size = gr.Number(DEFAULTS["size"], label="Size (px)", precision=0, minimum=LIMITS["size"][0],
                                     maximum=LIMITS["size"][1], elem_id="size")
                with gr.Row():
                    steps = gr.Number(DEFAULTS["steps"], label="Steps", precision=0, minimum=LIMITS["steps"][0],
                                      maximum=LIMITS["steps"][1], elem_id="steps")
                    seed = gr.Number(0, label="Seed", precision=0, elem_id="seed")
                    fps = gr.Number(DEFAULTS["fps"], label="fps", precision=0, minimum=LIMITS["fps"][0],
                                    maximum=LIMITS["fps"][1], elem_id="fps")
                outputs = outputs_panel()
                with gr.Row():
                    run_btn = gr.Button("Animate", variant="primary", elem_id="animate")
                    cancel_btn = gr.Button("Cancel", variant="stop", elem_id="cancel")
                run_status = gr.Markdown("", elem_id="run-status")
                gif = gr.Image(label="Animation (GIF)", interactive=False, height=300, elem_id="result-gif")
                svg = gr.Image(label="Animated SVG (plays in the page)", interactive=False, height=300,
                               elem_id="result-svg")
                # FlexiClip's own SVG, shown as an <img>: no "SVG watermark not supported" warning per run
                svg.watermark = None  # type: ignore[assignment]
                mp4 = gr.Video(label="MP4", interactive=False, height=300)
                sheet = gr.Image(label="Contact sheet", interactive=False, height=160)
                downloads = gr.File(label="Downloads (run zip, GIF, MP4, SVG, Lottie, WebP; sprite sheet and sticker "
                                    "as chosen)", file_count="multiple",
                                    interactive=False, elem_id="downloads")
        # the API endpoint's own (hidden) inputs and outputs
        with gr.Row(visible=False):
            api_clipart = gr.File()
            api_motion, api_prompt = gr.Textbox(), gr.Textbox()
            api_frames, api_size, api_steps, api_seed = (gr.Number(precision=0) for _ in range(4))
            api_rig, api_motion_file = gr.File(file_count="multiple", value=None), gr.File(value=None)
            api_gif, api_zip = gr.File(), gr.File()
            api_btn = gr.Button()

        # -- clipart and rig ---------------------------------------------------------------
        shown = [status, rig_img, pose_img, keys]

        def on_load(up, rig_up, ex, request: gr.Request):
            return _shown(actions.load_clipart(session_of(workdir, request), up, rig_up, ex))

        # loads parse and mesh: a few at once (limits.max_loads), the others wait in the queue
        slots = actions.limits.max_loads
        loaded = load_btn.click(on_load, [upload, rig_upload, example], shown, concurrency_limit=slots,
                                concurrency_id="load", api_visibility="private")
        # one drawing at a time: an upload clears the example, an example clears the upload
        upload.upload(lambda: None, None, example, queue=False, api_visibility="private")
        example.input(lambda: None, None, upload, queue=False, api_visibility="private")

        def on_rig_click(mode, t, evt: gr.SelectData, request: gr.Request):
            return _shown(actions.rig_click(session_of(workdir, request), mode, evt.index, t))

        rig_clicked = rig_img.select(on_rig_click, [rig_mode, key_t], shown, concurrency_limit=slots,
                                     concurrency_id="load", api_visibility="private")

        # -- motion ---------------------------------------------------------------------------
        def on_source(src):
            return tuple(gr.update(visible=src == name) for name in SOURCES)

        source.change(on_source, source, [builtin_box, poses_box, prompt_box, motion_files.box],
                      api_visibility="private", queue=False)
        wire_motion_file(motion_files, workdir, actions, plain)
        wire_prompt_note(prompt, model, model_info, workdir, actions, plain, gpu_note())
        pose_out = [status, pose_img, keys]

        def pose_result(s: ClipartShown):
            keep = gr.update()
            return plain(s.status), s.pose_image or keep, s.keys if s.keys is not None else keep

        def on_pose_click(t, evt: gr.SelectData, request: gr.Request):
            return pose_result(actions.pose_click(session_of(workdir, request), t, evt.index))

        pose_clicked = pose_img.select(on_pose_click, key_t, pose_out, api_visibility="private")

        def on_time(t, request: gr.Request):
            return pose_result(actions.pose_at(session_of(workdir, request), t))

        key_t.change(on_time, key_t, pose_out, api_visibility="private", trigger_mode="always_last")

        def on_delete(t, request: gr.Request):
            return pose_result(actions.delete_key(session_of(workdir, request), t))

        deleted = delete_btn.click(on_delete, key_t, pose_out, api_visibility="private")
        def on_loop(v, request: gr.Request):  # the loop's rest start is a row of the table
            sess = session_of(workdir, request)
            actions.set_loop(sess, v)
            return sess.editor.rows() if sess.editor is not None else gr.update()

        looped = loop.change(on_loop, loop, keys, api_visibility="private")

        def on_save(request: gr.Request):
            text, path = actions.save_keys(session_of(workdir, request))
            return plain(text), gr.update(value=path, visible=path is not None)

        save_btn.click(on_save, None, [status, keys_file], api_visibility="private")

        def on_keys_upload(up, t, request: gr.Request):
            return pose_result(actions.load_keys(session_of(workdir, request), up, t))

        keys_loaded = keys_upload.upload(on_keys_upload, [keys_upload, key_t], pose_out, api_visibility="private")

        def loop_shown(request: gr.Request):  # a loaded file's "loop" is the checkbox's too
            editor = session_of(workdir, request).editor
            return gr.update(value=editor.loop) if editor is not None else gr.update()

        keys_loaded.then(loop_shown, None, loop, api_visibility="private", queue=False)
        model.submit(lambda m: plain(actions.models.note(m)), model, model_info, api_visibility="private")

        wire_labels(workdir, actions, labels_box, labels_btn, part, shown, [loaded, rig_clicked], _shown)
        timeline.wire(workdir, actions, frames, [pose_clicked, deleted, looped, keys_loaded, loaded, rig_clicked])

        # -- runs -------------------------------------------------------------------------------
        run_out = [run_status, gif, svg, mp4, sheet, downloads]

        def on_queue(request: gr.Request):  # at the click: a new run, nothing of the last one on screen
            sess = session_of(workdir, request)
            sess.cancel.clear()
            sess.shown_run = None
            return ("queued: waiting for the server (your place shows on the animation box)",) + (None,) * 5

        def on_run(src, mot, cyc, amp, prm, mdl, n, sz, st, sd, rate, body_part, span, bg, fit, sheet_on, sticker,
                   request: gr.Request, progress=gr.Progress()):  # noqa: B008 - Gradio's way to hand an event its tracker
            """The status line as the run goes (its results follow in on_results)."""
            sess = session_of(workdir, request)
            if sess.cancel.is_set():  # Cancel pressed while it waited in the queue
                yield "cancelled before it started"
                return
            watched: Watched[RunFiles] = Watched(
                lambda report: actions.animate(sess, src, mot, cyc, amp, prm, mdl, n, sz, st, sd, report, fps=rate,
                                               part=body_part,
                                               out=OutputsPanel.values(bg, fit, sheet_on, sticker, span)), sess.cancel)
            for text, fraction in watched.updates():
                progress(fraction, desc=text)
                yield plain(text)
            files, exc = watched.result, watched.error
            if isinstance(exc, RunCancelled):
                yield plain(f"cancelled: {exc}")
            elif isinstance(exc, (FlexiClipError, OSError)):  # the full reason; nothing of an earlier run shown
                yield plain(actions.error(exc))
            elif exc is not None or files is None:
                raise exc or RuntimeError("the run returned nothing")
            else:
                sess.shown_run = files
                note = f" · {files.note}" if files.note else ""
                yield plain(f"done: {files.folder.name} ({int(n)} frames){note} · {sess.rig_origin}")

        def on_results(request: gr.Request):  # the results of the run the status names, or none
            files: RunFiles | None = session_of(workdir, request).shown_run
            if files is None:
                return (None,) * 5
            return (str(files.gif), str(files.svg) if files.svg else None, str(files.mp4) if files.mp4 else None,
                    str(files.contact_sheet) if files.contact_sheet else None, [str(p) for p in files.downloads()])

        run_btn.click(on_queue, None, run_out, queue=False, api_visibility="private").then(
            on_run, [source, motion, cycles, amplitude, prompt, model, frames, size, steps, seed, fps, part,
                     motion_files.motion_range, *outputs.inputs],
            run_status,
            concurrency_limit=1, concurrency_id="animate", api_visibility="private",
            show_progress_on=[gif]).then(  # one progress bar (step, loss, ETA), not six
            on_results, None, run_out[1:], api_visibility="private", queue=False)

        def on_cancel(request: gr.Request):  # the run's own stream says "cancelling", then "cancelled"
            session_of(workdir, request).cancel.set()  # (an answer here could land after "cancelled": none)

        cancel_btn.click(on_cancel, None, None, queue=False, api_visibility="private")

        def animate_api(clipart, motion_name, text, n, sz, st, sd, request: gr.Request, rig_files=None,
                        motion_file=None, progress=gr.Progress()):  # noqa: B008 - as in on_run
            try:
                files = actions.animate_api(session_of(workdir, request), clipart, motion_name or "", text or "",
                                            n, sz, st, sd, _progress_reporter(progress), rig_files=rig_files,
                                            motion_file=motion_file)
            except (FlexiClipError, OSError) as exc:
                raise gr.Error(actions.error(exc), print_exception=False) from None
            return str(files.gif), str(files.zip)

        api_btn.click(animate_api, [api_clipart, api_motion, api_prompt, api_frames, api_size, api_steps, api_seed,
                                    api_rig, api_motion_file],
                      [api_gif, api_zip], api_name="animate", concurrency_limit=1, concurrency_id="animate")

        def on_unload(request: gr.Request):  # the tab was closed: its memory now, its files when it expires
            workdir.release(getattr(request, "session_hash", None))

        demo.unload(on_unload)
    return demo
