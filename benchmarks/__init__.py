"""FlexiClip's benchmarks: scripts that measure speed and quality (JSON, markdown).

Not part of the installed package and never run by the test suite. Run them as modules
from the repository root, e.g. ``python -m benchmarks.speed.step --compare 35ec7d2``:

* :mod:`benchmarks.speed` — how fast (a step, the whole command, the deformer, the renderer,
  the posing chain, the batch executors, a real-size text-to-video step);
* :mod:`benchmarks.quality` — how good (the metrics table, paint fidelity, the demo's
  error, key poses, flipped triangles, the Lottie export);
* :mod:`benchmarks.studies` — controlled studies of the temporal module;
* :mod:`benchmarks._lib` — what they share (machine info, statistics, JSON output,
  timing, ``--compare REF``, the evaluation harness, procedural target motions).
"""
