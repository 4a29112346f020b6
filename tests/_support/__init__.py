"""Helpers shared by the tests (not tests themselves).

``cliparts`` (the test cliparts, paths of the repository and tests/data), ``meshes`` (small
meshes built by hand, mesh-quality checks), ``runs`` (tiny ``animate`` runs of Pip: configs,
arguments, the shared run of the ``pip_run`` fixture), ``browser`` (headless Chromium),
``lottie_tools`` (the Lottie schema, lottie-web, rlottie) and ``ui_server`` (a ``flexiclip ui``
subprocess). Fixtures live in ``tests/conftest.py``.
"""
