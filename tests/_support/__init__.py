"""Helpers shared by the tests (not tests themselves): cliparts, meshes, Lottie tools, a UI server."""
