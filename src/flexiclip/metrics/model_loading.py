"""Loading pretrained ``transformers`` models, with one-line errors when missing.

Both bitmap metrics load a model and its processor from a hub id
(``openai/clip-vit-base-patch32``) or a local folder written by
``save_pretrained``. When ``HF_HUB_OFFLINE`` (or ``TRANSFORMERS_OFFLINE``) is
set, only local files and the local cache are used. Any failure to find the
files becomes a :class:`flexiclip.errors.ModelNotFoundError` whose one-line
message names the model and how to get it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar, TypeVar
from collections.abc import Callable

import torch

from flexiclip.errors import ModelNotFoundError, require_extra
from flexiclip.hardware import resolve_device

_TRUE = {"1", "true", "yes", "on"}

_Metric = TypeVar("_Metric", bound="PretrainedMetric")


def hub_offline() -> bool:
    """Whether ``HF_HUB_OFFLINE`` or ``TRANSFORMERS_OFFLINE`` asks for offline mode.

    Returns
    -------
    bool
        True when either variable is ``1``/``true``/``yes``/``on``.
    """
    return any(
        os.environ.get(var, "").strip().lower() in _TRUE
        for var in ("HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE")
    )


def _missing_message(name_or_path: str, what: str, reason: str) -> str:
    """One-line message saying which model is missing and how to get it."""
    reason = " ".join(str(reason).split())
    first = reason.split(". ")[0]
    reason = first if len(first) <= 120 else first[:117] + "..."
    if _looks_like_path(name_or_path):
        how = "pass a folder written by save_pretrained (config.json, weights, processor files)"
    else:
        how = (
            f"run `hf download {name_or_path}` (older hubs: `huggingface-cli download"
            f" {name_or_path}`) on a connected machine, or pass a local model folder"
        )
    return f"{what} model '{name_or_path}' could not be loaded ({reason}); {how}"


def _looks_like_path(name_or_path: str) -> bool:
    """Whether the string is meant as a folder rather than a hub id (``org/name``)."""
    return (
        Path(name_or_path).expanduser().exists()
        or name_or_path.startswith((".", "~", "/", "\\"))
        or name_or_path.count("/") > 1
        or (os.sep != "/" and os.sep in name_or_path)
    )


def load_pretrained(
    model_cls: Any, processor_cls: Any, name_or_path: str, what: str, device: torch.device
) -> tuple[Any, Any]:
    """Load ``model_cls`` and ``processor_cls`` from a hub id or folder.

    Parameters
    ----------
    model_cls, processor_cls : type
        ``transformers`` classes with ``from_pretrained``.
    name_or_path : str
        Hub id or local folder.
    what : str
        Name used in the error message (``"CLIP"``, ``"X-CLIP"``).
    device : torch.device
        Where the model is moved; it is put in ``eval`` mode.

    Returns
    -------
    tuple
        ``(model, processor)``.

    Raises
    ------
    ModelNotFoundError
        When the files are missing, unreachable, or not a model of this kind.
    """
    from huggingface_hub.errors import HFValidationError

    path = Path(name_or_path).expanduser()
    if _looks_like_path(name_or_path) and not path.is_dir():
        raise ModelNotFoundError(_missing_message(name_or_path, what, "no such folder"))
    source = str(path) if path.is_dir() else name_or_path
    kwargs = {"local_files_only": True} if hub_offline() else {}
    try:
        processor = processor_cls.from_pretrained(source, **kwargs)
        model = model_cls.from_pretrained(source, **kwargs)
    except (OSError, HFValidationError) as exc:  # EnvironmentError is OSError
        reason = (
            "not in the local Hugging Face cache and HF_HUB_OFFLINE is set"
            if kwargs and not path.is_dir()
            else str(exc)
        )
        raise ModelNotFoundError(_missing_message(name_or_path, what, reason)) from exc
    except (ValueError, KeyError) as exc:  # a folder of another model type
        raise ModelNotFoundError(
            _missing_message(name_or_path, what, f"not a {what} model: {exc}")
        ) from exc
    return model.to(device).eval(), processor


def model_device_dtype(model: torch.nn.Module) -> tuple[torch.device, torch.dtype]:
    """Device and floating dtype of a model's first parameter.

    Parameters
    ----------
    model : torch.nn.Module

    Returns
    -------
    tuple
        ``(device, dtype)``; ``(cpu, float32)`` for a model without parameters.
    """
    for param in model.parameters():
        return param.device, param.dtype
    return torch.device("cpu"), torch.float32


def pooled(output: Any) -> torch.Tensor:
    """Projected embedding from a ``get_*_features`` result.

    ``transformers`` 4.x returns a tensor; 5.x returns a
    ``BaseModelOutputWithPooling`` whose ``pooler_output`` is the projection.

    Parameters
    ----------
    output : torch.Tensor or ModelOutput

    Returns
    -------
    torch.Tensor
        ``(B, D)`` embeddings.
    """
    if isinstance(output, torch.Tensor):
        return output
    return output.pooler_output


class PretrainedMetric:
    """How a model-backed metric is built: from a hub id or folder, or the tiny model.

    A subclass is constructed as ``cls(model, processor)`` and names its model
    with the class attributes below.
    """

    #: Hub id used when :meth:`from_pretrained` gets no name.
    default_model: ClassVar[str]
    #: Name of the model in error messages (``"CLIP"``, ``"X-CLIP"``).
    model_kind: ClassVar[str]
    #: Names of the ``transformers`` model and processor classes (imported on first load).
    model_classes: ClassVar[tuple[str, str]]
    #: Builder of the tiny model in :mod:`flexiclip.metrics.tiny_models` (``seed`` 0 by default).
    tiny_model: ClassVar[Callable[[], tuple[Any, Any]]]

    def __init__(self, model: Any, processor: Any) -> None:
        self.model = model.eval()
        self.processor = processor

    @classmethod
    def from_pretrained(
        cls: type[_Metric], name_or_path: str | None = None, device: str | torch.device = "cpu"
    ) -> _Metric:
        """Load the model and its processor from a hub id or a local folder.

        Parameters
        ----------
        name_or_path : str, optional
            Hub id (default :attr:`default_model`) or a folder written by
            ``save_pretrained``. With ``HF_HUB_OFFLINE=1`` only local files and the
            cache are used.
        device : str or torch.device
            ``"cpu"``, ``"cuda"``, ... or ``"auto"``.

        Returns
        -------
        PretrainedMetric
            An instance of ``cls``.

        Raises
        ------
        flexiclip.errors.ModelNotFoundError
            When the weights cannot be found; the message says how to get them.
        """
        require_extra(("transformers",), "diffusion", f"the {cls.model_kind} metric")
        import transformers

        model_cls, processor_cls = (getattr(transformers, attr) for attr in cls.model_classes)
        name = cls.default_model if name_or_path is None else name_or_path
        model, processor = load_pretrained(model_cls, processor_cls, name, cls.model_kind, resolve_device(device))
        return cls(model, processor)

    @classmethod
    def from_spec(cls: type[_Metric], spec: str, device: str | torch.device = "cpu") -> _Metric:
        """Command-line form: ``tiny`` / ``tiny-random`` or a hub id / folder.

        Parameters
        ----------
        spec : str
            ``tiny`` (or ``tiny-random``) for the seed-0 tiny model (:attr:`tiny_model`),
            anything else for :meth:`from_pretrained`.
        device : str or torch.device

        Returns
        -------
        PretrainedMetric
            An instance of ``cls``.
        """
        from flexiclip.metrics.tiny_models import TINY_NAMES

        require_extra(("transformers",), "diffusion", f"the {cls.model_kind} metric")
        if spec in TINY_NAMES:
            model, processor = cls.tiny_model()
            return cls(model.to(resolve_device(device)), processor)
        return cls.from_pretrained(spec, device=device)
