"""Do retargeted motion files turn the drawing's limbs as in the clip? (issue 21)

Runs ``flexiclip animate CLIP --motion FILE --frames F --size S --threads 1`` (the
defaults otherwise) as subprocesses and scores each finished run with the
acceptance metric :func:`flexiclip.mocap.accuracy.follow_error`: at the run's
frames, every mapped limb bone whose frontal projection does not degenerate must
turn as in the clip, within 10 deg mean and by at most 0.4x the error of a rig that
stays still (absolute directions, the default; the same on turns since frame 0 is
recorded as ``turn_error_deg``). Shapes are checked with :mod:`flexiclip.metrics.shape_integrity`.

Motions: the bundled clips (``punch``, ``jumping_jack``, ``wave_hello``), generated
BVH clips in three joint-name families (CMU ``XYZ``, Rokoko ``YXZ``, ``mixamorig:``
``ZXY``), and OpenPose / COCO files made from a clip's frontal projection.
Cliparts: Pip and the AniClipart humans of ``../shared/cliparts`` when present.

    python -m benchmarks.quality.mocap_retarget --out runs/mocap --cliparts pip woman_wave --motions punch cmu

Writes ``OUT/results.json`` and ``OUT/sheets/<clipart>_<motion>.png``; prints the summary as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks._lib.paths import EXAMPLES, SHARED_CLIPARTS
from benchmarks._lib.pose_files import frontal_points, write_coco, write_openpose
from flexiclip.clipart.load import load
from flexiclip.metrics.shape_integrity import run_shape_integrity
from flexiclip.mocap.accuracy import follow_error
from flexiclip.mocap.clip import sample_clip
from flexiclip.mocap.library import CLIPS, CLIPS_DIR
from flexiclip.mocap.load import load_clip
from flexiclip.mocap.synth import bvh_text
from flexiclip.rig.body_labels import body_of

_CLI = "import sys; from flexiclip.cli import main; sys.exit(main())"
HUMANS = ("woman_wave", "man_jump", "man_rap", "man_dance")
GENERATED = {"cmu": ("cmu", "", "XYZ"), "rokoko": ("rokoko", "", "YXZ"), "mixamorig": ("mixamo", "mixamorig:", "ZXY")}
POSE_FILES = ("openpose", "coco")


def swing(frames: int = 48) -> list[dict]:
    """Both arms and legs swing in the frontal plane at different rates; the hips bob."""
    out = []
    for i in range(frames):
        u = 2 * math.pi * i / (frames - 1)
        out.append({"l_arm": (0.0, 0.0, -60 + 50 * math.sin(u)), "r_arm": (0.0, 0.0, 60 + 40 * math.sin(2 * u)),
                    "l_forearm": (0.0, 0.0, 40 * math.sin(u) ** 2), "r_forearm": (0.0, 0.0, -30 * math.sin(u)),
                    "l_upleg": (0.0, 0.0, 15 * math.sin(u)), "r_upleg": (0.0, 0.0, -10 * math.sin(u)),
                    "l_leg": (0.0, 0.0, -10 * math.sin(u) ** 2), "root": (0.0, -3 * math.sin(u) ** 2, 0.0)})
    return out


def motion_file(name: str, folder: Path) -> Path:
    """The motion file of ``name``: a bundled clip, a generated BVH or a 2D pose file of the swing."""
    if name in CLIPS:
        return CLIPS_DIR / CLIPS[name][0]
    folder.mkdir(parents=True, exist_ok=True)
    if name in GENERATED:
        family, prefix, order = GENERATED[name]
        path = folder / f"{name}.bvh"
        path.write_text(bvh_text(swing(), family=family, prefix=prefix, order=order), encoding="utf-8")
        return path
    clip = load_clip(motion_file("cmu", folder))
    if name == "openpose":
        return write_openpose(folder / "openpose", frontal_points(clip, "body_25"))
    return write_coco(folder / "coco.json", frontal_points(clip, "coco_17"))


def clipart(name: str) -> Path:
    return EXAMPLES / "pip.svg" if name == "pip" else SHARED_CLIPARTS / name / f"{name}_scaled.svg"


def run_one(name: str, motion: str, args: argparse.Namespace) -> dict[str, Any]:
    """Animate, then score: the record of one clipart × motion."""
    svg, path = clipart(name), motion_file(motion, args.out / "motions")
    run_dir = args.out / "runs" / f"{name}_{motion}"
    cmd = [sys.executable, "-c", _CLI, "animate", str(svg), "--motion", str(path), "--frames", str(args.frames),
           "--size", str(args.size), "--out", str(run_dir), "--threads", "1", "--no-progress", "--overwrite"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=args.timeout, check=False)
    record: dict[str, Any] = {"clipart": name, "motion": motion, "exit_code": proc.returncode,
                              "wall_s": round(time.perf_counter() - start, 1)}
    if proc.returncode != 0:
        record["error"] = (proc.stderr.strip().splitlines() or [""])[-1]
        return record
    traj = json.loads((run_dir / "trajectories.json").read_text(encoding="utf-8"))
    kp = np.asarray(traj["keypoints"], dtype=np.float64) * args.size / traj["size"][0]
    c = load(svg, size=args.size)
    body = body_of(c.rig, mask=c.alpha > 0.5, size=c.size)
    clip = sample_clip(load_clip(path), kp.shape[0])
    err = follow_error(kp, c.rig.keypoints, body, clip)
    turns = follow_error(kp, c.rig.keypoints, body, clip, relative=True)
    record.update(error_deg=round(err.error, 3), still_deg=round(err.still, 3), ratio=round(err.ratio, 4),
                  turn_error_deg=round(turns.error, 3), turn_still_deg=round(turns.still, 3),
                  bones=err.bones, passed=bool(err.bones == 0 or (err.error < 10.0 and err.ratio <= 0.4)),
                  shape=run_shape_integrity(run_dir).to_dict().get("passed"))
    (args.out / "sheets").mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run_dir / "contact_sheet.png", args.out / "sheets" / f"{name}_{motion}.png")
    return record


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("runs/mocap_retarget"))
    p.add_argument("--cliparts", nargs="+", default=["pip", *[h for h in HUMANS if clipart(h).is_file()]])
    p.add_argument("--motions", nargs="+", default=[*CLIPS, *GENERATED, *POSE_FILES])
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--timeout", type=float, default=900.0)
    args = p.parse_args(argv)
    records = [run_one(c, m, args) for c in args.cliparts for m in args.motions]
    scored = [r for r in records if "ratio" in r]
    summary = {"runs": len(records), "passed": sum(bool(r.get("passed")) for r in records),
               "shapes_kept": sum(bool(r.get("shape")) for r in scored),
               "mean_error_deg": round(float(np.mean([r["error_deg"] for r in scored])), 3) if scored else None,
               "frames": args.frames, "size": args.size, "threads": 1, "records": records}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
