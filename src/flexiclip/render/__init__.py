"""flexiclip.render: differentiable rendering of the textured, deformed mesh."""

from flexiclip.render.mesh_renderer import MeshRenderer, RenderConfig, RenderOutput

__all__ = ["MeshRenderer", "RenderConfig", "RenderOutput"]
