"""flexiclip.export: the files of a run.

:mod:`.raster` (PNG frames, GIF, MP4, vector rasterisation), :mod:`.previews` (contact
sheet, trajectory plot, ``mesh.png``), :mod:`.svg` (vector frames, animated SVG),
:mod:`.lottie` (``animation.json``), and what the vector exporters share:
:mod:`.shape_points` (shape points carried by the mesh) and :mod:`.shape_affine_fit`
(the affine map that carries a part's paint).
"""
