"""Small C kernels for the CPU hot loops, compiled on first use and called through ctypes.

The lowest floor of the package: it imports nothing else from ``flexiclip``. Each kernel
is a plain C file beside this module, with a binding module of the same name;
:mod:`flexiclip.native.compile` builds it once per source, precision and CPU into a cache
folder. Callers fall back to their torch code, which computes the same values, where no
C compiler is found.

* ``rasterize.c``: scan conversion into spans and samples, bit-identical to the torch code,
  and the count of overlapping samples.
* ``cell_slots.c``: each sample's output cell and its slot among the touched cells.
* ``shade.c``: the renderer's texture reads and scatter, forward and backward.
* ``face_affine.c``: each deformed face's affine map to its rest triangle, and back.
* ``composite.c``: the composite of premultiplied RGBA over the background, and back.
* ``box_average.c``: the cell prior's box averages into its coarse grids, and back; its
  residual and squared norms over the cells before them, and their gradient.
* ``banded_attention.c``: the spatial attention over each frame's window of frames.
* ``euler_loop.c``: the temporal module's whole Euler loop, face block by face block, and back.
* ``face_jacobians.c``: a mesh's per-face Jacobians, and back.
* ``poisson_layout.c``: Jacobians to the Poisson solver's float64 columns, and back.
* ``lu_solve.c``: many right-hand sides through a sparse LU factor at once (float64).
* ``simd.h``: what ``banded_attention.c`` and ``euler_loop.c`` share (``exp``, vector loops
  over short rows).
"""
