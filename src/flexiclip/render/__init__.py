"""flexiclip.render."""
