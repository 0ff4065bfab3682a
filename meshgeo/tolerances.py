"""Every numerical tolerance of the project, in one place.

The kernels of ``fmm`` and ``spectral`` and the checks of ``meshgeo`` import these names, so that
reading, cleaning, marching and building a Laplacian count the same faces of a mesh as degenerate.
"""

#: A face is *zero-area* (degenerate by its geometry) when
#: ``2 * area <= ZERO_AREA_RTOL * longest**2``, ``longest`` its longest edge: its smallest angle is
#: below about 1e-12 rad, so its cotangents (1e12 and more) carry no geometry. That is far above
#: the rounding error of the cross product (about 1e-16) and far below anything a mesh file stores
#: on purpose (float32 coordinates keep 7 digits). Faces with a repeated vertex index are
#: degenerate whatever their coordinates.
ZERO_AREA_RTOL = 1e-12


# --------------------------------------------------------------------------------------- spectral
# Tolerances of :mod:`spectral`: three different "zero eigenvalue" rules, one name for each.

#: Decimals kept by :func:`spectral.laplacian_spectrum` (the assignment's "round to 12 decimals to
#: safeguard against numerical inaccuracies"), counted in the mesh's unit of length ``u = 10**q``,
#: the largest power of ten not above ``sqrt(total mass)``: ``round(λ u², 12) / u²`` and
#: ``round(φ u, 12) / u``; ``u = 1`` for areas in ``[1, 100)``.
SPECTRUM_DECIMALS = 12

#: A computed eigenvalue with ``|λ| <= NULL_EIGENVALUE_RTOL * ‖L‖₁ / ‖M‖₁`` (``‖L‖₁/‖M‖₁`` is about
#: the largest eigenvalue) is the rounding noise of an exact zero (``L 1 = 0``, one per connected
#: component) and is returned as exactly 0. Backward-stable solvers leave ~1e-15 of that scale.
NULL_EIGENVALUE_RTOL = 1e-12

#: Descriptors (:func:`spectral.global_point_signature`) take spectra from anywhere, rounded or
#: not: there an eigenvalue at most ``ZERO_MODE_RTOL`` times the largest *given* one is a zero mode
#: (a constant eigenvector) and is dropped. Looser than NULL_EIGENVALUE_RTOL because the largest
#: given eigenvalue can be far below ``‖L‖₁/‖M‖₁`` and the input may carry 12-decimal rounding.
ZERO_MODE_RTOL = 1e-9

#: A solver pair ``(λ, φ)`` whose relative residual ``‖Lφ − λMφ‖ / ‖Lφ‖`` cannot reach the
#: requested tolerance in floating point (λ numerically 0; or ``‖Lφ‖`` tiny against ``‖L‖ ‖φ‖``,
#: next to a vertex of valence 8000) is accepted when its normwise backward error
#: ``‖Lφ − λMφ‖ / ((‖L‖₁ + |λ| ‖M‖₁) ‖φ‖)`` is at most this: it is then an exact eigenpair of a
#: pencil perturbed by 1e-13 relative, about n ε for n ~ 1e3, what dense LAPACK achieves.
BACKWARD_ERROR_FLOOR = 1e-13

#: Largest ``|ΦᵀMΦ − I|`` accepted from the shift-invert (eigsh) fallback of the spectrum.
ORTHONORMALITY_ATOL = 1e-9

#: Eigenvalues closer than this (relative) are one cluster when the eigsh fallback seeks a gap
#: for its inertia count: a count between two members of a cluster would be meaningless.
EIGENVALUE_CLUSTER_RTOL = 1e-8

#: The sign rule of eigenvectors (:func:`spectral.orient_eigenvectors`): a mass-weighted third
#: moment ``|Σ m φ³|`` below this fraction of ``Σ m |φ|³`` is a tie (odd functions of a symmetric
#: shape), decided by the entry of largest magnitude instead.
SIGN_MOMENT_RTOL = 1e-6

#: A user-supplied mass matrix is symmetric when ``max |M − Mᵀ| <= MASS_SYMMETRY_RTOL * max |M|``.
MASS_SYMMETRY_RTOL = 1e-12

#: A mesh is flat (no scale-invariant metric ``|K| g``) when its mean |angle defect| is at most
#: this many radians; angle sums carry ~1e-16 rad of rounding per vertex.
FLAT_DEFECT_ATOL = 1e-10


# ------------------------------------------------------- robust Laplacian and point-cloud fans
# Tolerances of :mod:`meshgeo.intrinsic` (the tufted cover, its flips, the point-cloud fans), used
# by :func:`spectral.robust_laplacian`, :func:`spectral.point_cloud_laplacian` and ``fmm``'s
# point-cloud and intrinsic marchers. Most are robust-laplacian's (geometry-central's) values, kept
# so that its rounding decisions, hence its matrices, are reproduced (docs/library/robust.md).

#: Intrinsic mollification: ``δ = MOLLIFY_FACTOR × mean edge length`` is the least margin of every
#: triangle inequality after mollifying (robust-laplacian's default): far above rounding (1e-16 of
#: a length), far below any feature a mesh stores on purpose, so a clean mesh is untouched (ε = 0)
#: and a zero-area face gets cotangents of about 1e5, not inf.
MOLLIFY_FACTOR = 1e-5

#: An edge of the cover is flipped when its cotan weight ``w = w_h + w_t`` (each ``cot / 2``) is
#: below ``-DELAUNAY_ATOL``: geometry-central's ``flipToDelaunay`` rule. Flipping down to rounding
#: instead takes the other diagonal of near-cocircular quads and moves the lumped mass by up to 33 %
#: against robust-laplacian's (jittered grids, docs/library/robust.md); weights left in
#: ``[-DELAUNAY_ATOL, 0)`` are set to 0, which keeps the maximum principle.
DELAUNAY_ATOL = 1e-6

#: The flip queue stops with an error after this many flips per cover edge: a guard against an
#: endless loop (flips of a Delaunay edge cycling by rounding). FAUST needs 0.07 a edge, the
#: obtuse 1000-triangle fan 2.6; never reached.
MAX_FLIPS_PER_EDGE = 1000

#: An unreferenced vertex gets ``L_ii = 1`` and ``M_ii = UNREFERENCED_MASS_FACTOR ×`` the smallest
#: other mass (robust-laplacian's rule): ``M`` stays positive definite and the vertex's eigenvalue
#: ``1 / M_ii`` lies far above the low spectrum.
UNREFERENCED_MASS_FACTOR = 1e-3

#: A cloud is refused as collinear when its second principal extent is below this fraction of its
#: first: its points lie on a line to rounding (about 1e-16 relative), with no tangent plane.
CLOUD_COLLINEAR_RTOL = 1e-12

#: The fans' walk (robust-laplacian's ``point_cloud_utilities.cpp`` thresholds, kept so that its
#: empty-circle decisions are reproduced): neighbours closer to the centre than
#: ``FAN_PERTURB_RTOL ×`` the farthest one's projected distance are pushed out to 10-20 times it
#: (a neighbour on the centre has no angle); a neighbour pair whose unit directions have a cross
#: product below ``FAN_COLLINEAR_ATOL`` is collinear with the centre (no triangle), and an angular
#: gap of at least ``π − FAN_COLLINEAR_ATOL`` marks a boundary; a circumcircle is empty when no
#: other neighbour is nearer its centre than ``r − FAN_OUTSIDE_RTOL × s`` (``s`` the
#: neighbourhood's size), so cocircular neighbours (grids) do not veto each other's triangles.
FAN_PERTURB_RTOL = 1e-7
FAN_COLLINEAR_ATOL = 1e-5
FAN_OUTSIDE_RTOL = 1e-4
