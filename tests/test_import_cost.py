"""A whole `flexiclip animate` run on an SVG imports none of the slow modules it does not use."""

from __future__ import annotations

import json
import subprocess
import sys

from flexiclip.examples import example_path

#: Imported on first use by torch.optim (the compiler), torch.broadcast_shapes (sympy), the
#: raster-clipart loader (scipy.ndimage), plotting (matplotlib, now only the mesh preview of
#: ``flexiclip prepare``) and scipy's CubicSpline (scipy.interpolate and scipy.optimize):
#: 0.1-1.5 s each on a 2-core machine, for nothing here.
SLOW = ("torch._dynamo", "sympy", "scipy.ndimage", "matplotlib", "scipy.interpolate", "scipy.optimize")


def test_svg_animate_run_imports_no_compiler_sympy_ndimage_or_matplotlib(tmp_path) -> None:
    code = (
        "import json, sys\n"
        "from flexiclip.cli import main\n"
        f"status = main(['animate', {str(example_path('pip.svg'))!r}, '--guidance', 'keyframes', '--keyframes', "
        f"{str(example_path('pip_cheer_keyframes.json'))!r}, '--frames', '4', '--size', '64', '--steps', '2', "
        f"'--threads', '1', '--no-progress', '--out', {str(tmp_path / 'run')!r}])\n"
        f"print(json.dumps([status] + [m for m in {SLOW!r} if m in sys.modules]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    status, *imported = json.loads(out.stdout.strip().splitlines()[-1])
    assert status == 0 and (tmp_path / "run" / "animation.gif").exists()
    assert imported == []
