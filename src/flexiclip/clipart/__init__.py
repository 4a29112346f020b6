"""flexiclip.clipart."""
