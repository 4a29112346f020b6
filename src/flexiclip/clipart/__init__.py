"""flexiclip.clipart: a clipart file (SVG or raster) → :class:`~flexiclip.clipart.clipart.Clipart`.

SVG reading itself (parsing, the shape walk, paint, writing, resvg) lives in
:mod:`flexiclip.svg`, below this package.
"""
