"""flexiclip.motion: Bézier keypoint trajectories, temporal Jacobians (pfODE), the posing chain."""
