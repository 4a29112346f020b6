"""flexiclip.rig."""
