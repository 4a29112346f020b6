"""The web app's actions, written against plain values so they test without a browser.

Each action takes the session (from Gradio's session hash) and the widgets' values,
and returns what the page shows. User mistakes come back as the CLI's one-line
message (``flexiclip: error: ...``), never as a traceback.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexiclip.errors import FlexiClipError, InputError
from flexiclip.examples import EXAMPLES
from flexiclip.io_utils import atomic_write_text, inside
from flexiclip.rig.rig import Rig, rig_line
from flexiclip.rig.rig_json import save_rig_json
from flexiclip.ui import limits as lim
from flexiclip.ui.labels_editor import parse_label_rows, part_names
from flexiclip.ui.models import ModelPolicy
from flexiclip.ui.pose_editor import PoseEditor, key_time
from flexiclip.ui.previews import EDIT_SIZE, PREVIEW_SCALE, ClipartView
from flexiclip.ui.rig_edits import add_keypoint, move_keypoint, nearest_keypoint, remove_keypoint
from flexiclip.ui.rig_uploads import RIG_EXTENSIONS, choose_rig, count_circles
from flexiclip.ui.timeline import describe as describe_scrub
from flexiclip.ui.timeline import scrub
from flexiclip.ui.motion_files import import_motion, is_keyframes_file
from flexiclip.ui.outputs import RunOutputs, published_copy
from flexiclip.ui.run_motion import SOURCES, choose_motion
from flexiclip.ui.runs import DEFAULTS, LIMITS, Report, RunFiles, Runner, RunRequest, check_limits
from flexiclip.ui.workdir import Session, Workdir

log = logging.getLogger(__name__)

#: Room a run needs in the work folder, per frame pixel (frames, GIF, MP4, zip and published copies).
RUN_BYTES_PER_PIXEL_FRAME = 16
RIG_MODES = ("Move keypoint", "Add keypoint", "Remove keypoint")


def error_line(exc: BaseException) -> str:
    """The command line's one-line message for ``exc`` (the bundled examples' folder as ``examples``)."""
    if isinstance(exc, OSError) and not isinstance(exc, FlexiClipError):
        text = f"{exc.strerror or exc}: {Path(str(exc.filename or '')).name}".rstrip(": ")
    else:
        text = str(exc)
    return "flexiclip: error: " + " ".join(text.replace(str(EXAMPLES), "examples").split())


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
    model : str or ModelPolicy
        Text-to-video model for prompt-only runs ("" = none configured), or the full policy
        (with ``--models-dir``).
    limits : WebLimits
        What one request may cost.
    """

    def __init__(self, workdir: Workdir, runner: Runner, model: str | ModelPolicy = "",
                 limits: lim.WebLimits | None = None) -> None:
        self.workdir, self.runner = workdir, runner
        self.models = model if isinstance(model, ModelPolicy) else ModelPolicy(default=model).check_default()
        self.limits = limits or lim.WebLimits(max_request_bytes=workdir.max_upload_bytes)
        self.gate = lim.LoadGate(self.limits)

    @property
    def model(self) -> str:
        return self.models.default

    def error(self, exc: BaseException) -> str:
        """:func:`error_line` without any path of this server."""
        return self.workdir.scrub(error_line(exc))

    def _view(self, path: Path, rig: Rig | Path | None = None, rig_files: dict[str, Path] | None = None) -> ClipartView:
        """Load ``path`` within the load gate (slots and memory estimate checked first)."""
        with self.gate.admit(lim.load_estimate(path)):
            view = ClipartView(path, rig=rig, max_svg_bytes=self.workdir.max_upload_bytes, rig_files=rig_files)
        lim.check_keypoint_count(view.rig.num_keypoints, self.limits)
        return view

    # -- clipart and rig ------------------------------------------------------------------------
    def _show(self, sess: Session, status: str, t: float = 0.0) -> ClipartShown:
        view: ClipartView = sess.view
        rig_png = view.rig_preview(inside(sess.folder, "preview_rig.png"))
        shown = self.workdir.publish(sess, "rig", [rig_png])[0]
        return ClipartShown(status, str(shown), self._pose_png(sess, t), sess.editor.rows())

    def _pose_png(self, sess: Session, t: float) -> str:
        editor: PoseEditor = sess.editor
        moved = set(editor.keys.get(key_time(t), {}))
        png = sess.view.pose_preview(editor.pose(t), inside(sess.folder, "preview_pose.png"),
                                     selected=editor.selected, moved=moved)
        return str(self.workdir.publish(sess, "pose", [png])[0])

    def _save_rig(self, sess: Session) -> Path:
        path = inside(sess.folder, "rig.json")
        save_rig_json(sess.view.rig, path, EDIT_SIZE)
        return path

    def load_clipart(self, sess: Session, upload: str | None, rig_upload: str | list[str] | None,
                     example: str | None) -> ClipartShown:
        """Load an uploaded clipart (with optional rig files: a rig.json, or AniClipart's keypoint
        SVG + skeleton TXT + layer JSON) or a bundled example. Each load's uploads go to a
        fresh folder (no rig file of an earlier load is found beside the new clipart); a
        refused upload is deleted (Gradio's copy and the session's)."""
        rig_uploads = [str(u) for u in ([rig_upload] if isinstance(rig_upload, (str, Path)) else rig_upload or [])]
        try:
            self.workdir.make_room(sess, need=2 * self.workdir.max_upload_bytes)
        except InputError as exc:
            return ClipartShown(self.error(exc))
        folder = sess.new_load_folder()
        try:
            if upload:
                path = sess.import_upload(upload, self.workdir.max_upload_bytes, into=folder)
                lim.check_clipart_file(path, self.limits)
            elif example:
                found = bundled_examples().get(example)
                if found is None:
                    raise InputError(f"no bundled example named {example!r}")
                path = found
            else:
                raise InputError("upload a clipart (SVG, PNG, WebP or JPEG) or pick a bundled example")
            rig_paths = [sess.import_upload(u, self.workdir.max_upload_bytes, kinds=RIG_EXTENSIONS, what="rig",
                                            into=folder) for u in rig_uploads]
            choice = choose_rig(rig_paths, path, bundled=not upload)
            if choice.rig_json is not None:
                lim.check_rig_file(choice.rig_json, self.limits)
            if "keypoints" in choice.files:
                lim.check_keypoint_count(count_circles(choice.files["keypoints"]), self.limits)
            view = self._view(path, choice.rig_json, choice.files)
        except (FlexiClipError, OSError) as exc:
            if not isinstance(exc, lim.ServerBusy):  # a refused file is not kept, here or in Gradio's cache
                self.workdir.discard(upload, *rig_uploads)
            shutil.rmtree(folder, ignore_errors=True)
            return ClipartShown(self.error(exc))
        sess.keep_load_folder(folder)
        sess.view, sess.rig_pick = view, None
        sess.rig_origin = choice.describe(view.rig)
        sess.editor = PoseEditor(rest=np.asarray(view.rig.keypoints, dtype=np.float64), size=EDIT_SIZE)
        self._save_rig(sess)
        return self._show(sess, f"{view.summary()} · {sess.rig_origin}")

    def rig_click(self, sess: Session, mode: str, index: object, t: float) -> ClipartShown:
        """Edit the rig by a click on its preview (move: pick, then place; add; remove)."""
        if sess.view is None:
            return ClipartShown("load a clipart first")
        try:
            xy = _canvas_xy(index)
            view: ClipartView = sess.view
            rig = view.rig
            if mode == "Add keypoint":
                lim.check_keypoint_count(rig.num_keypoints + 1, self.limits)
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
            new_view = self._view(view.path, new_rig)
        except (FlexiClipError, OSError) as exc:
            sess.rig_pick = None
            return ClipartShown(self.error(exc))
        sess.view = new_view
        sess.rig_origin = rig_line(new_view.rig)
        if mode == "Remove keypoint":
            sess.editor.drop_keypoint(hit)
        sess.editor.rest = np.asarray(new_view.rig.keypoints, dtype=np.float64)
        self._save_rig(sess)
        return self._show(sess, f"{status}; {new_view.summary()}", t)

    def relabel(self, sess: Session, text: str) -> ClipartShown:
        """Store edited ``chain -> label`` rows (:mod:`flexiclip.ui.labels_editor`) in the session's rig."""
        if sess.view is None:
            return ClipartShown("load a clipart first")
        view: ClipartView = sess.view
        try:
            body = parse_label_rows(text or "", view.rig.keypoints, view.rig.edges, view.body)
        except FlexiClipError as exc:
            return ClipartShown(self.error(exc))
        view.relabel(body)
        self._save_rig(sess)
        return self._show(sess, f"part labels set ({len(body.parts)} parts): {', '.join(part_names(body))}")

    # -- pose editor ------------------------------------------------------------------------------
    def pose_click(self, sess: Session, t: float, index: object) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        try:
            editor: PoseEditor = sess.editor
            if key_time(t) not in editor.keys and len(editor.keys) >= self.limits.max_key_poses:
                raise InputError(f"this server takes up to {self.limits.max_key_poses} key poses")
            status = editor.click(t, _canvas_xy(index))
        except FlexiClipError as exc:
            return ClipartShown(self.error(exc))
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    def pose_at(self, sess: Session, t: float) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        sess.editor.selected = None
        has = key_time(t) in sess.editor.keys
        status = f"t = {key_time(t):g}: " + ("key pose" if has else "no key pose yet (rest pose shown)")
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    def scrub(self, sess: Session, t: float, frames: object) -> tuple[str, str | None, str]:
        """The timeline scrub at clip time ``t`` of a ``frames``-frame run: status, the in-between
        pose's picture (onion skins of the neighbouring keys) and its keypoints as JSON."""
        if sess.view is None:
            return "load a clipart first", None, ""
        try:
            n = lim.whole_number("frames", frames, *LIMITS["frames"])
            s = scrub(sess.editor, sess.view.rig.edges, n, t)
        except FlexiClipError as exc:
            return self.error(exc), None, ""
        onions = tuple(p for p in (s.previous, s.following) if p is not None)
        png = sess.view.pose_preview(s.pose, inside(sess.folder, "preview_scrub.png"), onions=onions)
        return describe_scrub(s, n), str(self.workdir.publish(sess, "scrub", [png])[0]), s.to_json()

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
        written = len(json.loads(path.read_text(encoding="utf-8"))["keyframes"])  # = the table's rows
        return f"saved {written} key poses", str(self.workdir.publish(sess, "keys", [path])[0])

    def load_keys(self, sess: Session, upload: str | None, t: float) -> ClipartShown:
        if sess.view is None:
            return ClipartShown("load a clipart first")
        if not upload:
            return ClipartShown("choose a keyframes.json to load")
        path = None
        try:
            path = sess.import_upload(upload, self.workdir.max_upload_bytes, kinds=(".json",), what="keyframes",
                                      into=inside(sess.inputs, "keys"))
            lim.check_keyframes_file(path, self.limits)
            status = sess.editor.load(path)
        except (FlexiClipError, OSError) as exc:
            self.workdir.discard(path, upload)
            return ClipartShown(self.error(exc))
        return ClipartShown(status, None, self._pose_png(sess, t), sess.editor.rows())

    # -- runs -------------------------------------------------------------------------------------
    def animate(self, sess: Session, source: str, motion: str, cycles: object, amplitude: object, prompt: str,
                model: str, frames: object, size: object, steps: object, seed: object, report: Report,
                fps: object = DEFAULTS["fps"], part: str = "", out: RunOutputs | None = None) -> RunFiles:
        """Run an animation of the session's clipart; raises :class:`FlexiClipError` on bad input.

        Every input is checked before anything is written: a refused run leaves no file and
        uses no run number; a run that fails or is cancelled leaves no folder. ``out``: the
        output options (background, fit, sprite sheet, stickers, a motion file's range).
        """
        out = out or RunOutputs()
        if sess.view is None:
            raise InputError("load a clipart first")
        view: ClipartView = sess.view
        n, sz, st = check_limits(frames, size, steps, seed)
        sd = lim.whole_number("seed", seed, 0, lim.MAX_SEED)
        rate = lim.whole_number("fps", fps, *LIMITS["fps"])
        lim.check_work(n, sz, st, self.limits)
        chosen = choose_motion(sess, self.models, source, motion, cycles, amplitude, part, prompt, model, n,
                               out.motion_range)
        keyframes = chosen.keyframes
        if chosen.note:
            report(f"running: {chosen.note}", None)
        keys_path = None
        if keyframes is not None:
            keyframes = dict(keyframes)
            keyframes.setdefault("size", EDIT_SIZE)  # the rig's canvas: load_keyframes rescales to the run's
            keys_path = atomic_write_text(inside(sess.folder, "run_keyframes.json"), json.dumps(keyframes, indent=1))
        self.workdir.make_room(sess, need=RUN_BYTES_PER_PIXEL_FRAME * n * sz * sz)
        rig = self._save_rig(sess)
        folder = sess.new_run_folder()
        req = RunRequest(clipart=view.path, out=folder, frames=n, size=sz, steps=st, seed=sd, fps=rate, rig=rig,
                         keyframes=keys_path, prompt=(prompt or "") if chosen.model else "", model=chosen.model,
                         motion=chosen.motion, motion_range=chosen.motion_range, **out.request_options())

        def named(text: str, fraction: float | None) -> None:  # "running run_002: step 4 ..."
            state, _, rest = text.partition(": ")
            report(f"{state} {folder.name}: {rest}" if rest else text, fraction)

        sess.running = True
        try:
            files = self.publish_run(sess, self.runner.run(req, sess.cancel, named))
            files.note = chosen.note
            return files
        except BaseException:
            sess.remove_run(folder)
            raise
        finally:
            sess.running = False
            self.workdir.discard(keys_path)

    def publish_run(self, sess: Session, files: RunFiles) -> RunFiles:
        """The run's files as published copies (what the page and the API may fetch), replacing
        the session's previous run on screen; ``folder`` stays the run folder."""
        kinds = files.files()
        shown = dict(zip(kinds, self.workdir.publish(sess, "run", kinds)))
        return published_copy(files, shown)

    def animate_api(self, sess: Session, upload: str | None, motion: str, prompt: str, frames: object,
                    size: object, steps: object, seed: object, report: Report,
                    rig_files: list[str] | None = None, motion_file: str | None = None) -> RunFiles:
        """The ``animate`` API: a clipart file (with optional rig files) and a motion name, a
        ``motion_file`` (a keyframes JSON, or as ``--motion FILE``: BVH, a zip of OpenPose
        frames, COCO or MediaPipe JSON) or a prompt. The session's memory is freed after it."""
        sess.cancel.clear()  # a new run
        if not upload:
            raise InputError("give a clipart file")
        motion = (motion or "").strip()
        if motion and motion_file:
            raise InputError("give a built-in motion name or a motion file, not both")
        if not motion and not motion_file and not (prompt or "").strip():
            raise InputError("give a built-in motion name (see `flexiclip motions`), a motion file or a text prompt")
        check_limits(frames, size, steps, seed)  # before the clipart is loaded
        if not motion and not motion_file:
            self.models.resolve("")  # text prompts: the server's model, or a refusal at once
        try:
            shown = self.load_clipart(sess, upload, list(rig_files or []), None)
            if sess.view is None or shown.status.startswith("flexiclip: error:"):
                raise InputError(shown.status.removeprefix("flexiclip: error: "))
            source = SOURCES[0] if motion else SOURCES[1] if motion_file else SOURCES[2]
            if motion_file and not is_keyframes_file(Path(motion_file)):  # BVH, OpenPose zip, COCO, MediaPipe
                sess.motion, source = import_motion(sess, [motion_file], self.workdir.max_upload_bytes), SOURCES[3]
            elif motion_file:
                loaded = self.load_keys(sess, motion_file, 0.0)
                if loaded.status.startswith("flexiclip: error:"):
                    raise InputError(loaded.status.removeprefix("flexiclip: error: "))
            return self.animate(sess, source, motion, 1.0, 1.0, prompt or "", "", frames, size, steps, seed, report)
        finally:
            sess.view = sess.editor = sess.motion = None  # an API call has no next click: free its memory now


def session_of(workdir: Workdir, request: object) -> Session:
    """The session of a Gradio request (its ``session_hash``)."""
    return workdir.session(getattr(request, "session_hash", None))


