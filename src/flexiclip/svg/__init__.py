"""flexiclip.svg: safe, bounded SVG/XML reading and the view-box → canvas map.

The bottom floor beside :mod:`flexiclip.errors`: both the rig readers (AniClipart
keypoint SVGs) and the clipart loader use it, so it imports nothing of FlexiClip
but ``errors``.
"""
