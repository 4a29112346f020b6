"""``load``: a clipart file (SVG or raster) → :class:`Clipart` on a square canvas."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from flexiclip.clipart.clipart import Clipart
from flexiclip.clipart.raster import load_raster
from flexiclip.errors import InputError, RigError
from flexiclip.rig.rig import Rig
from flexiclip.svg.document import parse_svg_document
from flexiclip.svg.resvg_render import render_texture
from flexiclip.svg.security import DEFAULT_MAX_SVG_BYTES, read_svg_bytes
from flexiclip.svg.shape import SvgShape
from flexiclip.svg.source import SvgSource

logger = logging.getLogger(__name__)

#: Extensions ``load`` accepts, vector first.
SUPPORTED_EXTENSIONS: tuple[str, ...] = (".svg", ".png", ".webp", ".jpg", ".jpeg")
#: Largest texture side (``size * supersample``) accepted, in pixels.
MAX_TEXTURE_SIDE = 8192
#: Coverage below which a drawing counts as empty.
EMPTY_ALPHA = 1e-3


def _optional_path(p: Path | str | None) -> Path | None:
    return None if p is None else Path(p)


def _check_options(size: int, supersample: int) -> None:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 16 <= int(size) <= 4096:
        raise InputError(f"size must be an integer between 16 and 4096 pixels, got {size!r}")
    if (isinstance(supersample, bool) or not isinstance(supersample, (int, np.integer))
            or not 1 <= int(supersample) <= 16):
        raise InputError(f"supersample must be an integer between 1 and 16, got {supersample!r}")
    if int(size) * int(supersample) > MAX_TEXTURE_SIDE:
        raise InputError(
            f"size x supersample = {int(size) * int(supersample)} px is over the {MAX_TEXTURE_SIDE} px texture limit; "
            "lower --size or supersample"
        )


def layer_textures(shapes: list[SvgShape], rig: Rig, size: int, supersample: int,
                   source: SvgSource | None = None) -> np.ndarray:
    """One texture per rig layer (shapes no layer names go to the first layer).

    With ``source`` each layer is the source document rendered with the other
    layers' shapes made transparent (``<defs>``, filters, masks, group
    opacity kept); without it, the layer's flattened shapes.

    Returns
    -------
    np.ndarray
        ``(L, N, N, 4)`` float32 premultiplied RGBA, ``N = size * supersample``,
        ``L = max(1, len(rig.layers))``; layer ``l`` draws its shapes in
        document order.
    """
    if not rig.layers:
        if source is not None:
            return source.render(size, supersample)[None]
        return render_texture(shapes, size, supersample)[None]
    subsets = [sorted({int(i) for i in layer.shape_ids}) for layer in rig.layers]
    named = {i for s in subsets for i in s}
    bad = sorted(i for i in named if not 0 <= i < len(shapes))
    if bad:
        raise RigError(f"layer shape index {bad[0]} is out of range for {len(shapes)} shapes; check the layer file")
    orphans = [i for i in range(len(shapes)) if i not in named]
    if orphans:
        logger.info("%d shapes are in no layer; drawing them in layer %r", len(orphans), rig.layers[0].name)
        subsets[0] = sorted(set(subsets[0]) | set(orphans))
    if source is not None:
        every = set(range(len(shapes)))
        return np.stack([source.render(size, supersample, hidden=every - set(s)) for s in subsets])
    return np.stack([render_texture(shapes, size, supersample, subset=s) for s in subsets])


def load(
    path: Path | str,
    size: int = 256,
    supersample: int = 4,
    *,
    keypoints: Path | str | None = None,
    skeleton: Path | str | None = None,
    layers: Path | str | None = None,
    rig: Path | str | Rig | None = None,
    max_svg_bytes: int = DEFAULT_MAX_SVG_BYTES,
    max_path_commands: int = 200_000,
    auto_rig_only: bool = False,
) -> Clipart:
    """Load a clipart and its rig onto a ``size × size`` canvas.

    Parameters
    ----------
    path : Path or str
        ``.svg``, ``.png``, ``.webp``, ``.jpg`` or ``.jpeg`` file.
    size : int
        Canvas side in pixels (the drawing is fitted, aspect kept, centred).
    supersample : int
        Textures are ``size * supersample`` pixels square.
    keypoints, skeleton, layers : Path or str, optional
        Explicit AniClipart rig files (else discovered beside ``path``).
    rig : Path, str or Rig, optional
        A ``flexiclip-rig`` JSON file or a ready :class:`Rig` in canvas pixels.
    max_svg_bytes : int
        Refuse SVG files larger than this.
    max_path_commands : int
        Refuse SVG files with more path commands than this.
    auto_rig_only : bool
        Ignore rig files beside ``path`` and build the rig from the silhouette
        (explicit rig arguments are refused with it).

    Returns
    -------
    Clipart
        ``textures`` ``(L, N, N, 4)`` (one per rig layer), ``shapes`` in
        document order (empty for raster), a validated rig (automatic when
        none was given or found).

    Raises
    ------
    InputError
        Missing or unsupported file, unsafe/malformed SVG, undecodable image,
        limits exceeded, or an empty / fully transparent drawing.
    RigError
        Inconsistent rig files.
    """
    path = Path(path)
    _check_options(size, supersample)
    size, supersample = int(size), int(supersample)
    if not path.exists():
        raise InputError(f"file not found: {path}")
    if not path.is_file():
        raise InputError(f"{path} is not a file; give a clipart file ({', '.join(SUPPORTED_EXTENSIONS)})")
    ext = path.suffix.lower()
    if ext not in SUPPORTED_EXTENSIONS:
        raise InputError(
            f"{path.name}: unsupported file type {ext or '(none)'!r}; supported: {', '.join(SUPPORTED_EXTENSIONS)}"
        )

    shapes: list[SvgShape] = []
    source: SvgSource | None = None
    if ext == ".svg":
        data = read_svg_bytes(path, max_svg_bytes)
        document = parse_svg_document(data, size, name=path.name, max_commands=max_path_commands)
        shapes, source = document.shapes, document.source
        whole = source.render(size, supersample)
    else:
        whole = load_raster(path, size, supersample)
    alpha = whole[..., 3]
    if float(alpha.max(initial=0.0)) < EMPTY_ALPHA:
        raise InputError(f"{path.name} is empty or fully transparent; nothing to animate")

    from flexiclip.rig.resolve import (
        resolve_rig,  # on first load, not on `import flexiclip` (scipy)
    )

    rig_arg = rig if isinstance(rig, Rig) else _optional_path(rig)
    if auto_rig_only and any(x is not None for x in (keypoints, skeleton, layers, rig)):
        raise InputError("--auto-rig builds the rig itself; drop --keypoints/--skeleton/--layers/--rig")
    found = None if auto_rig_only else resolve_rig(
        path,
        size=size,
        num_shapes=len(shapes),
        keypoints=_optional_path(keypoints),
        skeleton=_optional_path(skeleton),
        layers=_optional_path(layers),
        rig_json=rig_arg,
    )
    if ext != ".svg" and found is not None and len(found.layers) > 1:
        raise RigError(f"{path.name}: layers need a vector (SVG) clipart; a raster image has a single layer")
    if found is not None and len(found.layers) > 1:
        textures = layer_textures(shapes, found, size, supersample, source=source)
    else:
        textures = whole[None]

    if found is None:
        from flexiclip.rig.auto_rig import auto_rig

        found = auto_rig(alpha.astype(np.float32), size)
        found.origin = f"automatic ({found.num_keypoints} keypoints from the silhouette)"
        logger.info("rig: none given or found beside %s; built an automatic rig with %d keypoints",
                    path.name, found.num_keypoints)

    kind = "svg" if ext == ".svg" else "raster"
    return Clipart(name=path.stem, size=size, supersample=supersample, textures=textures.astype(np.float32),
                   shapes=shapes, rig=found, kind=kind, source=source)
