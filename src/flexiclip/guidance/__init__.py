"""flexiclip.guidance: priors that score a rendered video (diffusers video SDS, target, keyframes)."""

from flexiclip.guidance.base import Guidance, GuidanceOutput, NoiseDraw

__all__ = ["Guidance", "GuidanceOutput", "NoiseDraw"]
