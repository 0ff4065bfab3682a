"""Texts of the Validation section (`eikgeo.parts.validation`): table groups and answer templates.

Every ``{field}`` is filled from the section's numbers (`eikgeo.report.answers.answer`).
"""

#: The references are ordinary dependencies of the project: the plain install brings them.
HINT = "pip install -e ."

G_ORDER1 = "Grid, order 1: fmm.travel_time against eikonalfm"
G_ORDER2 = "Grid, order 2: point source in a uniform medium, against the exact distance"
G_MESH = ("Mesh geodesics: fmm.MeshMarcher (fast marching, and exact window propagation) against "
          "tvb-gdist (exact polyhedral)")
G_SPECTRUM = "Spectrum: spectral.laplacian_spectrum against scipy eigsh(L, k, M, sigma=-0.01)"
G_OPERATORS = "Operators: spectral against libigl (cotmatrix, massmatrix barycentric)"

Q_SKIPPED = "Which measurements were skipped?"
A_SKIPPED = ("Missing here: {missing}, although the project depends on them; " + HINT
             + " installs them, and the report then measures the comparisons skipped here.")

Q_ORDER1 = "Does order 1 agree with eikonalfm?"
A_ORDER1 = ("Largest relative difference {m:.1e} on the maze and {p:.1e} on the pool; ours took "
            "{mo:.3f} s and {po:.3f} s, eikonalfm {mr:.3f} s and {pr:.3f} s.")

Q_ORDER2 = "What order does the second-order scheme reach?"
A_ORDER2 = ("From {n0}² to {n1}² cells the largest error of ours goes from {e0:.2e} to {e1:.2e} "
            "(observed order {o:.2f} on the last refinement).")
A_ORDER2_REF = (" eikonalfm's order-2 scheme goes from {r0:.2e} to {r1:.2e} (observed order "
                "{ro:.2f}).")

Q_MESH = "How close are the mesh geodesics to the exact ones?"
A_MESH = ("The largest mean relative error against tvb-gdist is {e:.2%} (on {name}), at {t:.4f} s "
          "per source for ours and {r:.3f} s for tvb-gdist there.")

Q_EXACT = "Does our exact solver equal tvb-gdist?"
A_EXACT = ("Our window propagation (MeshMarcher.distance(..., method=\"exact\")) differs from "
           "tvb-gdist by at most {d:.1e} relative over every mesh and source (largest on {worst}); "
           "on {big} ({n} vertices) it took {t:.3f} s per source, tvb-gdist {r:.3f} s. Measured "
           "against our exact distances, the fast marcher's mean relative error on {fmm_worst} is "
           "{e:.2%} (against tvb-gdist: {g:.2%}).")

Q_SPECTRUM = "Does the spectrum agree with eigsh?"
A_SPECTRUM = ("On {mesh} ({n} vertices) at k = {k} the eigenvalues λ₁ … λₖ₋₁ differ by at most "
              "{d:.1e} (relative); ours took {t:.2f} s, eigsh {r:.2f} s.")

Q_OPERATORS = "Do L and M equal libigl's?"
A_OPERATORS = ("The largest max-norm relative difference over the meshes is {l:.1e} for L (against "
               "−igl.cotmatrix) and {m:.1e} for M (igl.massmatrix, barycentric).")
