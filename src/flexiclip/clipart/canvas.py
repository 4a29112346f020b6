"""Re-export of :mod:`flexiclip.svg.canvas` (moved below ``rig`` so that ``rig`` never imports ``clipart``)."""

from flexiclip.svg.canvas import apply_affine, viewbox_to_canvas

__all__ = ["apply_affine", "viewbox_to_canvas"]
