"""Building and loading the C kernels: the cache, a missing compiler, a failed build, the fallback."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
import torch

from flexiclip.native import binding
from flexiclip.native import compile as native_compile
from flexiclip.render.rasterize import canonical_edge_corners, rasterize_triangles
from tests._support.native import require_kernel


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[Path]:
    """A cache folder of this test's own, and no library loaded before it."""
    monkeypatch.setenv("FLEXICLIP_CACHE", str(tmp_path / "cache"))
    native_compile.load_kernel.cache_clear()
    binding._bound.cache_clear()  # the bound kernels (or their absence) of earlier tests
    native_compile._failures.clear()
    yield tmp_path / "cache" / "native"
    native_compile.load_kernel.cache_clear()
    binding._bound.cache_clear()
    native_compile._failures.clear()


def test_a_kernel_is_built_once_into_the_cache(fresh: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    require_kernel("shade", "float32")  # a compiler is here (before the cache is redirected)
    native_compile.load_kernel.cache_clear()
    lib = native_compile.load_kernel("shade", "float32")
    assert lib is not None and hasattr(lib, "shade_forward")
    built = sorted(fresh.iterdir())
    assert len(built) == 1 and built[0].name.startswith("shade-float32-")  # no temporary file left

    def no_build(*args: object) -> None:
        raise RuntimeError("the cached library was built again")

    monkeypatch.setattr(native_compile, "_build", no_build)
    native_compile.load_kernel.cache_clear()
    assert native_compile.load_kernel("shade", "float32") is not None  # a new process: loaded from the file
    assert native_compile.load_kernel("shade", "float64") is None  # another precision needs a build
    assert "built again" in (native_compile.unavailable_reason("shade", "float64") or "")


def test_no_compiler_means_no_kernel_and_says_why(fresh: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", "")
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert native_compile.load_kernel("rasterize", "float32") is None
    assert native_compile.unavailable_reason("rasterize", "float32") == "no C compiler (cc, gcc or clang) on PATH"
    assert native_compile.unavailable_reason("shade", "float32") is None  # never asked for


def test_a_failed_build_gives_the_compilers_first_line(fresh: Path, monkeypatch: pytest.MonkeyPatch,
                                                       tmp_path: Path) -> None:
    require_kernel("shade", "float32")
    native_compile.load_kernel.cache_clear()
    sources = tmp_path / "src"
    sources.mkdir()
    (sources / "broken.c").write_text("int f( { return 0; }\n")
    monkeypatch.setattr(native_compile, "_SOURCES", sources)
    assert native_compile.load_kernel("broken", "float32") is None
    reason = native_compile.unavailable_reason("broken", "float32") or ""
    assert reason.startswith("cc failed on broken.c:") or "failed on broken.c" in reason
    assert "\n" not in reason and not list(fresh.glob("broken*"))


def test_without_a_kernel_the_renderer_uses_torch(fresh: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``auto`` falls back to the torch code (same coverage); ``native`` says it cannot run."""
    corners = torch.tensor([[[1.2, 1.3], [9.7, 2.2], [4.4, 8.9]]])
    edge_p, edge_q = canonical_edge_corners(torch.tensor([[0, 1, 2]]))
    expected = rasterize_triangles(corners, edge_p, edge_q, 12, 12, backend="torch")
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setenv("CC", "")
    got = rasterize_triangles(corners, edge_p, edge_q, 12, 12)
    assert got.num_samples == expected.num_samples > 20 and torch.equal(got.col, expected.col)
    with pytest.raises(RuntimeError, match="C rasteriser cannot run"):
        rasterize_triangles(corners, edge_p, edge_q, 12, 12, backend="native")


def test_an_unwritable_cache_builds_in_a_private_folder(fresh: Path, monkeypatch: pytest.MonkeyPatch,
                                                        tmp_path: Path) -> None:
    """A cache path that cannot be a folder: the kernel is built in a new private temporary folder."""
    require_kernel("shade", "float32")
    native_compile.load_kernel.cache_clear()
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("FLEXICLIP_CACHE", str(blocker))
    lib = native_compile.load_kernel("shade", "float32")
    assert lib is not None and native_compile.unavailable_reason("shade", "float32") is None
    assert blocker.read_text() == ""  # left alone


def test_a_header_change_rebuilds(fresh: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The cache key holds the headers beside the source: editing one builds a new library."""
    require_kernel("shade", "float32")
    native_compile.load_kernel.cache_clear()
    sources = tmp_path / "src"
    sources.mkdir()
    (sources / "tiny.c").write_text('#include "tiny.h"\nint tiny(void) { return TINY; }\n')
    (sources / "tiny.h").write_text("#define TINY 1\n")
    monkeypatch.setattr(native_compile, "_SOURCES", sources)
    first = native_compile.load_kernel("tiny", "float32")
    assert first is not None and first.tiny() == 1
    (sources / "tiny.h").write_text("#define TINY 2\n")
    native_compile.load_kernel.cache_clear()
    second = native_compile.load_kernel("tiny", "float32")
    assert second is not None and second.tiny() == 2
    assert len(list(fresh.glob("tiny-float32-*.so"))) == 2
