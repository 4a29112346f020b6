"""Are key poses reached? A limb raised ~110°, waved twice and lowered (7 key poses).

For each clipart: the limb is the one ``wave`` picks (or ``--limb TIP`` by its tip
keypoint), rotated rigidly about its base by ``--angle`` degrees (outwards and up),
then swung ±20° about the raised pose twice and lowered: key poses
``rest, raised, +, −, +, −, rest`` at ``t = k / 6``. The clip is animated with
keyframes guidance (24 frames at 128², 300 steps by default) in each setting
and scored from the run folder, as the acceptance test does:

* ``key_err_mean`` / ``key_err_max``: over the key frames ``round(t (N − 1))``, the
  mean (and the largest) over the limb's keypoints of the distance between
  ``trajectories.json`` and the key pose, px; the reported mean is over keys;
* ``flipped``: triangles whose signed area has the opposite sign of the rest
  mesh's, in any frame of ``meshes.npz`` (count, and fraction of all face-frames).

Settings: ``k1`` = one Bézier per keypoint, no keypoint term and no warm start
(the first release), ``no_fit`` = the defaults without the least-squares warm
start, ``default`` = the current defaults (segments from the key poses, key
times snapped to frames, warm start, keypoint term on). Prints one JSON object per run and a summary.

    python -m benchmarks.quality.key_poses --threads 1 --out runs/key_poses
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks._lib.paths import EXAMPLES, SHARED_CLIPARTS
from flexiclip.clipart.load import load
from flexiclip.guidance.keyframes import keyframes_json
from flexiclip.rig.limb_chains import limb_chains, rotate_about, wave_limb
from flexiclip.train.animate import animate
from flexiclip.train.config import RunConfig


def raise_and_wave(rest: np.ndarray, edges: np.ndarray, angle_deg: float, tip: int | None = None,
                   swing_deg: float = 20.0) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Key times ``(7,)``, poses ``(7, M, 2)`` and the moving keypoints of the test motion."""
    limbs = limb_chains(edges, rest.shape[0])
    limb = next(lb for lb in limbs if lb.tip == tip) if tip is not None else wave_limb(rest, limbs)
    side = 1.0 if rest[limb.tip, 0] >= rest[:, 0].mean() else -1.0
    up = -side * math.radians(angle_deg)  # right side turns anticlockwise on screen to rise
    moving = list(limb.chain)

    def turned(angle: float) -> np.ndarray:
        pose = rest.copy()
        pose[moving] = rotate_about(rest[moving], rest[limb.base], angle)
        return pose

    s = math.radians(swing_deg)
    poses = [rest, turned(up), turned(up + s), turned(up - s), turned(up + s), turned(up - s), rest]
    return np.linspace(0.0, 1.0, 7), np.stack(poses), moving


def signed_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``(..., V, 2)``, ``(F, 3)`` → ``(..., F)`` signed triangle areas."""
    a, b, c = v[..., f[:, 0], :], v[..., f[:, 1], :], v[..., f[:, 2], :]
    return 0.5 * ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))


def score(run: Path, times: np.ndarray, poses: np.ndarray, moving: list[int]) -> dict:
    """Key-pose errors (px) and flipped triangles of a finished run folder."""
    traj = np.asarray(json.loads((run / "trajectories.json").read_text())["keypoints"])
    n = traj.shape[0]
    frames = np.round(times * (n - 1)).astype(int)
    errs = np.linalg.norm(traj[frames][:, moving] - poses[:, moving], axis=-1)  # (K, L)
    meshes = np.load(run / "meshes.npz")
    rest_sign = np.sign(signed_areas(meshes["rest"], meshes["faces"]))
    flips = np.sign(signed_areas(meshes["vertices"], meshes["faces"])) != rest_sign[None]
    return {"key_err_mean": float(errs.mean(axis=1).mean()), "key_err_max_key": float(errs.mean(axis=1).max()),
            "key_err_max": float(errs.max()), "flipped": int(flips.sum()), "flipped_frac": float(flips.mean())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cliparts", nargs="*", default=None, help="SVG paths (default: Pip, man_jump, woman_wave)")
    p.add_argument("--angle", type=float, default=110.0)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--settings", nargs="*", default=["k1", "default"])
    p.add_argument("--posing-iterations", type=int, default=None)
    p.add_argument("--keypoint-weight", type=float, default=None,
                   help="override optim.keypoint_weight (default setting)")
    p.add_argument("--key-frame-weight", type=float, default=None, help="override optim.key_frame_weight")
    p.add_argument("--plateau-patience", type=int, default=None,
                   help="override optim.plateau_patience (0 = no early stop)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default="runs/key_poses")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    paths = [Path(c) for c in args.cliparts] if args.cliparts else [
        EXAMPLES / "pip.svg", SHARED_CLIPARTS / "man_jump" / "man_jump_scaled.svg",
        SHARED_CLIPARTS / "woman_wave" / "woman_wave_scaled.svg"]
    rows = []
    for path in paths:
        clip = load(path, size=args.size)
        times, poses, moving = raise_and_wave(clip.rig.keypoints, clip.rig.edges, args.angle)
        keyfile = Path(args.out) / f"{path.stem}_keys.json"
        keyfile.parent.mkdir(parents=True, exist_ok=True)
        keyfile.write_text(json.dumps(keyframes_json(times, poses, False, args.size)))
        for setting in args.settings:
            run = Path(args.out) / f"{path.stem}_{setting}"
            cfg = RunConfig(clipart=str(path), out=str(run), size=args.size, frames=args.frames, device="cpu",
                            guidance="keyframes", keyframes=str(keyfile))
            cfg.optim.steps = args.steps
            if args.posing_iterations is not None:
                cfg.posing_iterations = args.posing_iterations
            if args.keypoint_weight is not None:
                cfg.optim.keypoint_weight = args.keypoint_weight
            if args.key_frame_weight is not None:
                cfg.optim.key_frame_weight = args.key_frame_weight
            if args.plateau_patience is not None:
                cfg.optim.plateau_patience = args.plateau_patience
            if setting == "k1":
                cfg.trajectory.segments, cfg.optim.keypoint_weight, cfg.optim.fit_key_poses = 1, 0.0, False
            if setting == "no_fit":
                cfg.optim.fit_key_poses = False
            t0 = time.perf_counter()
            animate(cfg, progress=False)
            seconds = round(time.perf_counter() - t0, 1)
            row = {"clipart": path.stem, "setting": setting, "angle": args.angle, "seconds": seconds,
                   **score(run, times, poses, moving)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(json.dumps({"summary": {s: {k: float(np.mean([r[k] for r in rows if r["setting"] == s]))
                                      for k in ("key_err_mean", "key_err_max", "flipped_frac")}
                                  for s in args.settings}, "threads": args.threads}), file=sys.stdout)


if __name__ == "__main__":
    main()
