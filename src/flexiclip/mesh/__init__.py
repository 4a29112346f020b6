"""flexiclip.mesh: the rest mesh, its operators and its binding to the SVG points."""

from flexiclip.mesh.mesh import Mesh

__all__ = ["Mesh"]
