"""flexiclip.svg: SVG documents in and out, on the bottom floor beside :mod:`flexiclip.errors`.

Reading: :mod:`~flexiclip.svg.security` (safe, bounded XML), :mod:`~flexiclip.svg.style`
(lengths, colours, the CSS cascade), :mod:`~flexiclip.svg.geometry` (path data and basic
shapes → ``M L Q C Z`` commands, transforms), :mod:`~flexiclip.svg.walk` (the document-order
tree walk), :mod:`~flexiclip.svg.document` (SVG bytes → :class:`~flexiclip.svg.shape.SvgShape`
list + :class:`~flexiclip.svg.source.SvgSource`), :mod:`~flexiclip.svg.paint` (gradients on
the canvas), :mod:`~flexiclip.svg.canvas` (the view-box → canvas map).
Writing and drawing: :mod:`~flexiclip.svg.write` (shapes → SVG markup) and
:mod:`~flexiclip.svg.resvg_render` (SVG → premultiplied RGBA with resvg).

Both the rig readers (AniClipart keypoint SVGs) and the clipart loader use it, so it
imports nothing of FlexiClip but ``errors``.
"""
