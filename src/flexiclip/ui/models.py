"""Which text-to-video model a web run may use: never a download, never any folder.

The server runs with ``HF_HUB_OFFLINE=1`` (see :mod:`flexiclip.ui.server`). The
operator's model (``--model``: a folder, ``tiny-random``, or a hub id already in the
local cache) is checked once at start. The page's model box takes only the name of a
model folder inside the operator's ``--models-dir``; a name that is missing, outside
that folder or not a model folder gets one and the same message, so the box tells
nothing about the server's file system.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from flexiclip.errors import ModelNotFoundError
from flexiclip.guidance.sds.components import COMPONENTS
from flexiclip.guidance.sds.loading import TINY_RANDOM

#: What a model name typed in the page may look like (a folder name, or a relative path of them).
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}(/[A-Za-z0-9][A-Za-z0-9._-]{0,99}){0,3}")


def is_model_folder(folder: Path) -> bool:
    """Whether ``folder`` holds a diffusers text-to-video stack (``unet/``, ``vae/`` ...)."""
    return folder.is_dir() and all((folder / part).is_dir() for part in COMPONENTS)


def in_local_cache(hub_id: str) -> bool:
    """Whether hub id ``hub_id`` is in the local hub cache (looked up with no network access)."""
    try:
        from huggingface_hub import snapshot_download

        snapshot_download(hub_id, local_files_only=True)
    except Exception:  # noqa: BLE001 - any failure means: not in the local cache
        return False
    return True


@dataclass
class ModelPolicy:
    """The operator's model and models folder.

    Attributes
    ----------
    default : str
        ``--model`` ("" = none configured).
    models_dir : Path or None
        ``--models-dir``: the only place the page's model box may name.
    default_ok : bool
        Whether ``default`` can be loaded offline here (checked once, by :meth:`check_default`).
    offline_prompts : bool
        The operator gave no ``--model`` (``default`` is ``animate``'s): when it is not here, a
        prompt picks a library motion offline (:meth:`picks_offline`), as ``flexiclip animate``
        does without ``--model`` or a GPU.
    """

    default: str = ""
    models_dir: Path | None = None
    default_ok: bool = field(default=False)
    offline_prompts: bool = False

    def __post_init__(self) -> None:
        if self.models_dir is not None:
            self.models_dir = Path(self.models_dir).resolve()

    def check_default(self) -> ModelPolicy:
        """Fill :attr:`default_ok` (a local lookup; no network)."""
        d = self.default
        self.default_ok = bool(d) and (d == TINY_RANDOM or is_model_folder(Path(d))
                                       or (not Path(d).is_absolute() and not Path(d).exists() and in_local_cache(d)))
        return self

    @property
    def default_label(self) -> str:
        """The default's name as the page shows it (a folder's own name, not its path)."""
        if not self.default:
            return "none"
        return Path(self.default).name if Path(self.default).is_dir() else self.default

    def refused(self, typed: str) -> ModelNotFoundError:
        where = "this server's models folder" if self.models_dir else "this server (it has no --models-dir)"
        return ModelNotFoundError(f"text-to-video model {typed[:60]!r} not available: no usable model folder of "
                                  f"that name in {where}; leave the box empty for the server's model")

    def resolve(self, typed: str) -> str:
        """The model a prompt run loads: ``typed`` "" is the operator's; else a folder in ``models_dir``.

        Raises
        ------
        ModelNotFoundError
            The same message for every name that is not a model folder inside ``models_dir``,
            or, for "", when the operator's model cannot be loaded offline.
        """
        typed = (typed or "").strip()
        if not typed or typed == self.default or typed == self.default_label:
            if not self.default_ok:
                raise ModelNotFoundError(
                    "text-to-video model not available: text prompts are off on this server (no model installed; "
                    "the operator starts it with --model FOLDER or --models-dir DIR); use a built-in motion or key "
                    "poses")
            return self.default
        if self.models_dir is None or not NAME.fullmatch(typed) or ".." in typed.split("/"):
            raise self.refused(typed)
        folder = (self.models_dir / typed).resolve()
        if self.models_dir not in folder.parents or not is_model_folder(folder):
            raise self.refused(typed)
        return str(folder)

    def picks_offline(self, typed: str) -> bool:
        """Whether a prompt with model box ``typed`` picks a library motion instead of a model
        (no model typed, none configured or the default one missing)."""
        return not (typed or "").strip() and not self.default_ok and (self.offline_prompts or not self.default)

    def note(self, typed: str) -> str:
        """One line for the page on ``typed`` (the same wording for every refused name)."""
        if self.picks_offline(typed):
            return ("No text-to-video model on this server: a prompt picks a built-in motion or mocap clip from its "
                    "words (offline, as the command line does), and the page says which.")
        try:
            model = self.resolve(typed)
        except ModelNotFoundError as exc:
            return str(exc)
        if model == TINY_RANDOM:
            return "Model 'tiny-random' is a tiny random network for tests: its motion is meaningless."
        return f"Model {Path(model).name if Path(model).is_dir() else model}: ready (loaded from this server only)."
