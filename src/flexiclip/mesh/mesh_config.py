"""The options of :func:`~flexiclip.mesh.build_mesh.build_mesh` and its density rule.

In a module of its own, without the meshing code (Triangle, shapely's boolean operations,
scipy's k-d trees): a run's config holds a :class:`MeshConfig`, and a process that is handed
its mesh built (by the console script's helper, :mod:`flexiclip.train.early_build`) never
imports the rest (about 0.2 s).
"""

from __future__ import annotations

from dataclasses import dataclass

from flexiclip.errors import MeshError

__all__ = ["CAPSULE_RADIUS", "DILATION_CAP", "DILATION_MARGIN", "FACES_PER_BOUND", "MIN_DILATION", "MeshConfig"]

#: Defaults of :func:`~flexiclip.mesh.dilate_to_cover.dilate_to_cover`, and of the ``MeshConfig`` fields that set it
#: (``dilation_margin``, ``min_dilation``, ``dilation_cap``, ``capsule_radius``), canvas pixels.
DILATION_MARGIN = 0.5
MIN_DILATION = 0.25
DILATION_CAP = 1.5
CAPSULE_RADIUS = 1.0

#: Faces per (silhouette area / area bound) from Triangle at 20° (1.76-1.94 on emoji and drawings).
FACES_PER_BOUND = 1.8


@dataclass
class MeshConfig:
    """Options of :func:`~flexiclip.mesh.build_mesh.build_mesh`; lengths in canvas pixels.

    Attributes
    ----------
    min_angle : float
        Smallest triangle angle in degrees (Triangle ``q``), in (0, 34].
    max_area : float or None
        Largest triangle area in canvas pixels² (Triangle ``a``); when ``None``
        it is ``max_area_fraction * size**2``.
    max_area_fraction : float
        Default area bound as a fraction of the canvas area: 3e-4 is about
        20 px² at 256 px, which gives 500-850 faces on the AniClipart samples,
        and the same face count at any canvas size.
    face_budget : int or None
        Density that follows the work (:meth:`area_bound`): a silhouette that would get
        more than about ``face_budget · max(1, size / 256)`` faces (default 800) gets a
        larger bound instead, and a trial triangulation holds the count within 10 % of
        it (:func:`~flexiclip.mesh.fit_area_bound.fit_area_bound`). The texture carries the
        detail, the faces only the motion; drawings under the budget (AniClipart: 500-800)
        are meshed as before.
        ``None`` turns the rule off.
    alpha_threshold : float
        Coverage above which a texel belongs to the silhouette: half an 8-bit
        step, so antialiased edges and the faint tails of blurs and drop
        shadows are meshed too (no painted texel falls outside the mesh).
    simplify_tolerance : float
        Douglas-Peucker tolerance of the outline.
    min_region_area : float
        Silhouette components and holes smaller than this (pixels²) are noise.
    max_boundary_vertices : int
        When the outline has more vertices, it is simplified harder.
    dilation_margin : float
        Clearance every SVG point and keypoint gets from the mesh boundary.
    min_dilation : float
        The silhouette always grows by at least this much (it also rounds
        sharp convex corners, which the triangulation could not fix).
    dilation_cap : float
        Largest uniform growth; points farther out are reached by capsules.
        Kept small because growing the silhouette by ``d`` glues together
        parts (limbs) closer than ``2 d``.
    capsule_radius : float
        Half-width of the capsules reaching far-away control points.
    keypoint_limit : float
        A keypoint farther than this from the drawing is a rig error.
    max_steiner : int or None
        Bound on Triangle's added points per component (guards against
        runaway refinement exhausting memory); ``None`` is unbounded.
    cut_contacts : bool
        Cut the mesh where parts with no joint between them touch (legs pressed together,
        an arm against the flank: :func:`~flexiclip.mesh.cut_contacts.cut_contacts`).
    tip_handles : bool
        Give each part's end beyond its last keypoint (a hand, a foot) a handle turning
        with its last bone (:func:`~flexiclip.mesh.tip_handles.tip_handles`).
    min_outline_spacing : float
        Outline vertices closer than this fraction of ``sqrt(area bound)`` merge (no tiny faces).
    """

    min_angle: float = 20.0
    max_area: float | None = None
    max_area_fraction: float = 3e-4
    face_budget: int | None = 800
    alpha_threshold: float = 2e-3
    simplify_tolerance: float = 0.5
    min_region_area: float = 0.25
    max_boundary_vertices: int = 2000
    dilation_margin: float = DILATION_MARGIN
    min_dilation: float = MIN_DILATION
    dilation_cap: float = DILATION_CAP
    capsule_radius: float = CAPSULE_RADIUS
    keypoint_limit: float = 10.0
    max_steiner: int | None = 100_000
    cut_contacts: bool = True
    tip_handles: bool = True
    min_outline_spacing: float = 0.1

    def validate(self) -> None:
        """Raise :class:`MeshError` (one line) for an option out of its range."""
        if not 0.0 < self.alpha_threshold < 1.0:
            raise MeshError(f"mesh alpha_threshold must be in (0, 1), got {self.alpha_threshold}")
        if not 0.0 < self.min_angle <= 34.0:
            raise MeshError(f"mesh min_angle must be in (0, 34] degrees, got {self.min_angle}")
        positive = {
            "max_area_fraction": self.max_area_fraction,
            "dilation_margin": self.dilation_margin,
            "min_dilation": self.min_dilation,
            "capsule_radius": self.capsule_radius,
            "keypoint_limit": self.keypoint_limit,
            "max_area": 1.0 if self.max_area is None else self.max_area,
        }
        for name, value in positive.items():
            if not value > 0.0:
                raise MeshError(f"mesh {name} must be positive, got {value}")
        if (self.simplify_tolerance < 0.0 or self.min_region_area < 0.0 or self.dilation_cap < self.min_dilation
                or not 0.0 <= self.min_outline_spacing < 1.0):
            raise MeshError("mesh simplify_tolerance and min_region_area must be >= 0, dilation_cap >= min_dilation "
                            "and min_outline_spacing in [0, 1)")
        if self.max_boundary_vertices < 3 or (self.face_budget is not None and self.face_budget < 1):
            raise MeshError(f"mesh max_boundary_vertices must be at least 3 and face_budget at least 1 (or None), "
                            f"got {self.max_boundary_vertices} and {self.face_budget}")

    def area_bound(self, size: int, silhouette_area: float | None = None) -> float:
        """Largest triangle area (px²) on a ``size``-px canvas: ``max_area``, or ``max_area_fraction ·
        size²`` raised to ``FACES_PER_BOUND · silhouette_area / (face_budget · max(1, size / 256))``."""
        if self.max_area is not None:
            return float(self.max_area)
        bound = self.max_area_fraction * float(size) ** 2
        if self.face_budget is None or silhouette_area is None:
            return bound
        budget = self.face_budget * max(1.0, float(size) / 256.0)
        return max(bound, FACES_PER_BOUND * float(silhouette_area) / budget)

    def budget_faces(self, size: int, area_bound: float) -> float | None:
        """The faces the budget allows on a ``size``-px canvas, when it is what set ``area_bound``
        (:meth:`area_bound` raised past ``max_area_fraction · size²``); else ``None``."""
        if self.max_area is not None or self.face_budget is None:
            return None
        if area_bound <= self.max_area_fraction * float(size) ** 2:
            return None
        return self.face_budget * max(1.0, float(size) / 256.0)
