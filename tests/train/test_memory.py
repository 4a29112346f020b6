"""train/memory: freed buffers are reused instead of being faulted in again."""

from __future__ import annotations

import resource
import sys

import pytest
import torch

from flexiclip.train.memory import retain_freed_memory


def _minor_faults() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt (Linux)")
def test_video_sized_buffers_of_a_step_are_reused_without_page_faults() -> None:
    if not retain_freed_memory():
        pytest.skip("the C library has no mallopt (not glibc)")
    assert retain_freed_memory()  # calling it again is harmless
    video = torch.rand(24, 4, 256, 256)  # 25 MB, as a step's render buffers

    def step_like() -> float:
        doubled = video * 2
        summed = doubled + video
        scatter = torch.zeros(video.numel() + 1).index_add_(0, torch.arange(1000), torch.ones(1000))
        return float((summed * scatter[:-1].view_as(summed)).sum()) + float(torch.ones(video.numel() // 4).sum())

    for _ in range(10):  # the heap grows to the working set
        step_like()
    before = _minor_faults()
    for _ in range(10):
        step_like()
    per_step = (_minor_faults() - before) / 10
    # glibc's defaults map (or trim and regrow) these buffers every time: ~24 000 faults a
    # step here (each 25 MB buffer is 6144 pages); kept, a few hundred at most
    assert per_step < 2000
