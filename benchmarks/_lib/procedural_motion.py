"""Procedural target motions for any rigged clipart (shared by the benchmarks).

Every motion is a ``(N, M, 2)`` array of keypoint positions in canvas pixels
whose frame 0 is the rest pose (the rig's own keypoints), so it can be

* written as a keyframes file (:func:`poses_to_keyframes`, the format of
  :mod:`flexiclip.guidance.keyframes`, absolute ``"keypoints"`` per key) and
  used with ``guidance="keyframes"``, or
* deformed with :class:`~flexiclip.deform.arap.ARAPDeformer` and rendered with
  :class:`~flexiclip.render.mesh_renderer.MeshRenderer` (:func:`render_poses`)
  into a target video for ``guidance="target"``.

Motions (``u = t / (N − 1)`` is the clip time in [0, 1]; all are periodic:
frame ``N − 1`` equals frame 0):

``sway``
    every keypoint rotates by ``θ(u) = angle · sin(2π u)`` about the *base*, the
    lowest keypoint (largest y); default ±6°.
``jump``
    a vertical parabola of ``height`` px at 256 px (scaled with the canvas)
    between ``u = 0.1`` and ``0.7``, then a squash at landing: y shrinks towards
    the base by ``squash · sin(π s)`` and x widens by half that (``s`` runs over
    ``u ∈ [0.7, 0.95]``); default 16 px at 256 px, 8 % squash.
``wave``
    the chain of keypoints ending in the leaf farthest from the rig's centre (the
    keypoint centroid) rotates about its root joint (the first joint met that is
    not a plain chain link) by ``angle · sin(2π cycles u)``; the rest stays.
    Default ±20°, 1 cycle (chosen when a keypoint moved on ONE cubic Bézier per
    clip; with ``--segments`` / key-pose-derived segments more cycles can be followed).

The built-in motions users get (``flexiclip animate --motion``) are
:mod:`flexiclip.motion.presets`, key poses made of rigid limb rotations; these
dense per-frame motions stay here as benchmark targets (jump's squash here is a
non-rigid scale, which a target video may have).

:func:`add_jitter` adds independent per-frame Gaussian offsets to each keypoint
(frame 0 untouched) for the temporal-noise study.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

MOTIONS = ("sway", "jump", "wave")
"""Names accepted by :func:`make_motion`."""

REFERENCE_SIZE = 256
"""Canvas size the pixel amplitudes refer to (they scale with the canvas)."""


# --------------------------------------------------------------------- helpers
# Rigid rotations and the skeleton graph live in the package (the built-in motions
# of ``flexiclip animate --motion`` use them too).
from benchmarks._lib.paths import SHARED_CLIPARTS  # noqa: E402
from flexiclip.rig.limb_chains import rotate_about  # noqa: E402
from flexiclip.rig.limb_chains import skeleton_adjacency as _adjacency  # noqa: E402


def clip_times(frames: int) -> np.ndarray:
    """``(N,)`` clip times ``u_t = t / (N − 1)``."""
    if frames < 2:
        raise ValueError(f"a motion needs at least 2 frames, got {frames}")
    return np.linspace(0.0, 1.0, frames)


def base_point(rest: np.ndarray) -> np.ndarray:
    """The lowest keypoint (largest y; the first one on ties), ``(2,)``."""
    rest = np.asarray(rest, dtype=np.float64)
    return rest[int(np.argmax(rest[:, 1]))].copy()


# --------------------------------------------------------------------- motions
def sway(rest: np.ndarray, frames: int, angle_deg: float = 6.0) -> np.ndarray:
    """All keypoints rotate ``±angle_deg`` about the base, one sine period.

    Parameters
    ----------
    rest : np.ndarray
        ``(M, 2)`` rest keypoints, canvas pixels.
    frames : int
        ``N``.
    angle_deg : float
        Largest rotation in degrees (reached at ``u = 1/4`` and ``3/4``).

    Returns
    -------
    np.ndarray
        ``(N, M, 2)`` poses; frame 0 and frame ``N − 1`` are the rest pose.
    """
    u = clip_times(frames)
    angles = math.radians(angle_deg) * np.sin(2.0 * math.pi * u)
    angles[[0, -1]] = 0.0  # exactly the rest pose (sin(2π) is 2e-16, not 0)
    return rotate_about(rest, base_point(rest), angles)


def jump(rest: np.ndarray, frames: int, height_px: float = 16.0, squash: float = 0.08,
         size: int = REFERENCE_SIZE) -> np.ndarray:
    """A jump: rise and fall (parabola) then a squash at landing.

    Parameters
    ----------
    rest : np.ndarray
        ``(M, 2)`` rest keypoints.
    frames : int
        ``N``.
    height_px : float
        Apex height in pixels on a 256 px canvas (scaled by ``size / 256``).
    squash : float
        Largest relative vertical compression at landing (x widens by half of it).
    size : int
        Canvas size of ``rest``.

    Returns
    -------
    np.ndarray
        ``(N, M, 2)`` poses; frame 0 and frame ``N − 1`` are the rest pose.
    """
    rest = np.asarray(rest, dtype=np.float64)
    u = clip_times(frames)
    air = np.clip((u - 0.1) / 0.6, 0.0, 1.0)
    lift = height_px * size / REFERENCE_SIZE * 4.0 * air * (1.0 - air)  # (N,)
    land = np.clip((u - 0.7) / 0.25, 0.0, 1.0)
    sq = squash * np.sin(math.pi * land)  # (N,)
    base = np.array([rest[:, 0].mean(), rest[:, 1].max()])
    rel = rest[None] - base  # (1, M, 2)
    scale = np.stack([1.0 + 0.5 * sq, 1.0 - sq], -1)[:, None, :]  # (N, 1, 2)
    poses = base + rel * scale
    poses[..., 1] -= lift[:, None]
    poses[[0, -1]] = rest
    return poses


def skeleton_degrees(edges: np.ndarray, num_keypoints: int) -> list[set[int]]:
    """Adjacency sets of the skeleton graph (:func:`flexiclip.rig.limb_chains.skeleton_adjacency`)."""
    return _adjacency(edges, num_keypoints)


def wave_chain(rest: np.ndarray, edges: np.ndarray) -> tuple[list[int], int]:
    """The keypoints that wave and the joint they rotate about.

    Starting at the leaf (skeleton degree 1) farthest from the keypoint centroid,
    walk inwards while the keypoints are plain chain links (degree 2); the first
    keypoint of another degree is the root. When the skeleton is a single path
    (the walk ends at the other leaf), the root is the middle keypoint of the path.

    Parameters
    ----------
    rest : np.ndarray
        ``(M, 2)`` rest keypoints.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.

    Returns
    -------
    chain : list of int
        Moving keypoints, leaf first (the root excluded).
    root : int
        The joint the chain rotates about.

    Raises
    ------
    ValueError
        When the skeleton has no leaf.
    """
    rest = np.asarray(rest, dtype=np.float64)
    adj = skeleton_degrees(edges, rest.shape[0])
    leaves = [i for i, a in enumerate(adj) if len(a) == 1]
    if not leaves:
        raise ValueError("the skeleton has no leaf keypoint to wave")
    dist = np.linalg.norm(rest - rest.mean(0), axis=1)
    leaf = max(leaves, key=lambda i: (dist[i], -i))
    path, prev, node = [leaf], -1, leaf
    while True:
        nxt = [j for j in adj[node] if j != prev]
        prev, node = node, nxt[0]
        path.append(node)
        if len(adj[node]) != 2 or node == leaf:
            break
    if len(adj[node]) == 1:  # a path graph: pivot at its middle
        root_at = len(path) // 2
        return path[:root_at], path[root_at]
    return path[:-1], path[-1]


def wave(rest: np.ndarray, edges: np.ndarray, frames: int, angle_deg: float = 20.0,
         cycles: int = 1) -> np.ndarray:
    """The outermost limb (see :func:`wave_chain`) rotates ``±angle_deg`` about its root.

    Parameters
    ----------
    rest : np.ndarray
        ``(M, 2)`` rest keypoints.
    edges : np.ndarray
        ``(E, 2)`` skeleton edges.
    frames : int
        ``N``.
    angle_deg : float
        Largest rotation in degrees.
    cycles : int
        Back-and-forth swings over the clip.

    Returns
    -------
    np.ndarray
        ``(N, M, 2)`` poses; keypoints off the chain never move.
    """
    rest = np.asarray(rest, dtype=np.float64)
    chain, root = wave_chain(rest, edges)
    u = clip_times(frames)
    angles = math.radians(angle_deg) * np.sin(2.0 * math.pi * cycles * u)
    angles[[0, -1]] = 0.0
    poses = np.repeat(rest[None], frames, axis=0)
    poses[:, chain] = rotate_about(rest[chain], rest[root], angles)
    return poses


def make_motion(name: str, rest: np.ndarray, edges: np.ndarray, frames: int, size: int,
                **options: Any) -> np.ndarray:
    """Motion ``name`` (one of :data:`MOTIONS`) with its default amplitude → ``(N, M, 2)``."""
    makers: dict[str, Callable[[], np.ndarray]] = {
        "sway": lambda: sway(rest, frames, **options),
        "jump": lambda: jump(rest, frames, size=size, **options),
        "wave": lambda: wave(rest, edges, frames, **options),
    }
    if name not in makers:
        raise ValueError(f"unknown motion {name!r}; choose from {', '.join(MOTIONS)}")
    return makers[name]()


def add_jitter(poses: np.ndarray, sigma_px: float, seed: int) -> np.ndarray:
    """Independent Gaussian offsets (std ``sigma_px`` per coordinate) on frames 1..N−1.

    Parameters
    ----------
    poses : np.ndarray
        ``(N, M, 2)`` poses.
    sigma_px : float
        Standard deviation of each coordinate's offset, pixels (0 returns a copy).
    seed : int
        Seed of the NumPy generator.

    Returns
    -------
    np.ndarray
        ``(N, M, 2)`` jittered copy; frame 0 is untouched.
    """
    poses = np.asarray(poses, dtype=np.float64)
    if sigma_px < 0:
        raise ValueError(f"sigma_px must be >= 0, got {sigma_px}")
    noise = np.random.default_rng(seed).normal(0.0, float(sigma_px), size=poses.shape)
    noise[0] = 0.0
    return poses + noise


# ----------------------------------------------------------- files and videos
def poses_to_keyframes(poses: np.ndarray, size: int, description: str = "") -> dict[str, Any]:
    """A keyframes document with one absolute key per frame (``t = i / (N − 1)``; ``i / N`` when
    it loops, the looping clip's time grid, ``flexiclip.motion.clip_time``).

    With a key at every frame time, :func:`flexiclip.guidance.keyframes.interpolate_poses`
    returns ``poses`` exactly at the same frame count. ``loop`` is set when the last
    pose equals the first.
    """
    poses = np.asarray(poses, dtype=np.float64)
    n = poses.shape[0]
    loop = bool(np.allclose(poses[-1], poses[0], atol=1e-9))
    period = n if loop else n - 1
    keys = [{"t": i / period, "keypoints": np.round(p, 6).tolist()} for i, p in enumerate(poses)]
    doc: dict[str, Any] = {"format": "flexiclip-keyframes", "version": 1, "size": int(size), "loop": loop,
                           "keyframes": keys}
    if description:
        doc["description"] = description
    return doc


def write_keyframes(path: Path, poses: np.ndarray, size: int, description: str = "") -> Path:
    """Write :func:`poses_to_keyframes` as JSON to ``path``; returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(poses_to_keyframes(poses, size, description)), encoding="utf-8")
    return path


def render_poses(clipart: Any, mesh: Any, poses: np.ndarray, size: int, supersample: int = 2) -> np.ndarray:
    """ARAP-deform the rest mesh to ``poses`` and render → ``(N, H, W, 3)`` uint8.

    Parameters
    ----------
    clipart : flexiclip.clipart.clipart.Clipart
        The loaded clipart (its layer textures).
    mesh : flexiclip.mesh.mesh.Mesh
        Its rest mesh.
    poses : np.ndarray
        ``(N, M, 2)`` keypoint positions, canvas pixels of ``clipart.size``.
    size : int
        Output side in pixels.
    supersample : int
        Renderer supersampling (2 matches the frames ``animate`` exports).
    """
    import torch

    from flexiclip.deform.arap import ARAPDeformer

    with torch.no_grad():
        verts = ARAPDeformer(mesh)(torch.as_tensor(np.asarray(poses), dtype=torch.float32))
    return render_vertices(clipart, mesh, verts.numpy(), size, supersample)


def render_vertices(clipart: Any, mesh: Any, vertices: np.ndarray, size: int, supersample: int = 2) -> np.ndarray:
    """Render the mesh at given vertex positions → ``(N, H, W, 3)`` uint8.

    Parameters
    ----------
    clipart, mesh :
        As in :func:`render_poses`.
    vertices : np.ndarray
        ``(N, V, 2)`` vertex positions of ``mesh``, canvas pixels of ``clipart.size``.
    size, supersample : int
        As in :func:`render_poses`.
    """
    import torch

    from flexiclip.render.mesh_renderer import MeshRenderer
    from flexiclip.render.render_config import RenderConfig

    with torch.no_grad():
        renderer = MeshRenderer.from_clipart(clipart, mesh, RenderConfig(size=size, supersample=supersample))
        rgb = renderer(torch.as_tensor(np.asarray(vertices), dtype=torch.float32)).rgb
    return (rgb.clamp(0, 1).permute(0, 2, 3, 1).numpy() * 255.0 + 0.5).astype(np.uint8)


def write_png_folder(frames: np.ndarray, folder: Path) -> Path:
    """Write ``(N, H, W, 3)`` uint8 frames as ``folder/frame_000.png`` …; returns ``folder``."""
    from PIL import Image

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob("frame_*.png"):
        stale.unlink()
    for i, frame in enumerate(frames):
        Image.fromarray(frame).save(folder / f"frame_{i:03d}.png")
    return folder


def load_rigged(path: Path, size: int) -> tuple[Any, Any]:
    """Load a clipart (rig found beside it) at ``size`` and build its default mesh."""
    from flexiclip.clipart.load import load
    from flexiclip.mesh.build_mesh import MeshConfig, build_mesh

    clipart = load(Path(path), size=size)
    mesh = build_mesh(clipart, MeshConfig())
    return clipart, mesh


def _main() -> None:
    """Write a contact sheet of each motion for cliparts, to look at (``--out`` folder).

    ``python -m benchmarks._lib.procedural_motion [--names man_jump] [--out runs/motions]``
    """
    import argparse

    import torch

    from flexiclip.export.previews import contact_sheet

    parser = argparse.ArgumentParser(description=_main.__doc__.splitlines()[0])
    parser.add_argument("--cliparts", default=str(SHARED_CLIPARTS))
    parser.add_argument("--names", nargs="*", default=None)
    parser.add_argument("--motions", nargs="*", default=list(MOTIONS))
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--frames", type=int, default=24)
    parser.add_argument("--jitter", type=float, default=0.0)
    parser.add_argument("--out", default="runs/motions")
    args = parser.parse_args()
    torch.set_num_threads(1)
    root = Path(args.cliparts)
    names = args.names or sorted(p.name for p in root.iterdir() if p.is_dir())
    for name in names:
        clipart, mesh = load_rigged(root / name / f"{name}_scaled.svg", args.size)
        for motion in args.motions:
            poses = make_motion(motion, clipart.rig.keypoints, clipart.rig.edges, args.frames, args.size)
            if args.jitter > 0:
                poses = add_jitter(poses, args.jitter, 0)
            frames = render_poses(clipart, mesh, poses, args.size)
            path = contact_sheet(frames, Path(args.out) / f"{name}_{motion}.png", columns=8)
            print(path)


if __name__ == "__main__":
    _main()
