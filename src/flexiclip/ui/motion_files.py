"""Motion files on the page: a BVH, an OpenPose JSON folder (as a ``.zip`` or several
``.json`` files), or a COCO / MediaPipe JSON, read as ``flexiclip animate --motion FILE``.

An upload is copied into the session's ``inputs/motion`` folder (a zip is unpacked there,
its ``.json`` members only, flattened to safe names and bounded in count and size), then
read once with :func:`flexiclip.mocap.load.load_clip` so a malformed or hostile file is
refused at once with the reader's one-line reason; a refused upload is deleted.
"""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path, PurePosixPath

from flexiclip.errors import InputError
from flexiclip.io_utils import inside
from flexiclip.mocap.clip import PoseClip
from flexiclip.mocap.load import load_clip
from flexiclip.ui.workdir import Session, discard, safe_file_name

__all__ = ["MOTION_UPLOAD_KINDS", "MotionUpload", "describe_clip", "import_motion", "is_keyframes_file"]

#: What the motion upload takes.
MOTION_UPLOAD_KINDS = (".bvh", ".json", ".zip")
#: The most frames (files) of an OpenPose folder taken in one upload.
MAX_OPENPOSE_FILES = 2000


class MotionUpload:
    """A motion file or OpenPose folder in the session, and its clip as read."""

    def __init__(self, path: Path, clip: PoseClip, name: str) -> None:
        self.path, self.clip, self.name = path, clip, name

    def describe(self) -> str:
        """``motion file walk.bvh: bvh, 60 frames at 30 fps (2.00 s), 17 joints``."""
        return f"motion file {self.name}: {describe_clip(self.clip)}"


def describe_clip(clip: PoseClip) -> str:
    """Source, frames, fps, duration and joint count of ``clip``."""
    return (f"{clip.source}, {clip.frames} frames at {clip.fps:g} fps ({clip.frames / clip.fps:.2f} s), "
            f"{len(clip.joints)} joints")


def is_keyframes_file(path: Path) -> bool:
    """Whether ``path`` is a keyframes JSON (an object with ``"keyframes"``), not a motion file."""
    if path.suffix.lower() != ".json":
        return False
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):  # RecursionError: a deeply nested document
        return False
    return isinstance(doc, dict) and "keyframes" in doc


def _is_openpose_frame(path: Path) -> bool:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):  # RecursionError: a deeply nested document
        return False
    return isinstance(doc, dict) and "people" in doc


def _unzip_json(archive: Path, dest: Path, max_bytes: int) -> None:
    """The ``.json`` members of ``archive`` into ``dest`` (flat, safe names), at most
    :data:`MAX_OPENPOSE_FILES` of them and ``max_bytes`` unpacked in all."""
    try:
        with zipfile.ZipFile(archive) as zf:
            members = [m for m in zf.infolist() if not m.is_dir() and m.filename.lower().endswith(".json")
                       and not PurePosixPath(m.filename).name.startswith(".")]
            if not members:
                raise InputError(f"{archive.name}: no .json files in the zip (an OpenPose --write_json folder)")
            if len(members) > MAX_OPENPOSE_FILES:
                raise InputError(f"{archive.name}: {len(members)} JSON files; at most {MAX_OPENPOSE_FILES} are read")
            total = sum(m.file_size for m in members)
            if total > max_bytes:
                raise InputError(f"{archive.name} unpacks to {total / 1e6:.1f} MB; at most {max_bytes / 1e6:g} MB")
            dest.mkdir(parents=True, exist_ok=True)
            for m in members:
                target = inside(dest, safe_file_name(PurePosixPath(m.filename).name))
                if target.exists():
                    raise InputError(f"{archive.name}: two frames named {target.name}")
                with zf.open(m) as src, target.open("wb") as out:  # zipfile stops at the declared size
                    shutil.copyfileobj(src, out, 1 << 16)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, EOFError) as exc:
        raise InputError(f"{archive.name}: not a readable zip ({exc})") from None


def import_motion(sess: Session, uploads: list[str], max_bytes: int) -> MotionUpload:
    """Copy ``uploads`` into a fresh ``inputs/motion`` and read them as one motion.

    One ``.bvh``; one ``.zip`` of OpenPose frames; several ``.json`` (OpenPose frames); or
    one ``.json`` (COCO or MediaPipe; a single OpenPose frame is a one-frame folder).

    Raises
    ------
    InputError
        Wrong kinds or count, too large, or a file the motion readers refuse (their reason);
        nothing of the refused upload is kept.
    """
    if not uploads:
        raise InputError("choose a motion file: .bvh, OpenPose .json files (or a .zip of them), COCO or "
                         "MediaPipe .json")
    folder = inside(sess.inputs, "motion")
    shutil.rmtree(folder, ignore_errors=True)  # one motion upload at a time
    folder.mkdir(parents=True)
    try:
        paths = [sess.import_upload(u, max_bytes, kinds=MOTION_UPLOAD_KINDS, what="motion", into=folder)
                 for u in uploads]
        kinds = {p.suffix.lower() for p in paths}
        frames = inside(folder, "openpose")
        if len(paths) > 1:
            if kinds != {".json"}:
                raise InputError("several motion files are read as one OpenPose folder: give only .json files "
                                 "(or one .bvh, or one .zip)")
            if len(paths) > MAX_OPENPOSE_FILES:
                raise InputError(f"{len(paths)} JSON files; at most {MAX_OPENPOSE_FILES} are read")
            frames.mkdir()
            for p in paths:
                p.replace(inside(frames, p.name))
            path, name = frames, f"{len(paths)} OpenPose frames"
        elif kinds == {".zip"}:
            _unzip_json(paths[0], frames, max_bytes)
            paths[0].unlink()
            path, name = frames, paths[0].name
        elif kinds == {".json"} and _is_openpose_frame(paths[0]):
            frames.mkdir()
            paths[0].replace(inside(frames, paths[0].name))
            path, name = frames, paths[0].name
        else:
            path, name = paths[0], paths[0].name
        try:
            clip = load_clip(path)
        except InputError as exc:  # the reader's reason, naming the upload, not the session's folder
            raise InputError(str(exc).replace(f"{folder}/", "")) from None
        except (ValueError, TypeError, KeyError, IndexError, RecursionError) as exc:  # a reader's unforeseen case
            raise InputError(f"{name}: not a motion file FlexiClip reads ({type(exc).__name__})") from None
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        for upload in uploads:  # a refused motion is not kept (Gradio's copy included)
            discard(upload, sess.folder.parent.parent)
        raise
    return MotionUpload(path, clip, name)
