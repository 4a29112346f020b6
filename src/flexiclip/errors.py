"""Exceptions that reach the user as a one-line message.

Every error a user can cause (bad file, bad rig, bad option) is raised as a
:class:`FlexiClipError` subclass with a message that fits on one line and says
what to do. The command line prints ``flexiclip: error: <message>`` and exits
with status 2; it never shows a traceback for these.
"""

from __future__ import annotations


class FlexiClipError(Exception):
    """Base class for user-facing errors (exit code 2 on the command line)."""

    exit_code: int = 2


class InputError(FlexiClipError):
    """A clipart, rig, keyframe or target file is missing, malformed or unsafe."""


class RigError(InputError):
    """Keypoints, skeleton edges or layers are inconsistent with the clipart."""


class MeshError(FlexiClipError):
    """The silhouette cannot be meshed (empty drawing, degenerate geometry)."""


class ModelNotFoundError(FlexiClipError):
    """Pretrained weights are missing; the message says how to get them."""


class OptimisationError(FlexiClipError):
    """Optimisation diverged (NaN/inf); the last good checkpoint is kept."""


class MissingExtraError(FlexiClipError):
    """An optional feature's packages (a pip extra of ``flexiclip``) are not installed."""


def require_extra(modules: tuple[str, ...], extra: str, feature: str) -> None:
    """Raise :class:`MissingExtraError` (one line) unless every module in ``modules`` is importable.

    Parameters
    ----------
    modules : tuple of str
        Top-level module names, e.g. ``("diffusers", "transformers")``.
    extra : str
        The extra of ``flexiclip`` that installs them (``pip install 'flexiclip[EXTRA]'``).
    feature : str
        What needs them, for the message (``"the diffusion prior (--guidance sds)"``).
    """
    from importlib.util import find_spec

    missing = [m for m in modules if find_spec(m) is None]
    if missing:
        raise MissingExtraError(
            f"{feature} needs {', '.join(missing)}, which the runtime install leaves out; "
            f"install it with: pip install -e '.[{extra}]' (or pip install 'flexiclip[{extra}]')"
        )
