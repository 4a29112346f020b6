"""The offline prompt: pick the library motion whose words best match a text prompt.

Each motion has trigger words (:data:`WORDS`, with synonyms: "hello" and
"goodbye" mean ``wave``, "boxing" means ``punch``). Prompt words are lower-cased
and stemmed crudely (``waving`` → ``wav``, ``jumps`` → ``jump``) and so are the
triggers; a motion scores one per matching word, two per matching phrase
(``jumping jack``). The highest score wins, ties going to the motion listed
first; with no match at all :data:`FALLBACK` (a gentle sway) is used. Only motions the
rig can play compete (:func:`fitting_library`).
"""

from __future__ import annotations

import re

from flexiclip.mocap.library import CLIPS
from flexiclip.motion.presets.parts import fitting_motions
from flexiclip.rig.body import Body

__all__ = ["FALLBACK", "WORDS", "fitting_library", "match_prompt", "stem"]

FALLBACK = "sway"
#: Motion → trigger words and phrases (in order of precedence on ties).
WORDS: dict[str, tuple[str, ...]] = {
    "jumping_jack": ("jumping jack", "jumping jacks", "star jump", "star jumps", "exercise", "workout", "calisthenics",
                     "aerobics", "gym", "fitness", "stretch"),
    "punch": ("punch", "boxing", "boxer", "box", "jab", "fight", "fighter", "hit", "strike", "karate", "kungfu",
              "kung fu", "martial", "spar", "uppercut", "hook"),
    "wave": ("wave", "waving", "hello", "hi", "goodbye", "bye", "greet", "greeting", "farewell", "welcome",
             "hand", "hands", "swim", "swimming"),
    "flap": ("flap", "flapping", "wing", "wings", "fly", "flying", "flutter", "soar", "bird", "bat", "butterfly"),
    "jump": ("jump", "jumping", "leap", "leaping", "hop", "hopping", "bounce", "bouncing", "spring", "squat",
             "squatting"),
    "walk": ("walk", "walking", "step", "stepping", "march", "marching", "stroll", "run", "running", "jog", "stride"),
    "nod": ("nod", "nodding", "yes", "agree", "agreeing", "bow", "bowing", "head"),
    "sway": ("sway", "swaying", "dance", "dancing", "dancer", "rock", "rocking", "music", "rhythm", "sing",
             "singing", "rap", "rapper", "groove", "bend", "bending", "swing"),
    "wave_hello": (),
}


def stem(word: str) -> str:
    """A crude stem: lower case, common English endings off (``waving`` → ``wav``, ``leaps`` → ``leap``)."""
    w = word.lower()
    for suffix in ("ing", "ers", "er", "es", "ed", "s", "e"):
        if w.endswith(suffix) and len(w) - len(suffix) >= 3:
            w = w[: -len(suffix)]
            break
    if len(w) > 3 and w[-1] == w[-2]:  # flapp → flap
        w = w[:-1]
    return w


def _words(text: str) -> list[str]:
    return [stem(w) for w in re.findall(r"[a-z]+", text.lower())]


def match_prompt(prompt: str, motions: tuple[str, ...] | None = None) -> tuple[str, list[str]]:
    """The best motion for ``prompt`` and the prompt words that chose it.

    Parameters
    ----------
    prompt : str
    motions : tuple of str, optional
        Only these may be chosen (e.g. those that fit the rig), in :data:`WORDS` order.

    Returns
    -------
    (str, list of str)
        The motion (:data:`FALLBACK` when nothing matches) and the matched words.
    """
    words = _words(prompt)
    text = " " + " ".join(words) + " "
    best, best_score, best_hits = FALLBACK, 0, []
    for motion, triggers in WORDS.items():
        if motions is not None and motion not in motions:
            continue
        hits: list[str] = []
        seen: set[str] = set()
        score = 0
        for trigger in triggers:
            t = _words(trigger)
            key = " ".join(t)
            if key in seen:
                continue
            if len(t) > 1 and f" {key} " in text:
                score, hits = score + 2, hits + [trigger]
            elif len(t) == 1 and t[0] in words:
                score, hits = score + words.count(t[0]), hits + [trigger]
            seen.add(key)
        if score > best_score:
            best, best_score, best_hits = motion, score, hits
    return best, best_hits


def fitting_library(body: Body) -> tuple[str, ...]:
    """The library motions a body can play: the built-ins that fit it
    (:func:`~flexiclip.motion.presets.parts.fitting_motions`) and, when it has arms or
    legs, the bundled clips."""
    fits = list(fitting_motions(body))
    if body.find("arm") or body.find("leg"):
        fits += list(CLIPS)
    return tuple(fits)
