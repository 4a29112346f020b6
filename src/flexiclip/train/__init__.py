"""flexiclip.train."""
