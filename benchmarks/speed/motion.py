"""Speed of the temporal correction and of the whole posing chain (prints JSON).

Cases: the blob mesh of :mod:`benchmarks.speed.deform` (:func:`make_benchmark_mesh`)
at about 500 and 2000 faces, 10 keypoints, 24 frames, float32 on the CPU.
For each case:

* ``temporal_fwd_bwd_s``: :class:`TemporalCorrection` forward + backward;
* ``chain_fwd_bwd_s``: Bézier → posing solve → Jacobians → temporal → final
  solve, forward + backward of a loss on the final vertices;
* ``chain_no_temporal_fwd_bwd_s``: the same chain in the ablation (no temporal);

each the median (and min) of ``--repeats`` runs after one warm-up. The machine's
1-minute load average is reported because other processes skew CPU timings.

Usage: ``python -m benchmarks.speed.motion [--faces 500 2000] [--frames 24] [--repeats 5] [--threads T]``
"""

from __future__ import annotations

import argparse
import os
from typing import Callable

import torch

from benchmarks._lib.machine import machine_info
from benchmarks._lib.report import print_json
from benchmarks._lib.timing import median_and_min_s
from benchmarks.speed.deform import make_benchmark_mesh
from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.motion.motion_model import MotionModel
from flexiclip.motion.temporal_correction import TemporalConfig, TemporalCorrection, face_context
from flexiclip.motion.trajectory_mlp import BezierTrajectoryMLP, TrajectoryConfig

SIZE = 256


def run_case(num_faces: int, num_frames: int, repeats: int, posing_iterations: int = 5) -> dict[str, object]:
    """Time one mesh size; returns a JSON-ready dict."""
    torch.manual_seed(0)
    mesh = make_benchmark_mesh(num_faces, num_keypoints=10, size=SIZE)
    solver = PoissonSolver(mesh)
    rest = torch.tensor(mesh.vertices, dtype=torch.float32)
    faces = torch.tensor(mesh.faces)
    keypoints = rest[torch.tensor(mesh.keypoint_ids)]
    temporal = TemporalCorrection(TemporalConfig())
    trajectory = BezierTrajectoryMLP(keypoints, SIZE, TrajectoryConfig(init_scale=1.0))
    model = MotionModel(solver, trajectory, temporal, rest, faces, num_frames, SIZE, posing_iterations)
    ablation = MotionModel(solver, trajectory, None, rest, faces, num_frames, SIZE, posing_iterations)

    ctx = face_context(rest, faces, SIZE)
    with torch.no_grad():
        jac_spatial = model().jac_spatial
    jac_spatial.requires_grad_(True)

    def temporal_step() -> None:
        temporal.zero_grad(set_to_none=True)
        temporal(jac_spatial, ctx).square().sum().backward()

    def chain_step(m: MotionModel) -> Callable[[], None]:
        def step() -> None:
            m.zero_grad(set_to_none=True)
            m().vertices.square().mean().backward()

        return step

    def chain_forward() -> None:
        with torch.no_grad():
            model()

    return {
        "faces": mesh.num_faces,
        "vertices": mesh.num_vertices,
        "keypoints": int(len(mesh.keypoint_ids)),
        "frames": num_frames,
        "temporal_fwd_bwd_s": median_and_min_s(temporal_step, repeats),
        "chain_fwd_bwd_s": median_and_min_s(chain_step(model), repeats),
        "chain_forward_no_grad_s": median_and_min_s(chain_forward, repeats),
        "chain_no_temporal_fwd_bwd_s": median_and_min_s(chain_step(ablation), repeats),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, nargs="+", default=[500, 2000])
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    parser.add_argument("--posing-iterations", type=int, default=5, help="rotation-aware posing (run default 5)")
    args = parser.parse_args()
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    result = {
        "benchmark": "motion",
        "device": "cpu",
        "dtype": "float32",
        "machine": machine_info(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "posing_iterations": args.posing_iterations,
        "cases": [run_case(f, args.frames, args.repeats, args.posing_iterations) for f in args.faces],
    }
    print_json(result)


if __name__ == "__main__":
    main()
