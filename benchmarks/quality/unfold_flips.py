"""Does ``flip_free_refine`` unfold the posing of a 110° limb raise? (exact posing, no training)

For each clipart the raise-and-wave key poses of :mod:`benchmarks.quality.key_poses` are interpolated to
``--frames`` frames and posed exactly as ``animate`` poses them (``g(I, K, p)``, then
``--iterations`` nearest-rotation re-solves), then refined by
:func:`flexiclip.deform.flip_free_refine.flip_free_refine`. Prints one JSON object per
clipart: flipped face-frames at the key frames and in all frames, before and after,
the largest keypoint error after (px), the largest vertex move (px) and the seconds.

    python -m benchmarks.quality.unfold_flips --threads 1
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks._lib.paths import EXAMPLES, SHARED_CLIPARTS
from benchmarks.quality.key_poses import raise_and_wave, signed_areas
from flexiclip.clipart.load import load
from flexiclip.deform.flip_free_refine import flip_free_refine
from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.guidance.keyframes import interpolate_poses
from flexiclip.mesh.build_mesh import build_mesh
from flexiclip.mesh.nearest_rotation import nearest_rotation


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cliparts", nargs="*", default=None, help="SVG paths (default: Pip, bundled and shared cliparts)")
    p.add_argument("--angle", type=float, default=110.0)
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--frames", type=int, default=24)
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    paths = [Path(c) for c in args.cliparts] if args.cliparts else (
        [EXAMPLES / "pip.svg"] + sorted((EXAMPLES / "cliparts").glob("*.svg"))
        + [q for q in (SHARED_CLIPARTS / "man_jump" / "man_jump_scaled.svg",
                       SHARED_CLIPARTS / "woman_wave" / "woman_wave_scaled.svg") if q.exists()])
    for path in paths:
        clip = load(path, size=args.size)
        times, poses, _ = raise_and_wave(clip.rig.keypoints, clip.rig.edges, args.angle)
        mesh = build_mesh(clip)
        solver = PoissonSolver(mesh)
        faces = np.asarray(mesh.faces)
        rest_sign = np.sign(signed_areas(mesh.vertices, faces))
        frames = interpolate_poses(times, poses, args.frames, False)
        keys = np.round(times * (args.frames - 1)).astype(int)
        kp = torch.as_tensor(frames, dtype=torch.float64)
        posed = solver.solve(solver.rest_jacobians(torch.float64), kp)
        for _ in range(args.iterations):
            posed = solver.solve(nearest_rotation(solver.jacobians(posed)), kp)
        t0 = time.perf_counter()
        refined = flip_free_refine(posed, torch.as_tensor(mesh.vertices), torch.as_tensor(faces),
                                   torch.as_tensor(np.asarray(mesh.handle_vertex), dtype=torch.int64))
        seconds = time.perf_counter() - t0
        before = np.sign(signed_areas(posed.numpy(), faces)) != rest_sign[None]
        after = np.sign(signed_areas(refined.numpy(), faces)) != rest_sign[None]
        err = np.linalg.norm(refined.numpy()[:, np.asarray(mesh.keypoint_ids)] - frames, axis=-1)
        print(json.dumps({"clipart": path.stem, "faces": int(faces.shape[0]),
                          "flipped_keys_before": int(before[keys].sum()), "flipped_before": int(before.sum()),
                          "flipped_keys_after": int(after[keys].sum()), "flipped_after": int(after.sum()),
                          "keypoint_err_max": round(float(err.max()), 4),
                          "max_move": round(float((refined - posed).norm(dim=-1).max()), 2),
                          "seconds": round(seconds, 1), "threads": args.threads}), flush=True)


if __name__ == "__main__":
    main()
