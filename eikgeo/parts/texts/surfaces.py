"""Answer templates of the point-cloud and non-manifold section (`eikgeo.parts.surfaces`).

Not an item of the assignment: an optional section after the Validation. Every ``{field}`` is a
key of the part's numbers (see `eikgeo.report.answers.answer`); words and sentences that depend
on the run (which reference ran, lower or not) are chosen into the numbers by the part.
"""

Q_SPECTRUM = "Does the robust Laplacian of the cloud give the spectrum of the surface?"
A_SPECTRUM_RL = (
    "spectral.point_cloud_laplacian of the {n} points gives the first {k} eigenvalues within "
    "{rl:.1e} (relative) of robust-laplacian's point_cloud_laplacian solved by eigsh; building "
    "the matrices took {t:.2f} s against its {tr:.2f} s. ")
A_SPECTRUM = (
    "Against the cotangent spectrum of the mesh of the same pose ({name}), the cloud's "
    "λ₁ … λ{km1} differ by {med:.1%} (median) and at most {max:.1%} (λ{i}, the cloud's "
    "{sign} the mesh's); the cloud's mass totals {area:.4g} against the mesh's area "
    "{mesh_area:.4g}. The cloud knows no faces: each point's {nb} nearest neighbours are "
    "triangulated in its tangent plane, and {b} of the {e} distinct edges of those triangles join "
    "points whose path along the mesh's edges is more than {ratio:g} times as long{note}.")
#: the end of the bridge sentence when there are bridges (nothing is added without)
BRIDGES = (": bridges across gaps between parts of the surface, which the cloud alone cannot "
           "tell from the surface, so its Laplacian is that of a surface joined there")

Q_GEODESIC = "How accurate are the geodesic distances on the cloud?"
A_GEODESIC = (
    "From {src}, fmm.PointCloudMarcher (fast marching on the local "
    "triangulations, {nb} neighbours, bridging triangles cut) has a mean relative error of "
    "{e:.2%} on the cloud against tvb-gdist's exact distances on the mesh, where our MeshMarcher "
    "on the mesh itself has {m:.2%}; a march takes {t:.1f} ms a source (tvb-gdist: {tg:.0f} ms "
    "on the mesh). {b} of the marcher's {fe} triangle edges still bridge a gap (as above){mnote}.")
A_GEODESIC_NO_GDIST = (
    "{gdist_not_run} From {src}, fmm.PointCloudMarcher (fast marching on "
    "the local triangulations, {nb} neighbours, bridging triangles cut) differs from {ref} on the "
    "mesh by {e:.2%} (mean relative); a march takes {t:.1f} ms a source. {b} of the marcher's "
    "{fe} triangle edges still bridge a gap (as above){mnote}.")
A_GEODESIC_HEAT = (
    " On the same points potpourri3d's PointCloudHeatSolver has {h:.2%}; ours is {word} "
    "(ratio of the errors, ours over potpourri3d's: {r:.2f}). The heat method takes {th:.1f} ms "
    "a source (precomputations not counted in either).")
#: the end of the marcher's bridge sentence when some remain (nothing is added without)
MARCHER_BRIDGES = ": a distance whose path crosses one comes out too short"
LOWER, NOT_LOWER = "lower", "not lower"

Q_FINS = "Does the robust Laplacian serve a non-manifold mesh?"
A_FINS = (
    "{fins} fins (a triangle on an edge of the mesh, its apex {h:g} edge lengths off the edge's "
    "midpoint along the normal) make {nm} edges non-manifold (three faces). The cotangent "
    "Laplacian breaks the maximum principle already on the clean mesh ({pc} positive "
    "off-diagonal entries beyond rounding, i.e. above 1e-12 of the largest: negative weights of "
    "non-Delaunay edges) and more with the fins ({pf}); "
    "the robust Laplacian has {pr} (largest off-diagonal {rl_max:.2g}). Its first {k} eigenvalues "
    "with the fins are within {d:.1e} (relative) of the clean mesh's robust spectrum (the fins add "
    "{area:.2f}% of area) and {dc:.1e} of its cotangent spectrum. MeshMarcher on the mesh with "
    "fins gives distances at the original vertices that differ from those on the clean mesh by "
    "{dm:.1e} at most (relative).")
A_FINS_RL = (
    " Against robust-laplacian's mesh_laplacian on the mesh with fins: L {dl:.1e}, M {dmm:.1e} "
    "(max |difference| / max |entry|), the eigenvalues {de:.1e}.")
A_FINS_GDIST = (
    " Against tvb-gdist on the clean mesh (it does not take a non-manifold one), the marcher's "
    "mean relative error is {ef:.2%} with the fins and {ec:.2%} without.")

#: a missing reference, said plainly
NOT_RUN = "{names} {verb} not installed (pip install -e .{extra}), so {what} was not run."
WHAT_RL_CLOUD = ("the comparison of the cloud's matrices and spectrum with robust-laplacian's "
                 "point_cloud_laplacian")
WHAT_RL_MESH = "the comparison with robust-laplacian's mesh_laplacian on the mesh with fins"
WHAT_HEAT = "the comparison with potpourri3d's point-cloud heat method"
WHAT_GDIST = ("the comparison with tvb-gdist's exact distances (the differences below are from "
              "our MeshMarcher on the mesh)")

CAPTION = (
    "The {n} vertices of {name} as a point cloud (no faces). Top: the first four non-constant "
    "eigenfunctions of its robust Laplacian ({nb} neighbours; red positive, blue negative). "
    "Bottom: the geodesic distance from point {src} by fmm.PointCloudMarcher on the cloud, beside "
    "{ref}'s on the mesh, and the relative error against it of ours and of potpourri3d's heat "
    "method on the same points (colour scale clipped at the 98th percentile).")
