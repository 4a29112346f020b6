"""The run folder: the one place for its file names and rules.

:mod:`~flexiclip.runs.layout` (names, which files are FlexiClip's, what makes a run
folder), :mod:`~flexiclip.runs.read` (reading a finished run), :mod:`~flexiclip.runs.write`
(writing one from the final motion; shared with ``flexiclip export``) and
:mod:`~flexiclip.runs.staging` (replacing a run as a whole, removing an earlier run's
files). ``runs`` sits above ``export`` and ``render`` and below ``train``, ``metrics``
and :mod:`flexiclip.api`; it knows nothing of the config but the few settings it reads
(:class:`~flexiclip.runs.write.RunSettings`).
"""
