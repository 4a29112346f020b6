"""Shared fixtures; the test cliparts and other helpers live in :mod:`tests._support`.

With ``CI=true`` a skipped test fails the run (one line: why, and what to install), unless
it needs CUDA: CI cannot go green with the browser, npm or extra-dependent tests skipped.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
import torch

from tests._support.cliparts import SHARED_CLIPARTS
from tests._support.runs import pip_run_config


@pytest.fixture(scope="session")
def shared_cliparts() -> Path:
    """Folder of AniClipart sample cliparts beside the checkout (skips if absent).

    For tests of data found only there; prefer :data:`CLIPARTS`, which always holds
    the bundled cliparts.
    """
    if not SHARED_CLIPARTS.is_dir():
        pytest.skip(f"shared cliparts not found at {SHARED_CLIPARTS}")
    return SHARED_CLIPARTS


@pytest.fixture(scope="session", autouse=True)
def one_torch_thread():
    """Tests use tiny tensors: one torch thread is as fast, and immune to the 10-20x
    stalls two threads show on a 2-core machine whose other core is busy."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def pip_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished run folder of Pip (:func:`tests._support.runs.pip_run_config`), made once.

    Shared by every test that needs a finished run: read it, or copy it to change it.
    """
    from flexiclip.train.animate import animate

    out = tmp_path_factory.mktemp("pip_run") / "run"
    animate(pip_run_config(out), progress=False)
    return out



# --- CI=true: a skipped test fails the run, unless it needs CUDA --------------------------------

#: Skip reasons that stay skips under CI=true: CI machines have no GPU.
CI_ALLOWED_SKIP = re.compile(r"\bcuda\b|\bgpu\b", re.IGNORECASE)
#: What to install, by what the skip reason names (first match wins).
CI_INSTALL_HINTS = (
    (re.compile(r"chromium", re.I), "Debian's chromium (apt-get install chromium; .ci/run does it)"),
    (re.compile(r"\bnpm\b|node|lottie-web|schema", re.I),
     "nodejs and npm (apt-get install nodejs npm), then `make test` installs .ci/node's packages"),
    (re.compile(r"gradio|playwright", re.I), 'the ui-test extra (pip install -e ".[ui-test]")'),
    (re.compile(r"\bray\b", re.I), 'the ray extra (pip install -e ".[ray]")'),
    (re.compile(r"shared", re.I), "the AniClipart cliparts in ../shared/cliparts beside the checkout"),
    (re.compile(r"C compiler|kernel", re.I), "a C compiler (apt-get install gcc) for flexiclip.native's kernels"),
)


def running_in_ci() -> bool:
    """Whether ``CI`` is set to a true value (``true``, ``1``, ``yes``), as CI services do."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


def _skip_reason(longrepr: object) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2]).removeprefix("Skipped: ")
    return str(longrepr)


def ci_skip_failure(reason: str) -> str | None:
    """The one-line failure a skip with ``reason`` becomes under CI=true, or None if it may stay a skip."""
    if CI_ALLOWED_SKIP.search(reason):
        return None
    hint = next((h for pattern, h in CI_INSTALL_HINTS if pattern.search(reason)), "what the reason names")
    return f"CI=true allows skips only for CUDA; skipped because: {reason.strip()}; install {hint}"


_FAILED_SKIPS = pytest.StashKey[list[str]]()


def _fail_skip_in_ci(config: pytest.Config, report: pytest.CollectReport | pytest.TestReport) -> None:
    if not (running_in_ci() and report.skipped and not hasattr(report, "wasxfail")):
        return
    message = ci_skip_failure(_skip_reason(report.longrepr))
    if message is not None:
        report.outcome = "failed"
        report.longrepr = message
        config.stash.setdefault(_FAILED_SKIPS, []).append(message)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    outcome = yield
    _fail_skip_in_ci(item.config, outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    outcome = yield
    _fail_skip_in_ci(collector.config, outcome.get_result())  # a module-level importorskip


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    failed = config.stash.get(_FAILED_SKIPS, [])
    if failed:  # one line at the end of the run: what was missing, what to install
        reasons = sorted(set(failed))
        more = f" (and {len(reasons) - 1} other reason(s) above)" if len(reasons) > 1 else ""
        terminalreporter.write_line(f"flexiclip CI: {len(failed)} skipped test(s) failed the run: {reasons[0]}{more}")
