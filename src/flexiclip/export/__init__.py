"""flexiclip.export."""
