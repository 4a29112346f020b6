"""The web app's actions, written against plain values so they test without a browser.

Each action takes the session (from Gradio's session hash) and the widgets' values,
and returns what the page shows. User mistakes come back as the CLI's one-line
message (``flexiclip: error: ...``), never as a traceback.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexiclip.errors import FlexiClipError, InputError
from flexiclip.examples import EXAMPLES
from flexiclip.io_utils import atomic_write_text, inside
from flexiclip.rig.rig_json import save_rig_json
from flexiclip.ui.motion_sources import builtin_keyframes
from flexiclip.ui.pose_editor import PoseEditor, key_time
from flexiclip.ui.previews import EDIT_SIZE, PREVIEW_SCALE, ClipartView
from flexiclip.ui.rig_edits import add_keypoint, move_keypoint, nearest_keypoint, remove_keypoint
from flexiclip.ui.runs import Report, RunFiles, Runner, RunRequest
from flexiclip.ui.workdir import Session, Workdir

log = logging.getLogger(__name__)

SOURCES = ("Built-in motion", "Key poses", "Text prompt")
RIG_MODES = ("Move keypoint", "Add keypoint", "Remove keypoint")


def error_line(exc: BaseException) -> str:
    """The command line's one-line message for ``exc``."""
    if isinstance(exc, OSError) and not isinstance(exc, FlexiClipError):
        text = f"{exc.strerror or exc}: {exc.filename or ''}".rstrip(": ")
    else:
        text = str(exc)
    return "flexiclip: error: " + " ".join(text.split())


def bundled_examples() -> dict[str, Path]:
    """Label → path of the bundled cliparts (``examples/**/*.svg``, rig files excluded)."""
    found = sorted(p for p in EXAMPLES.rglob("*.svg") if "_keypoint" not in p.stem)
    return {str(p.relative_to(EXAMPLES).with_suffix("")): p for p in found}


@dataclass
class ClipartShown:
    """What loading a clipart or editing its rig shows."""

    status: str
    rig_image: str | None = None
    pose_image: str | None = None
    keys: list[list[object]] | None = None


def _canvas_xy(index: object) -> tuple[float, float]:
    """Gradio's select index ``[x, y]`` in preview pixels → canvas point."""
    if not isinstance(index, (list, tuple)) or len(index) != 2:
        raise InputError("click on the image to place a point")
    return float(index[0]) / PREVIEW_SCALE, float(index[1]) / PREVIEW_SCALE


class Actions:
    """The page's actions over a :class:`Workdir` and one :class:`Runner`.

    Parameters
    ----------
    workdir : Workdir
        Session folders and the upload limit.
    runner : Runner
        Shared by every session (one run at a time).
    model : str
        Text-to-video model for prompt-only runs ("" = none configured).
    """

    def __init__(self, workdir: Workdir, runner: Runner, model: str = "") -> None:
        self.workdir, self.runner, self.model = workdir, runner, model

    # -- clipart and rig ------------------------------------------------------------------------
    def _show(self, sess: Session, status: str, t: float = 0.0) -> ClipartShown:
        view: ClipartView = sess.view
        rig_png = view.rig_preview(inside(sess.folder, "preview_rig.png"))
        pose_png = self._pose_png(sess, t)
        return ClipartShown(status, str(rig_png), pose_png, sess.editor.rows())

    def _pose_png(self, sess: Session, t: float) -> str:
        editor: PoseEditor = sess.editor
        moved = set(editor.keys.get(key_time(t), {}))
        return str(sess.view.pose_preview(editor.pose(t), inside(sess.folder, "preview_pose.png"),
                                          selected=editor.selected, moved=moved))

    def _save_rig(self, sess: Session) -> Path:
        path = inside(sess.folder, "rig.json")
        save_rig_json(sess.view.rig, path, EDIT_SIZE)
        return path

    def load_clipart(self, sess: Session, upload: str | None, rig_upload: str | None, example: str | None) -> ClipartShown:
        """Load an uploaded clipart (with an optional rig.json) or a bundled example."""
        try:
            if upload:
                path = sess.import_upload(upload, self.workdir.max_upload_bytes)
            elif example:
                path = bundled_examples().get(example)
                if path is None:
                    raise InputError(f"no bundled example named {example!r}")
            else:
                raise InputError("upload a clipart (SVG, PNG, WebP or JPEG) or pick a bundled example")
            rig = None
            if rig_upload:
                rig = sess.import_upload(rig_upload, self.workdir.max_upload_bytes, kinds=(".json",), what="rig")
            view = ClipartView(path, rig=rig, max_svg_bytes=self.workdir.max_upload_bytes)
        except (FlexiClipError, OSError) as exc:
            return ClipartShown(error_line(exc))
        sess.view, sess.rig_pick = view, None
        sess.editor = PoseEditor(rest=np.asarray(view.rig.keypoints, dtype=np.float64), size=EDIT_SIZE)
        self._save_rig(sess)
        return self._show(sess, view.summary())

    def rig_click(self, sess: Session, mode: str, index: object, t: float) -> ClipartShown:
        """Edit the rig by a click on its preview (move: pick, then place; add; remove)."""
        if sess.view is None:
            return ClipartShown("load a clipart first")
        try:
            xy = _canvas_xy(index)
            view: ClipartView = sess.view
            rig = view.rig
            if mode == "Add keypoint":
                new_rig, status = add_keypoint(rig, xy), f"keypoint {rig.num_keypoints} added"
            else:
                hit = nearest_keypoint(rig.keypoints, xy)
                if mode == "Remove keypoint":
                    if hit is None:
                        return ClipartShown("no keypoint there: click on a numbered dot to remove it")
                    new_rig, status = remove_keypoint(rig, hit), f"keypoint {hit} removed"
                elif sess.rig_pick is None:
                    if hit is None:
                        return ClipartShown("no keypoint there: click on a numbered dot to pick it")
                    sess.rig_pick = hit
                    return ClipartShown(f"keypoint {hit} picked: click its new place")
                else:
                    new_rig, status = move_keypoint(rig, sess.rig_pick, xy), f"keypoint {sess.rig_pick} moved"
                    sess.rig_pick = None
            new_view = ClipartView(view.path, rig=new_rig, max_svg_bytes=self.workdir.max_upload_bytes)
        except (FlexiClipError, OSError) as exc:
            sess.rig_pick = None
            return ClipartShown(error_line(exc))
        sess.view = new_view
        if mode == "Remove keypoint":
            sess.editor.drop_keypoint(hit)
        sess.editor.rest = np.asarray(new_view.rig.keypoints, dtype=np.float64)
        self._save_rig(sess)
        return self._show(sess, f"{status}; {new_view.summary()}", t)

    # -- pose editor ------------------------------------------------------------------------------
    def pose_click(self, sess: Session, t: float, index: object) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        try:
            status = sess.editor.click(t, _canvas_xy(index))
        except FlexiClipError as exc:
            return ClipartShown(error_line(exc))
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    def pose_at(self, sess: Session, t: float) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        sess.editor.selected = None
        has = key_time(t) in sess.editor.keys
        status = f"t = {key_time(t):g}: " + ("key pose" if has else "no key pose yet (rest pose shown)")
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    def delete_key(self, sess: Session, t: float) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        status = sess.editor.delete_key(t)
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    def set_loop(self, sess: Session, loop: bool) -> None:
        if sess.editor is not None:
            sess.editor.loop = bool(loop)

    def save_keys(self, sess: Session) -> tuple[str, str | None]:
        if sess.editor is None or not sess.editor.keys:
            return "no key poses to save yet", None
        path = sess.editor.save(inside(sess.folder, "keyframes.json"))
        return f"saved {len(sess.editor.keys)} key poses", str(path)

    def load_keys(self, sess: Session, upload: str | None, t: float) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        if not upload:
            return ClipartShown("choose a keyframes.json to load")
        try:
            status = sess.editor.load(sess.import_upload(upload, self.workdir.max_upload_bytes, kinds=(".json",),
                                                         what="keyframes"))
        except (FlexiClipError, OSError) as exc:
            return ClipartShown(error_line(exc))
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    # -- runs -------------------------------------------------------------------------------------
    def _keyframes_file(self, sess: Session, name: str, data: dict) -> Path:
        data = dict(data)
        data.setdefault("size", EDIT_SIZE)  # the rig's canvas: load_keyframes rescales to the run's
        return atomic_write_text(inside(sess.inputs, name), json.dumps(data, indent=1))

    def animate(self, sess: Session, source: str, motion: str, cycles: float, amplitude: float, prompt: str,
                model: str, frames: int, size: int, steps: int, seed: int, report: Report) -> RunFiles:
        """Run an animation of the session's clipart; raises :class:`FlexiClipError` on bad input."""
        if sess.view is None:
            raise InputError("load a clipart first")
        view: ClipartView = sess.view
        out = sess.new_run_folder()
        sess.inputs.mkdir(parents=True, exist_ok=True)
        keyframes = None
        if source == "Built-in motion":
            if not motion:
                raise InputError("pick a built-in motion")
            data = builtin_keyframes(motion, view.rig, int(frames), cycles=cycles, amplitude=amplitude, size=EDIT_SIZE)
            keyframes = self._keyframes_file(sess, f"{out.name}_keyframes.json", data)
        elif source == "Key poses":
            if not sess.editor.keys:
                raise InputError("no key poses yet: pick a time, click a keypoint, then click where it goes")
            keyframes = self._keyframes_file(sess, f"{out.name}_keyframes.json", sess.editor.to_keyframes())
        elif not prompt.strip():
            raise InputError("type a text prompt")
        rig = self._save_rig(sess)
        req = RunRequest(clipart=view.path, out=out, frames=frames, size=size, steps=steps, seed=seed, rig=rig,
                         keyframes=keyframes, prompt=prompt or "", model=(model or self.model).strip())
        return self.runner.run(req, sess.cancel, report)

    def animate_api(self, sess: Session, upload: str | None, motion: str, prompt: str, frames: int, size: int,
                    steps: int, seed: int, report: Report) -> RunFiles:
        """The ``animate`` API: a clipart file and a motion name or a prompt."""
        if not upload:
            raise InputError("give a clipart file")
        if not (motion or "").strip() and not (prompt or "").strip():
            raise InputError("give a built-in motion name (see `flexiclip motions`) or a text prompt")
        path = sess.import_upload(upload, self.workdir.max_upload_bytes)
        sess.view = ClipartView(path, max_svg_bytes=self.workdir.max_upload_bytes)
        sess.editor = PoseEditor(rest=np.asarray(sess.view.rig.keypoints, dtype=np.float64), size=EDIT_SIZE)
        source = "Built-in motion" if (motion or "").strip() else "Text prompt"
        return self.animate(sess, source, (motion or "").strip(), 1.0, 1.0, prompt or "", "", frames, size, steps,
                            seed, report)


def session_of(workdir: Workdir, request: object) -> Session:
    """The session of a Gradio request (its ``session_hash``)."""
    return workdir.session(getattr(request, "session_hash", None))


