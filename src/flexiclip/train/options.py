"""``flexiclip animate``'s options → fields of :class:`~flexiclip.train.config.RunConfig`.

The one table that maps the command line, the jobs files of ``flexiclip batch``
and the web app's runs onto a config (:meth:`RunConfig.from_options
<flexiclip.train.config.RunConfig.from_options>` applies it). Option names are
the ``argparse`` dest names (``--posing-iterations`` → ``posing_iterations``); an
option left out, or given as ``None``, keeps the config's default.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flexiclip.errors import InputError

#: Option → the (dotted) config field it sets.
FIELDS: dict[str, str] = {
    "clipart": "clipart", "prompt": "prompt", "out": "out", "frames": "frames", "fps": "fps", "size": "size",
    "seed": "seed", "device": "device", "guidance": "guidance", "model": "model", "deformer": "deformer",
    "posing_iterations": "posing_iterations", "hq_scale": "hq_scale", "target": "target", "keyframes": "keyframes",
    "keypoints": "keypoints", "skeleton": "skeleton", "layers": "layers", "rig": "rig", "auto_rig": "auto_rig",
    "max_svg_mb": "max_svg_mb", "max_path_commands": "max_path_commands", "segments": "trajectory.segments",
    "steps": "optim.steps", "lr": "optim.lr", "lr_temporal": "optim.lr_temporal",
    "flow_weight": "optim.flow_weight", "checkpoint_every": "optim.checkpoint_every",
    "plateau_patience": "optim.plateau_patience", "guidance_scale": "sds.guidance_scale",
    "background": "background", "fit": "fit",
}
#: Options holding a path (stored as a string).
PATHS = frozenset({"clipart", "out", "target", "keyframes", "keypoints", "skeleton", "layers", "rig"})
#: Ablation flags: ``True`` turns the field off.
OFF_FLAGS: dict[str, str] = {"no_temporal": "temporal.enabled", "no_flow": "optim.use_flow",
                             "no_augment": "augment.enabled", "no_motion_fit": "motion_fit"}
#: The built-in motion or motion file; ``cycles``, ``amplitude``, ... count only with ``motion``.
MOTION: dict[str, str] = {"motion": "motion", "cycles": "motion_cycles", "amplitude": "motion_amplitude",
                          "part": "motion_part", "motion_range": "motion_range", "retarget": "motion_retarget"}
#: ``train_size``: 0 means the full ``size`` (``None`` in the config).
TRAIN_SIZE = "train_size"
#: Options of ``flexiclip animate`` that steer the run, not its config (accepted, not applied).
RUN_CONTROL = ("resume", "overwrite", "no_progress", "threads")
#: Every option that maps onto the config.
OPTIONS: tuple[str, ...] = (*FIELDS, *OFF_FLAGS, *MOTION, TRAIN_SIZE)


def _set(cfg: object, dotted: str, value: Any) -> None:
    *sections, name = dotted.split(".")
    target = cfg
    for section in sections:
        target = getattr(target, section)
    setattr(target, name, value)


def apply_options(cfg: object, options: Mapping[str, Any]) -> None:
    """Set the fields of the config ``cfg`` that ``options`` give.

    Parameters
    ----------
    cfg : RunConfig
        Changed in place.
    options : mapping
        Option name → value (:data:`OPTIONS` and :data:`RUN_CONTROL`; ``None``: not given).

    Raises
    ------
    InputError
        A name is not an option of ``flexiclip animate``.
    """
    unknown = sorted(set(options) - set(OPTIONS) - set(RUN_CONTROL))
    if unknown:
        raise InputError(f"unknown option{'s' if len(unknown) > 1 else ''} of `flexiclip animate`: "
                         f"{', '.join(unknown)}")
    for name, value in options.items():
        if value is None or name in RUN_CONTROL or name in MOTION:
            continue
        if name in OFF_FLAGS:
            _set(cfg, OFF_FLAGS[name], not value)
        elif name == TRAIN_SIZE:
            _set(cfg, TRAIN_SIZE, value or None)
        else:
            _set(cfg, FIELDS[name], str(value) if name in PATHS else value)
    if options.get("motion") is not None:
        for name, dotted in MOTION.items():
            if options.get(name) is not None:
                _set(cfg, dotted, options[name])
