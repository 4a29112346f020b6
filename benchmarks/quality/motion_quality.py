"""Do the built-in motions read as their names and keep the figure whole? (issue 20)

Runs every built-in motion on a list of cliparts, each as its own
``flexiclip animate CLIP --motion M --frames F --size S --threads 1`` subprocess
(the defaults otherwise), and scores each run folder:

* **semantic**: :mod:`flexiclip.metrics.motion_semantics` on ``trajectories.json``,
  for cliparts whose keypoint roles are known (Pip, the bundled girl and robot,
  the AniClipart humans and any ``--human`` file with AniClipart's 13 points);
* **shape**: :mod:`flexiclip.metrics.shape_integrity` on ``meshes.npz``, for every run;
* the exit code (a non-zero one is a refusal) and the wall time.

Default cliparts: Pip, the bundled girl, robot, dog, bird, octopus and teacup, and
the AniClipart humans man_jump, man_rap, woman_wave and man_dance of
``../shared/cliparts`` (with their rig files) when that folder exists. Extra SVG
files given on the command line (e.g. real emoji) get the shape check only and
whatever rig the CLI finds or builds for them.

Writes ``OUT/results.json`` (every run's record and the summary), ``OUT/table.md``
(clipart × motion) and ``OUT/sheets/<clipart>_<motion>.png`` (each run's contact
sheet); the run folders stay in ``OUT/runs/``. Prints the summary as JSON.

    python benchmarks/motion_quality.py --out runs/motion_quality /tmp/emoji/*.svg

``--reuse`` scores the run folders of an earlier ``OUT`` again without running
them (after a change of the metrics).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexiclip.metrics.body_roles import (
    ANICLIPART_HUMAN_ROLES,
    BUNDLED_ROLES,
    MAN_DANCE_ROLES,
    BodyRoles,
)
from flexiclip.metrics.motion_semantics import MOTION_CHECKS, check_motion, check_run
from flexiclip.metrics.shape_integrity import run_shape_integrity

MOTIONS = ("sway", "wave", "jump", "flap", "nod", "walk")
BUNDLED = ("pip", "girl", "robot", "dog", "bird", "octopus", "teacup")
HUMANS = ("man_jump", "man_rap", "woman_wave", "man_dance")
_CLI = "import sys; from flexiclip.cli import main; sys.exit(main())"


def _repo_root() -> Path:
    """The folder with ``pyproject.toml`` above this file."""
    here = Path(__file__).resolve()
    for folder in here.parents:
        if (folder / "pyproject.toml").is_file():
            return folder
    raise SystemExit("motion_quality: run it from a FlexiClip checkout (no pyproject.toml above it)")


@dataclass(frozen=True)
class Case:
    """One clipart: its name in the table, SVG path and body roles (``None``: shape check only)."""

    name: str
    svg: Path
    roles: BodyRoles | None
    human_file: bool = False


def default_cases(repo: Path, shared: Path) -> list[Case]:
    """The bundled cliparts and, when ``shared`` exists, the AniClipart humans."""
    examples = repo / "src" / "flexiclip" / "examples"
    cases = [Case(n, examples / "pip.svg" if n == "pip" else examples / "cliparts" / f"{n}.svg",
                  BUNDLED_ROLES.get(n)) for n in BUNDLED]
    for n in HUMANS:
        svg = shared / n / f"{n}_scaled.svg"
        if svg.is_file():
            cases.append(Case(n, svg, MAN_DANCE_ROLES if n == "man_dance" else ANICLIPART_HUMAN_ROLES))
    return cases


def run_one(case: Case, motion: str, args: argparse.Namespace) -> dict[str, Any]:
    """Animate ``case`` with ``motion`` in a subprocess; the record without scores."""
    run_dir = args.out / "runs" / f"{case.name}_{motion}"
    cmd = [sys.executable, "-c", _CLI, "animate", str(case.svg), "--motion", motion, "--frames", str(args.frames),
           "--size", str(args.size), "--out", str(run_dir), "--threads", "1", "--no-progress", "--overwrite"]
    if args.auto_rig:
        cmd.append("--auto-rig")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=args.timeout, check=False)
        code, err = proc.returncode, proc.stderr
    except subprocess.TimeoutExpired:
        code, err = -9, f"timed out after {args.timeout} s"
    wall = time.perf_counter() - start
    lines = [ln for ln in err.splitlines() if ln.strip()]
    return {"clipart": case.name, "motion": motion, "svg": str(case.svg), "exit_code": code,
            "wall_s": round(wall, 2), "error": lines[-1] if code != 0 and lines else None}


def tracked_rig_points(svg: Path, run_dir: Path) -> np.ndarray | None:
    """``(N, M, 2)``: the rig files' keypoints (beside ``svg``) carried through an
    automatically rigged run's meshes (``meshes.npz``) by their barycentric coordinates in
    the rest mesh; None when ``svg`` has no rig. So a run whose rig was built from the
    silhouette (``--auto-rig``) is judged by how the drawing's own joints moved."""
    from flexiclip.clipart.load import load

    with np.load(run_dir / "meshes.npz") as data:
        frames, faces, rest = data["vertices"], data["faces"], data["rest"]
    size = int(json.loads((run_dir / "rig.json").read_text(encoding="utf-8")).get("size", 0)) or None
    clip = load(svg, size=size) if size else load(svg)
    if clip.rig is None:
        return None
    return carry_points(np.asarray(clip.rig.keypoints, dtype=np.float64), rest, faces, frames)


def carry_points(points: np.ndarray, rest: np.ndarray, faces: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """``(N, P, 2)``: points ``(P, 2)`` of the rest mesh (``(V, 2)``, faces ``(F, 3)``) carried
    through deformed meshes ``(N, V, 2)`` by their barycentric coordinates in the face that
    holds them (:func:`~flexiclip.mesh.barycentric_binding.barycentric_binding`; for a point
    just outside the mesh, the nearest candidate face, its coordinates clipped to it)."""
    from flexiclip.mesh.barycentric_binding import barycentric_binding

    face, bary = barycentric_binding(points, rest, faces, tolerance=np.inf)
    w = np.clip(bary, 0.0, None)
    w /= w.sum(axis=1, keepdims=True)
    return np.einsum("pk,npkd->npd", w, frames[:, faces[face]])


def score(record: dict[str, Any], case: Case, out: Path) -> dict[str, Any]:
    """Add the semantic and shape checks of a finished run to its record and copy its contact sheet."""
    run_dir = out / "runs" / f"{case.name}_{record['motion']}"
    record = {**record, "semantic": None, "shape": None}
    if record["exit_code"] != 0 or not (run_dir / "trajectories.json").is_file():
        return record
    roles = case.roles
    tracked = None
    if case.human_file and roles is None:
        rig = json.loads((run_dir / "rig.json").read_text(encoding="utf-8"))
        roles = ANICLIPART_HUMAN_ROLES if len(rig.get("keypoints", [])) == 13 else None
        if roles is None and (run_dir / "meshes.npz").is_file():  # --auto-rig: follow the drawn joints
            tracked = tracked_rig_points(case.svg, run_dir)
            roles = ANICLIPART_HUMAN_ROLES if tracked is not None and tracked.shape[1] == 13 else None
    if roles is not None and record["motion"] in MOTION_CHECKS:
        try:
            record["semantic"] = (check_run(run_dir, record["motion"], roles) if tracked is None else
                                  check_motion(record["motion"], tracked, roles)).to_dict()
        except ValueError as exc:
            record["semantic"] = {"passed": False, "failures": [f"not checkable: {exc}"], "measures": {}}
    try:
        record["shape"] = run_shape_integrity(run_dir).to_dict()
    except ValueError as exc:
        record["shape"] = {"passed": False, "violations": {}, "worst": {}, "error": str(exc)}
    sheet = run_dir / "contact_sheet.png"
    if sheet.is_file():
        (out / "sheets").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(sheet, out / "sheets" / f"{case.name}_{record['motion']}.png")
    return record


def summarise(records: list[dict[str, Any]], args: argparse.Namespace, repo: Path) -> dict[str, Any]:
    """Semantic passes per motion, shape passes, refusals and wall times."""
    per_motion: dict[str, str] = {}
    sem_pass = sem_total = 0
    for m in args.motions:
        checked = [r for r in records if r["motion"] == m and r["semantic"] is not None]
        ok = sum(r["semantic"]["passed"] for r in checked)
        per_motion[m] = f"{ok}/{len(checked)}"
        sem_pass, sem_total = sem_pass + ok, sem_total + len(checked)
    shaped = [r for r in records if r["shape"] is not None]
    shape_ok = [r for r in shaped if r["shape"]["passed"]]
    humans = [r for r in records if r["clipart"] in HUMANS and r["semantic"] is not None]
    walls = [r["wall_s"] for r in records if r["exit_code"] == 0]
    return {
        "runs": len(records), "frames": args.frames, "size": args.size, "commit": _commit(repo),
        "semantic": {"per_motion": per_motion, "passed": f"{sem_pass}/{sem_total}",
                     "aniclipart_humans": f"{sum(r['semantic']['passed'] for r in humans)}/{len(humans)}"},
        "shape": {"passed": f"{len(shape_ok)}/{len(shaped)}",
                  "failed": sorted(f"{r['clipart']}_{r['motion']}" for r in shaped if not r["shape"]["passed"])},
        "refusals": sorted(f"{r['clipart']}_{r['motion']}: {r['error']}" for r in records if r["exit_code"] != 0),
        "median_wall_s": round(statistics.median(walls), 2) if walls else None,
    }


def table(records: list[dict[str, Any]], motions: list[str]) -> str:
    """Markdown clipart × motion table: semantic verdict, shape verdict with its worst stretch and far area."""
    names = list(dict.fromkeys(r["clipart"] for r in records))
    cell: dict[tuple[str, str], str] = {}
    for r in records:
        if r["exit_code"] != 0:
            cell[r["clipart"], r["motion"]] = f"exit {r['exit_code']}"
            continue
        sem = "–" if r["semantic"] is None else "✓" if r["semantic"]["passed"] else "✗ " + ", ".join(
            f.split(" >=")[0].split(" <")[0] for f in r["semantic"]["failures"])
        sh = r["shape"] or {}
        worst = sh.get("worst", {})
        kept = "kept" if sh.get("passed") else "BROKEN"
        cell[r["clipart"], r["motion"]] = (f"{sem} · {kept} (flip {worst.get('bad_faces', '?')}, "
                                           f"×{worst.get('stretch', '?')}, far {worst.get('far_area', '?')})")
    lines = ["| clipart | " + " | ".join(motions) + " |", "|---" * (len(motions) + 1) + "|"]
    lines += ["| " + n + " | " + " | ".join(cell.get((n, m), "") for m in motions) + " |" for n in names]
    return "\n".join(lines) + "\n"


def _commit(repo: Path) -> str | None:
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "-uno", "--", "src"],
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty src" if dirty else "")


def build_parser(repo: Path) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("extra", nargs="*", type=Path, help="more SVG files (shape check only)")
    parser.add_argument("--human", action="append", type=Path, default=[],
                        help="an AniClipart human (13 keypoints in UniPose order) with its rig files; repeatable")
    parser.add_argument("--out", type=Path, default=repo / "runs" / "motion_quality")
    parser.add_argument("--shared", type=Path, default=repo.parent / "shared" / "cliparts",
                        help="folder of the AniClipart samples (default ../shared/cliparts)")
    parser.add_argument("--cliparts", nargs="*", help="only these default cliparts (names)")
    parser.add_argument("--no-defaults", action="store_true", help="only the extra and --human files")
    parser.add_argument("--motions", nargs="*", default=list(MOTIONS), choices=MOTIONS)
    parser.add_argument("--frames", type=int, default=16)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (each uses 1 torch thread)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    parser.add_argument("--auto-rig", action="store_true",
                        help="pass --auto-rig to every run (the semantic check then applies to --human files only)")
    parser.add_argument("--reuse", action="store_true", help="score the runs of an earlier OUT without running them")
    return parser


def main(argv: list[str] | None = None) -> int:
    repo = _repo_root()
    args = build_parser(repo).parse_args(argv)
    cases = [] if args.no_defaults else default_cases(repo, args.shared)
    if args.cliparts:
        cases = [c for c in cases if c.name in args.cliparts]
    if args.auto_rig:
        cases = [Case(c.name, c.svg, None) for c in cases]
    cases += [Case(p.stem.removesuffix("_scaled"), p, None, human_file=True) for p in args.human]
    cases += [Case(p.stem, p, None) for p in args.extra]
    missing = [str(c.svg) for c in cases if not c.svg.is_file()]
    if missing:
        raise SystemExit(f"motion_quality: no such clipart: {', '.join(missing)}")
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(c, m) for c in cases for m in args.motions]
    if args.reuse:
        earlier = json.loads((args.out / "results.json").read_text(encoding="utf-8"))["runs"]
        by_key = {(r["clipart"], r["motion"]): r for r in earlier}
        raw = [by_key[c.name, m] for c, m in jobs if (c.name, m) in by_key]
    else:
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            raw = list(pool.map(lambda job: run_one(job[0], job[1], args), jobs))
    case_of = {c.name: c for c in cases}
    records = [score(r, case_of[r["clipart"]], args.out) for r in raw]
    summary = summarise(records, args, repo)
    (args.out / "results.json").write_text(json.dumps({"summary": summary, "runs": records}, indent=1) + "\n",
                                           encoding="utf-8")
    (args.out / "table.md").write_text(table(records, args.motions), encoding="utf-8")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
