"""flexiclip.rig: keypoints, skeleton and layers (AniClipart files, rig.json, automatic rig)."""

from flexiclip.rig.rig import Layer, Rig

__all__ = ["Layer", "Rig"]
