"""The body of a rig: its stored labels, else the AniClipart human template, else inference.

:func:`body_of` is the one entry point the motions, the previews and
``flexiclip prepare`` use; :func:`label_rig` stores a body's labels in a rig
(so ``rig.json`` keeps them and users can fix them there).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from flexiclip.rig.body import Body, BodyPart, orientation_of
from flexiclip.rig.body_infer import infer_body
from flexiclip.rig.body_view import body_kind, body_up, body_view
from flexiclip.rig.human_template import match_human_template
from flexiclip.rig.rig import Rig

__all__ = ["body_from_labels", "body_of", "label_rig"]


def body_from_labels(
    keypoints: np.ndarray, parts: list[BodyPart], names: list[str | None] | None = None,
    uncertain: str | None = None,
) -> Body:
    """A :class:`Body` from given labels; up, view, facing and kind follow from them.

    Parameters
    ----------
    keypoints : np.ndarray
        ``(M, 2)`` canvas pixels.
    parts : list[BodyPart]
        The labels (e.g. read from ``rig.json``).
    names : list[str | None], optional
        ``M`` keypoint names.
    uncertain : str, optional
        Why the labels are guesses; ``None`` for sure labels.

    Returns
    -------
    Body
        ``source="rig"``.
    """
    kp = np.asarray(keypoints, dtype=np.float64)
    up = body_up(parts, kp)
    view, facing = body_view(parts, kp, up)
    return Body(
        parts=tuple(parts), names=tuple(names) if names is not None else tuple([None] * kp.shape[0]),
        view=view, orientation=orientation_of(up), up=(float(up[0]), float(up[1])), facing=facing,
        kind=body_kind(parts), confident=uncertain is None, reason=uncertain or "", source="rig",
    )


def body_of(rig: Rig, mask: np.ndarray | None = None, size: int | None = None) -> Body:
    """The labelled body of ``rig``.

    In order: the labels stored in the rig (``rig.parts``, e.g. from
    ``rig.json``); the AniClipart human layout matched by structure
    (:func:`~flexiclip.rig.human_template.match_human_template`); inference
    from the skeleton and, when given, the silhouette
    (:func:`~flexiclip.rig.body_infer.infer_body`).

    Parameters
    ----------
    rig : Rig
        Keypoints ``(M, 2)`` in canvas pixels, edges ``(E, 2)``.
    mask : np.ndarray, optional
        ``(H, W)`` bool silhouette covering the same square canvas (e.g.
        ``clipart.alpha > 0.5``); gives the inference chain widths and areas.
    size : int, optional
        Canvas side the keypoints refer to; the mask is ``W / size`` pixels per
        canvas pixel (default: the mask is at canvas resolution).

    Returns
    -------
    Body
    """
    kp = np.asarray(rig.keypoints, dtype=np.float64)
    if rig.parts is not None:
        return body_from_labels(kp, list(rig.parts), rig.names, rig.labels_uncertain)
    found = match_human_template(kp, rig.edges)
    if found is not None:
        return found
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        scale = mask.shape[1] / float(size) if size else 1.0
    else:
        scale = 1.0
    return infer_body(kp, rig.edges, mask, scale)


def label_rig(rig: Rig, body: Body) -> Rig:
    """A copy of ``rig`` holding ``body``'s names and parts (and its doubt, if any).

    Parameters
    ----------
    rig : Rig
    body : Body
        Labels for ``rig``'s keypoints.

    Returns
    -------
    Rig
        Same keypoints, edges, layers and source; ``names``, ``parts`` and
        ``labels_uncertain`` set.
    """
    return replace(rig, names=list(body.names), parts=list(body.parts),
                   labels_uncertain=None if body.confident else body.reason)
