"""flexiclip.deform."""
