"""Re-export of :mod:`flexiclip.svg.svg_security` (moved below ``rig`` so that ``rig`` never imports ``clipart``)."""

from flexiclip.svg.svg_security import DEFAULT_MAX_SVG_BYTES, parse_svg_safely, read_svg_bytes

__all__ = ["DEFAULT_MAX_SVG_BYTES", "parse_svg_safely", "read_svg_bytes"]
