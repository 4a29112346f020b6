"""flexiclip.guidance."""
