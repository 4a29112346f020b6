"""flexiclip.render: differentiable rendering of the textured, deformed mesh."""

from flexiclip.render.mesh_renderer import MeshRenderer, RenderOutput
from flexiclip.render.render_config import RenderConfig

__all__ = ["MeshRenderer", "RenderConfig", "RenderOutput"]
