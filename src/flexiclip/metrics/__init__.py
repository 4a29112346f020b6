"""flexiclip.metrics."""
