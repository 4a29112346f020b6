"""What a page run moves by: built-in motion, bundled clip, key poses, motion file or prompt.

:func:`choose_motion` turns the Motion column's values into a :class:`RunMotion`: key poses
to write (a built-in motion on the session's rig, or the editor's), a ``--motion`` for the
run (a bundled clip's name, or the session's uploaded motion file), or a text prompt with
its model. A prompt on a server with no text-to-video model picks a library motion offline,
as ``flexiclip animate --prompt`` does without ``--model`` or a GPU
(:func:`flexiclip.mocap.prompt_match.match_prompt`), and :attr:`RunMotion.note` says which.
"""

from __future__ import annotations

from dataclasses import dataclass

from flexiclip.errors import InputError
from flexiclip.mocap.key_poses import parse_range
from flexiclip.mocap.library import CLIPS
from flexiclip.mocap.prompt_match import fitting_library, match_prompt
from flexiclip.ui import limits as lim
from flexiclip.ui.models import ModelPolicy
from flexiclip.ui.motion_sources import builtin_keyframes, builtin_motions
from flexiclip.ui.previews import EDIT_SIZE, ClipartView
from flexiclip.ui.workdir import Session

__all__ = ["SOURCES", "RunMotion", "choose_motion", "library_choices", "offline_choice"]

#: The Motion column's sources (the radio's choices, in order).
SOURCES = ("Built-in motion", "Key poses", "Text prompt", "Motion file")


@dataclass
class RunMotion:
    """One run's motion.

    Attributes
    ----------
    keyframes : dict or None
        Key poses to write as the run's keyframes file (rig canvas px of :data:`EDIT_SIZE`).
    motion, motion_range : str or None
        ``--motion`` (bundled clip name or motion file path) and ``--motion-range``.
    model : str
        The text-to-video model of a prompt run ("" otherwise).
    note : str
        What the page says about the choice (the offline prompt's pick), or "".
    """

    keyframes: dict | None = None
    motion: str | None = None
    motion_range: str | None = None
    model: str = ""
    note: str = ""


def library_choices() -> dict[str, str]:
    """Built-in motions, then the bundled mocap clips → one-line description (the page's list)."""
    return {**builtin_motions(), **{name: desc for name, (_, desc) in CLIPS.items()}}


def offline_choice(view: ClipartView, prompt: str) -> tuple[str, str]:
    """The library motion ``prompt`` picks for ``view``'s rig, and the page's line saying so."""
    name, words = match_prompt(prompt, fitting_library(view.body))
    why = f"matched {', '.join(repr(w) for w in words)}" if words else "no motion word matched"
    return name, (f"no text-to-video model on this server: the prompt picks the motion {name!r} ({why}); "
                  "choose another under Built-in motion")


def _library(name: str, view: ClipartView, frames: int, cycles: object, amplitude: object, part: str) -> RunMotion:
    if name in CLIPS and name not in builtin_motions():
        if part:
            raise InputError("Body part chooses what a built-in motion moves; a mocap clip moves every mapped part")
        return RunMotion(motion=name)
    c = lim.number("cycles", cycles, 0.1, 16)
    a = lim.number("amplitude", amplitude, 0.0, 4)
    return RunMotion(keyframes=builtin_keyframes(name, view.rig, frames, cycles=c, amplitude=a, size=EDIT_SIZE,
                                                 part=part or None))


def choose_motion(sess: Session, models: ModelPolicy, source: str, motion: str, cycles: object, amplitude: object,
                  part: str, prompt: str, model: str, frames: int, motion_range: str = "") -> RunMotion:
    """The motion of a run of ``sess``'s clipart (loaded: ``sess.view``) from the page's values.

    Raises
    ------
    InputError
        Nothing chosen for the source, or a value out of range.
    ModelNotFoundError
        A model name typed that this server does not have.
    """
    view: ClipartView = sess.view
    part = (part or "").strip()
    if source == SOURCES[0]:
        if not motion:
            raise InputError("pick a built-in motion")
        return _library(motion, view, frames, cycles, amplitude, part)
    if source == SOURCES[1]:
        if not sess.editor.keys:
            raise InputError("no key poses yet: pick a time, click a keypoint, then click where it goes")
        return RunMotion(keyframes=sess.editor.to_keyframes())
    if source == SOURCES[3]:
        if sess.motion is None:
            raise InputError("upload a motion file first (.bvh, OpenPose .json files or a .zip of them, COCO or "
                             "MediaPipe .json)")
        span = (motion_range or "").strip() or None
        parse_range(span)
        return RunMotion(motion=str(sess.motion.path), motion_range=span,
                         note=f"motion file {sess.motion.name}" + (f" ({span} s)" if span else ""))
    if not (prompt or "").strip():
        raise InputError("type a text prompt")
    if models.picks_offline(model):  # as the command line without --model or a GPU
        name, note = offline_choice(view, prompt)
        chosen = _library(name, view, frames, 1.0, 1.0, "")
        chosen.note = note
        return chosen
    return RunMotion(model=models.resolve(model))
