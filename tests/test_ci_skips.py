"""CI=true cannot pass by skipping: a skip fails the run with one line saying what to install, unless it needs CUDA."""

from __future__ import annotations

import os
import subprocess
import sys

from tests._support.cliparts import REPO
from tests.conftest import ci_skip_failure

BROWSER_TEST = "tests/export/svg/test_animated_browser.py"


def test_only_cuda_skips_are_allowed_and_the_others_name_what_to_install() -> None:
    assert ci_skip_failure("needs CUDA") is None and ci_skip_failure("no CUDA device") is None
    cases = {"no chromium / chromium-browser binary on PATH": "apt-get install chromium",
             "npm not found: cannot install the Lottie schema / lottie-web into .ci/node": "nodejs npm",
             "could not import 'gradio': No module named 'gradio'": ".[ui-test]",
             "could not import 'ray': No module named 'ray'": ".[ray]",
             "../shared/cliparts is not here": "../shared/cliparts"}
    for reason, install in cases.items():
        message = ci_skip_failure(reason)
        assert message is not None and install in message and reason in message and "\n" not in message, message


def run_browser_test_without_chromium(tmp_path, ci: bool) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env.update(PATH=str(tmp_path), PYTHONPATH=os.pathsep.join([str(REPO / "src"), str(REPO)]))  # no chromium
    if ci:
        env["CI"] = "true"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", BROWSER_TEST],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


def test_with_ci_true_a_missing_chromium_fails_the_run_in_one_line(tmp_path) -> None:
    done = run_browser_test_without_chromium(tmp_path, ci=True)
    assert done.returncode == 1, done.stdout + done.stderr
    summary = [ln for ln in done.stdout.splitlines() if ln.startswith("flexiclip CI:")]
    assert len(summary) == 1 and "apt-get install chromium" in summary[0], done.stdout
    assert " skipped" not in done.stdout.splitlines()[-1]  # nothing left as a skip


def test_without_ci_the_same_test_skips(tmp_path) -> None:
    done = run_browser_test_without_chromium(tmp_path, ci=False)
    assert done.returncode == 0 and "skipped" in done.stdout.splitlines()[-1], done.stdout + done.stderr
    assert "flexiclip CI:" not in done.stdout
