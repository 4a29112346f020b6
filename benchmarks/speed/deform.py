"""Speed of the deformation stack: operators, PoissonSolver, ARAP baseline.

Run ``python -m benchmarks.speed.deform`` from the repository root (with the package
installed, or ``src`` on ``PYTHONPATH``); it prints one JSON object::

    {"machine": {...}, "config": {...}, "results": {"<entry>": [ {...}, ... ]}}

Times are medians over repeats, in milliseconds. Inputs are float32 (the library
default); the factors are float64. Other benchmarks can reuse
:func:`make_benchmark_mesh`, and add entries to :data:`ENTRIES` (name → function of the
run settings returning a list of JSON-able rows).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any
from collections.abc import Callable

import numpy as np
import torch
import triangle

from benchmarks._lib.machine import machine_info
from benchmarks._lib.report import print_json
from benchmarks._lib.timing import median_ms
from flexiclip.deform.arap import ARAPDeformer
from flexiclip.deform.poisson_solver import PoissonSolver
from flexiclip.mesh.jacobians import jacobians, rest_edge_inverse
from flexiclip.mesh.mesh import Mesh

Row = dict[str, Any]


def _blob_polygon(num_boundary: int, size: float) -> np.ndarray:
    """A smooth irregular blob centred on a ``size`` px canvas, ``(num_boundary, 2)``."""
    t = np.linspace(0, 2 * np.pi, num_boundary, endpoint=False)
    r = 0.36 * size * (1.0 + 0.18 * np.sin(3 * t) + 0.08 * np.cos(5 * t + 0.4))
    return np.stack([size / 2 + r * np.cos(t), size / 2 + 0.85 * r * np.sin(t)], axis=1)


def _triangulate(boundary: np.ndarray, keys: np.ndarray, max_area: float) -> tuple[np.ndarray, np.ndarray]:
    n = len(boundary)
    seg = np.stack([np.arange(n), (np.arange(n) + 1) % n], axis=1)
    out = triangle.triangulate({"vertices": np.vstack([boundary, keys]), "segments": seg}, f"pq30a{max_area:.6f}")
    v, f = out["vertices"].astype(np.float64), out["triangles"].astype(np.int64)
    e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    flip = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    f[flip] = f[flip][:, [0, 2, 1]]
    return v, f


def make_benchmark_mesh(num_faces: int, num_keypoints: int = 10, size: float = 256.0, seed: int = 0) -> Mesh:
    """A blob mesh with about ``num_faces`` faces and keypoints as handle vertices.

    Parameters
    ----------
    num_faces : int
        Target face count (met within ~15 %).
    num_keypoints : int
        Keypoints scattered inside the blob; each is a mesh vertex and a handle.
    size : float
        Canvas size in pixels.
    seed : int
        Seed of the keypoint placement.

    Returns
    -------
    Mesh
        One layer, no bound SVG points.
    """
    boundary = _blob_polygon(max(16, int(2.2 * np.sqrt(num_faces))), size)
    rng = np.random.default_rng(seed)
    ang = rng.uniform(0, 2 * np.pi, num_keypoints)
    rad = np.sqrt(rng.uniform(0.02, 0.5, num_keypoints)) * 0.3 * size
    keys = np.stack([size / 2 + rad * np.cos(ang), size / 2 + 0.85 * rad * np.sin(ang)], axis=1)
    x, y = boundary[:, 0], boundary[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    max_area = 2.0 * area / num_faces
    for _ in range(4):  # the quality constraint adds triangles; correct the area bound
        v, f = _triangulate(boundary, keys, max_area)
        if abs(len(f) - num_faces) < 0.1 * num_faces:
            break
        max_area *= len(f) / num_faces
    ids = np.arange(len(boundary), len(boundary) + num_keypoints, dtype=np.int64)
    return Mesh(
        vertices=v, faces=f, keypoint_ids=ids, handle_vertex=ids.copy(),
        handle_keypoint=np.arange(num_keypoints, dtype=np.int64),
        handle_offset=np.zeros((num_keypoints, 2)), face_layer=np.zeros(len(f), np.int64),
    )


def _frames(mesh: Mesh, n: int, seed: int = 0) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    kp = torch.tensor(mesh.vertices[mesh.keypoint_ids], dtype=torch.float32)
    return kp + 10.0 * torch.randn(n, len(kp), 2, generator=gen)


def _backward_ms(solver: PoissonSolver, jac: torch.Tensor, targets: torch.Tensor, repeats: int) -> float:
    """Median time of the backward pass alone (one adjoint solve + transposed products)."""
    times = []
    for _ in range(repeats + 1):
        j, t = jac.clone().requires_grad_(), targets.clone().requires_grad_()
        out = solver.solve(j, t)
        grad = torch.ones_like(out)
        start = time.perf_counter()
        out.backward(grad)
        times.append(time.perf_counter() - start)
    return round(1e3 * statistics.median(times[1:]), 3)


def _poisson_rows(mesh: Mesh, backend: str, frames: list[int], repeats: int) -> list[Row]:
    factor_ms = median_ms(lambda: PoissonSolver(mesh, backend=backend), repeats)
    solver = PoissonSolver(mesh, backend=backend)
    faces = torch.from_numpy(mesh.faces)
    inv = rest_edge_inverse(torch.tensor(mesh.vertices, dtype=torch.float32), faces)
    rows = []
    for n in frames:
        targets = _frames(mesh, n)
        jac = solver.rest_jacobians(torch.float32)[None].repeat(n, 1, 1, 1)
        with torch.no_grad():
            fwd = median_ms(lambda: solver.solve(jac, targets), repeats)  # noqa: B023
        verts = solver.solve(jac, targets).detach().requires_grad_()
        jac_fb = median_ms(lambda: jacobians(verts, inv, faces).square().sum().backward(), repeats)  # noqa: B023
        rows.append({
            "backend": solver.backend, "V": mesh.num_vertices, "F": mesh.num_faces,
            "M": solver.num_keypoints, "N": n, "factor_ms": factor_ms, "forward_ms": fwd,
            "backward_ms": _backward_ms(solver, jac, targets, repeats), "jacobians_fwd_bwd_ms": jac_fb,
        })
    return rows


def bench_poisson(settings: Row) -> list[Row]:
    """Factorisation, batched forward solve, backward and Jacobians per mesh size / N.

    The first backend runs at every ``frames``; the others at ``compare_frames``.
    """
    rows = []
    for num_faces in settings["faces"]:
        mesh = make_benchmark_mesh(num_faces)
        for i, backend in enumerate(settings["backends"]):
            frames = settings["frames"] if i == 0 else settings["compare_frames"]
            rows += _poisson_rows(mesh, backend, frames, settings["repeats"])
    return rows


def bench_arap(settings: Row) -> list[Row]:
    """ARAP prefactorisation, forward and forward+backward per mesh size / N."""
    rows = []
    for num_faces in settings["faces"]:
        mesh = make_benchmark_mesh(num_faces)
        build_ms = median_ms(lambda: ARAPDeformer(mesh), settings["repeats"], 0)  # noqa: B023
        arap = ARAPDeformer(mesh)
        for n in settings["frames"]:
            targets = _frames(mesh, n)
            with torch.no_grad():
                fwd = median_ms(lambda: arap(targets), settings["repeats"])  # noqa: B023

            def fwd_bwd() -> None:
                t = targets.clone().requires_grad_()  # noqa: B023
                arap(t).square().sum().backward()  # noqa: B023

            rows.append({
                "backend": arap.backend, "V": mesh.num_vertices, "F": mesh.num_faces, "N": n,
                "build_ms": build_ms, "forward_ms": fwd,
                "forward_backward_ms": median_ms(fwd_bwd, settings["repeats"]),
            })
    return rows


#: Registry of benchmark entries; add more (e.g. temporal module, whole chain).
ENTRIES: dict[str, Callable[[Row], list[Row]]] = {"poisson": bench_poisson, "arap": bench_arap}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, nargs="+", default=[500, 2000, 8000])
    parser.add_argument("--frames", type=int, nargs="+", default=[12, 24, 48])
    parser.add_argument("--backends", nargs="+", default=["native", "cholespy", "scipy"],
                        help="the first runs at every --frames, the others at --compare-frames")
    parser.add_argument("--compare-frames", type=int, nargs="+", default=[24])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=None,
                        help="torch intra-op threads (default: torch's choice); 1 is steadier on a busy machine")
    parser.add_argument("--only", nargs="+", choices=sorted(ENTRIES), default=sorted(ENTRIES))
    args = parser.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    settings: Row = {"faces": args.faces, "frames": args.frames, "backends": args.backends,
                     "compare_frames": args.compare_frames,
                     "repeats": args.repeats, "dtype": "float32"}
    start = time.perf_counter()
    results = {name: ENTRIES[name](settings) for name in args.only}
    report = {"machine": machine_info(), "config": settings, "results": results,
              "total_s": round(time.perf_counter() - start, 2)}
    print_json(report, indent=1)


if __name__ == "__main__":
    main()
