"""flexiclip.mesh."""
