"""The console script ends the process itself, without the interpreter's teardown, and loses nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from flexiclip.examples import example_path


def _python(code: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)


def test_console_entry_runs_atexit_flushes_and_keeps_the_status(tmp_path: Path) -> None:
    # What the `flexiclip` script does (sys.exit(main())), with an atexit handler registered
    # before it and output still buffered in the pipe: the handler must run, the output must
    # arrive whole, and the code after main() never runs (the process ended inside it).
    marker = tmp_path / "atexit.txt"
    code = ("import atexit, sys\n"
            f"atexit.register(lambda: open({str(marker)!r}, 'w').write('ran'))\n"
            "from flexiclip.cli import main\n"
            "status = main()\n"
            "print('main returned', status)\n"
            "sys.exit(status)\n")
    done = _python(code, "motions")
    assert done.returncode == 0, done.stderr
    assert "wave" in done.stdout and "main returned" not in done.stdout
    assert marker.read_text() == "ran"


def test_console_entry_keeps_an_error_status_and_its_line(tmp_path: Path) -> None:
    code = "import sys\nfrom flexiclip.cli import main\nsys.exit(main())\n"
    done = _python(code, "animate", str(tmp_path / "missing.svg"), "--out", str(tmp_path / "run"))
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1].startswith("flexiclip: error: ")


def test_a_call_with_argv_returns_instead_of_exiting() -> None:
    code = ("from flexiclip.cli import main\n"
            "status = main(['motions'])\n"
            "print('main returned', status)\n")
    done = _python(code)
    assert done.returncode == 0 and "main returned 0" in done.stdout


def test_exit_at_once_waits_for_a_running_non_daemon_thread(tmp_path: Path) -> None:
    # A worker still writing: exit_at_once must return (not kill it), and the usual exit
    # then waits for the thread, whose file is complete.
    out = tmp_path / "worker.txt"
    code = ("import sys, threading, time\n"
            "from flexiclip.cli import exit_at_once\n"
            f"def work():\n    time.sleep(0.5)\n    open({str(out)!r}, 'w').write('done')\n"
            "threading.Thread(target=work).start()\n"
            "exit_at_once(3)\n"
            "print('returned')\n"
            "sys.exit(3)\n")
    done = _python(code)
    assert done.returncode == 3 and "returned" in done.stdout
    assert out.read_text() == "done"


def test_a_whole_animate_run_through_the_console_entry_writes_every_output(tmp_path: Path) -> None:
    code = "import sys\nfrom flexiclip.cli import main\nsys.exit(main())\n"
    run = tmp_path / "run"
    done = _python(code, "animate", str(example_path("pip.svg")), "--keyframes",
                   str(example_path("pip_cheer_keyframes.json")), "--frames", "4", "--size", "64", "--steps", "2",
                   "--threads", "1", "--no-progress", "--out", str(run))
    assert done.returncode == 0, done.stderr
    assert "wrote" in done.stdout  # the last line, printed just before the process ends
    for name in ("animation.gif", "animation.mp4", "animation.webp", "animation.json", "contact_sheet.png",
                 "config.yaml", "meshes.npz"):
        assert (run / name).stat().st_size > 0, name


def test_preload_imports_with_the_collector_paused_then_freezes_and_restarts_it(tmp_path: Path) -> None:
    # In a fresh process (a frozen heap must not leak into the test session): the module,
    # which makes 50 000 lists (dozens of collections, unpaused), is imported, nothing is
    # collected while it is, its objects are frozen, the collector runs again, a missing
    # module is skipped, and a cycle made afterwards is still collected.
    (tmp_path / "many_objects.py").write_text("junk = [[i] for i in range(50_000)]\n")
    code = ("import gc, sys, weakref\n"
            f"sys.path.insert(0, {str(tmp_path)!r})\n"
            "from flexiclip.cli import preload_modules\n"
            "runs = []\n"
            "gc.callbacks.append(lambda phase, info: runs.append(phase))\n"
            "frozen = gc.get_freeze_count()\n"
            "preload_modules(['many_objects', 'no_such_module_for_flexiclip'])\n"
            "print('imported', 'many_objects' in sys.modules)\n"
            "print('collections while importing', len(runs))\n"
            "print('frozen more', gc.get_freeze_count() > frozen)\n"
            "print('enabled', gc.isenabled())\n"
            "class Node: pass\n"
            "a, b = Node(), Node(); a.b, b.a = b, a\n"
            "dead = weakref.ref(a); del a, b; gc.collect()\n"
            "print('cycle collected', dead() is None)\n")
    done = _python(code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:5] == ["imported True", "collections while importing 0", "frozen more True",
                                          "enabled True", "cycle collected True"]


def test_preload_leaves_a_disabled_collector_disabled() -> None:
    code = ("import gc\nfrom flexiclip.cli import preload_modules\n"
            "gc.disable()\npreload_modules(['json.tool'])\nprint('enabled', gc.isenabled())\n")
    done = _python(code)
    assert done.returncode == 0 and done.stdout.strip() == "enabled False", done.stderr


def test_every_command_preloads_modules_that_exist() -> None:
    import importlib.util

    from flexiclip.cli import COMMANDS

    preloads = {name: getattr(module, "PRELOAD", ()) for name, module in COMMANDS.items()}
    assert "flexiclip.api" in preloads["animate"]  # the command the issue times
    for command, names in preloads.items():
        for name in names:
            assert importlib.util.find_spec(name) is not None, (command, name)
