"""CLIP identity and X-CLIP alignment with tiny random models (offline)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexiclip.errors import ModelNotFoundError
from flexiclip.metrics import ClipIdentity, XClipAlignment, tiny_clip, tiny_xclip
from flexiclip.metrics.xclip_alignment import uniform_frame_indices


@pytest.fixture(scope="module")
def clip() -> ClipIdentity:
    return ClipIdentity(*tiny_clip(seed=0))


@pytest.fixture(scope="module")
def xclip() -> XClipAlignment:
    return XClipAlignment(*tiny_xclip(seed=0))


def image(seed: int, size: int = 40) -> np.ndarray:
    """A blocky random RGB image (H, W, 3) uint8."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (size // 8, size // 8, 3), dtype=np.uint8)
    return np.kron(small, np.ones((8, 8, 1), np.uint8))


def test_clip_identity_of_reference_itself_is_one(clip: ClipIdentity) -> None:
    ref = image(1)
    frames = np.repeat(ref[None], 3, axis=0)
    assert clip(frames, ref) == pytest.approx(1.0, abs=1e-5)
    # float frames in [0, 1] holding the same pixels give the same score.
    assert clip(frames / 255.0, ref) == pytest.approx(1.0, abs=1e-5)


def test_clip_identity_drops_for_other_images(clip: ClipIdentity) -> None:
    ref = image(1)
    other = image(2)
    score_other = clip(other[None], ref)
    assert -1.0 <= score_other < 1.0 - 1e-4
    # The mean over frames: half identical, half other.
    mixed = clip(np.stack([ref, other]), ref)
    assert mixed == pytest.approx((1.0 + score_other) / 2.0, abs=1e-5)


def test_clip_identity_batches_like_one_pass() -> None:
    model, processor = tiny_clip(seed=0)
    frames = np.stack([image(s) for s in range(5)])
    one = ClipIdentity(model, processor, batch_size=16)(frames, image(9))
    many = ClipIdentity(model, processor, batch_size=2)(frames, image(9))
    assert one == pytest.approx(many, abs=1e-6)


def test_clip_rejects_bad_shapes(clip: ClipIdentity) -> None:
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        clip(image(1)[None], image(1)[None])
    with pytest.raises(ValueError, match=r"\(N, H, W, 3\)"):
        clip(image(1), image(1))


def test_xclip_finite_in_range_and_seed_deterministic(xclip: XClipAlignment) -> None:
    frames = np.stack([image(s) for s in range(12)])
    score = xclip(frames, "a dolphin jumping out of the water")
    assert np.isfinite(score) and -1.0 <= score <= 1.0
    again = XClipAlignment(*tiny_xclip(seed=0))(frames, "a dolphin jumping out of the water")
    assert again == pytest.approx(score, abs=1e-6)
    other_seed = XClipAlignment(*tiny_xclip(seed=1))(frames, "a dolphin jumping out of the water")
    assert other_seed != pytest.approx(score, abs=1e-6)
    # Longer prompts than the text tower's length are truncated, not an error.
    assert np.isfinite(xclip(frames[:3], "dance " * 100))


def test_xclip_cosine_equals_scaled_logit(xclip: XClipAlignment) -> None:
    import torch

    frames = np.stack([image(s) for s in range(8)])
    proc = xclip.processor
    pixels = proc.image_processor(list(frames), return_tensors="pt")["pixel_values"]
    tokens = proc.tokenizer(["a cat waving"], padding=True, return_tensors="pt")
    with torch.no_grad():
        out = xclip.model(**tokens, pixel_values=pixels)
        expected = float(out.logits_per_video[0, 0] / xclip.model.logit_scale.exp())
    assert xclip(frames, "a cat waving") == pytest.approx(expected, abs=1e-5)


def test_uniform_frame_indices() -> None:
    assert uniform_frame_indices(24, 8).tolist() == [0, 3, 7, 10, 13, 16, 20, 23]
    assert uniform_frame_indices(8, 8).tolist() == list(range(8))
    assert uniform_frame_indices(3, 8).tolist() == [0, 0, 1, 1, 1, 1, 2, 2]


def test_missing_model_offline_raises_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    name = "flexiclip-tests/no-such-clip-model"
    with pytest.raises(ModelNotFoundError) as info:
        ClipIdentity.from_pretrained(name)
    message = str(info.value)
    assert "\n" not in message and name in message and "huggingface-cli download" in message
    with pytest.raises(ModelNotFoundError, match="no-such-xclip"):
        XClipAlignment.from_pretrained("flexiclip-tests/no-such-xclip")


def test_missing_local_folder_raises(tmp_path: Path) -> None:
    with pytest.raises(ModelNotFoundError, match="no such folder"):
        ClipIdentity.from_pretrained(str(tmp_path / "absent"))


def test_local_folder_roundtrip_offline(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, clip: ClipIdentity
) -> None:
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    clip.model.save_pretrained(tmp_path)
    clip.processor.save_pretrained(tmp_path)
    loaded = ClipIdentity.from_pretrained(str(tmp_path), device="cpu")
    frames = np.stack([image(3), image(4)])
    assert loaded(frames, image(5)) == pytest.approx(clip(frames, image(5)), abs=1e-6)


def test_from_spec_tiny() -> None:
    assert isinstance(ClipIdentity.from_spec("tiny"), ClipIdentity)
    assert isinstance(XClipAlignment.from_spec("tiny-random"), XClipAlignment)
