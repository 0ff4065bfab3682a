"""Every numerical tolerance of the project, in one place.

The kernels of ``fmm`` and ``spectral`` and the checks of ``meshgeo`` import these names, so that
reading, cleaning, marching and building a Laplacian count the same faces of a mesh as degenerate.
"""

#: A face is *zero-area* (degenerate by its geometry) when ``2 * area <= ZERO_AREA_RTOL * longest**2``,
#: ``longest`` its longest edge: its smallest angle is below about 1e-12 rad, so its cotangents
#: (1e12 and more) carry no geometry. That is far above the rounding error of the cross product
#: (about 1e-16) and far below anything a mesh file stores on purpose (float32 coordinates keep 7
#: digits). Faces with a repeated vertex index are degenerate whatever their coordinates.
ZERO_AREA_RTOL = 1e-12
