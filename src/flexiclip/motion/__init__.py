"""flexiclip.motion."""
