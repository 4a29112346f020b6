"""The README's ```python blocks: each compiles, and those of the library (``import flexiclip``)
run as they stand, in a fresh folder and in order. (The web app's ``gradio_client`` example
needs a server; ``test_ui_server`` covers that endpoint.)"""

from __future__ import annotations

import re

import pytest

from tests._support.cliparts import REPO

BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def readme_python_blocks() -> list[str]:
    """The code of every ```python block of README.md, in order."""
    return BLOCK.findall((REPO / "README.md").read_text(encoding="utf-8"))


def test_the_readme_has_a_library_example_and_every_block_compiles() -> None:
    blocks = readme_python_blocks()
    assert any("import flexiclip" in b and "flexiclip.animate(" in b for b in blocks)
    for i, code in enumerate(blocks):
        compile(code, f"README.md python block {i + 1}", "exec")


def test_readme_library_blocks_run(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # the examples write relative paths (runs/pip)
    namespace: dict = {"__name__": "readme"}
    for i, code in enumerate(readme_python_blocks()):
        if "import flexiclip" not in code:
            continue
        try:
            exec(compile(code, f"README.md python block {i + 1}", "exec"), namespace)  # noqa: S102
        except Exception as exc:  # noqa: BLE001 - say which block failed
            pytest.fail(f"README.md python block {i + 1} failed: {type(exc).__name__}: {exc}")
    assert (tmp_path / "runs" / "pip" / "animation.gif").is_file()
    assert (tmp_path / "runs" / "pip" / "animation.json").is_file()
