"""``flexiclip ui``: the web app (an optional extra: ``pip install "flexiclip[ui]"``).

Modules: :mod:`~flexiclip.ui.workdir` (per-session folders, upload checks),
:mod:`~flexiclip.ui.previews` (rig and pose previews), :mod:`~flexiclip.ui.rig_edits`
and :mod:`~flexiclip.ui.pose_editor` (click editing), :mod:`~flexiclip.ui.motion_sources`
(built-in motions, model availability), :mod:`~flexiclip.ui.runs` (one run at a time,
progress, Cancel), :mod:`~flexiclip.ui.handlers` (the page's actions),
:mod:`~flexiclip.ui.app` (the Gradio layout) and :mod:`~flexiclip.ui.server` (``serve``).
Only ``app`` imports Gradio.
"""
