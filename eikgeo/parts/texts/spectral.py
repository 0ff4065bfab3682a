"""Answer templates of the spectral part (items 2.2–2.5), filled from `eikgeo.parts.spectral`.

Every ``{field}`` is a path into the part's numbers (see `eikgeo.report.answers.answer`);
sentences that
hold for some runs only are chosen by the numbers and stored under ``numbers["words"]``.
"""

Q_ZERO = "Did you receive a first eigenvalue of 0, with a constant eigenvector?"
A_ZERO = (
    "{verdict}: over all meshes and Laplacians {zero} (against λ1 ≥ {lam1:.3g}) and φ0 is constant "
    "to a relative spread of {spread:.1e}. Both Laplacians have zero row sums (L = D − W), so L·1 "
    "= 0 exactly; the solver returns that null vector, scaled to unit M-norm (1/√area).")
ZERO_YES = "Yes"
ZERO_NO = "Not exactly"

Q_ISOMETRY = ("Are the eigenfunctions approximately isometry invariant? Explain; showcase "
              "discrepancies.")
A_ISOMETRY = "{per_pair}. {verdict} {gap} {causes}"
PER_PAIR = ("{a}/{b}, {cls}: cos(φᵢᵃ, φᵢᵇ) for i = 0..4 = {cosines} ({flips} sign flips, "
            "{swaps} of 5 best-matched by another index)")
AGREE = (
    "Yes: on these pairs the first five eigenfunctions of the two poses agree vertex by vertex to "
    "|cos| ≥ {min_cos:.3f}, with no sign flip and no order swap — the Laplace–Beltrami operator "
    "depends only on the metric, and the poses are nearly isometric. Among the first {compared} "
    "the pairs have {flips10} sign flips and {swaps10} order swaps in all.")
DISAGREE = (
    "In total {flips} sign flips and {swaps} order swaps among the first five; the smallest |cos| "
    "is {min_cos:.3f}. Up to those, corresponding eigenfunctions of two poses nearly coincide: the "
    "Laplace–Beltrami operator depends only on the metric, and the poses are nearly isometric.")
NO_PAIRS = ("No isometric pair was given (--pair A,B with two meshes of one vertex count), so "
            "eigenfunctions were not compared across poses.")
GAP = ("The closest pair of eigenvalues among λ1–λ5 is λ{i}/λ{j} in {pair} ({gap:.2%} apart; |cos| "
       "there {c1:.3f} and {c2:.3f}).")
CAUSES = (
    "The failure modes are: (1) an eigenfunction is defined up to its sign; spectral orients each "
    "one by its mass-weighted third moment Σ m φ³, which is intrinsic and so agrees between poses, "
    "except where that moment is nearly zero (functions odd under a left/right symmetry), where "
    "the rule falls back to the largest entry and can flip; (2) eigenvalues that are close "
    "(near-multiplicities: symmetric limbs give near-equal pairs) can swap order under small "
    "non-isometric changes between poses, and within a (near-)degenerate eigenspace any rotation "
    "of the basis is as valid, so single eigenfunctions mix while their span agrees; (3) the poses "
    "are only approximately isometric (stretching at the joints), which shifts eigenvalues by the "
    "relative amounts listed in the numbers.")

Q_CURVATURE = "How is the mean curvature connected to M⁻¹LV?"
A_CURVATURE = (
    "M⁻¹LV is the discrete Laplace–Beltrami operator applied to the coordinate functions, and on a "
    "surface Δx = −2H n with H = (κ₁ + κ₂)/2 the mean of the principal curvatures (with "
    "L = D − W, M⁻¹LV ≈ 2H n, so the assignment's 𝓗 is 2H, the sum of the principal curvatures; "
    "this item's figure and numbers show H = ½|M⁻¹LV|): the Laplacian of the embedding is normal "
    "to the surface and proportional to the mean curvature. The cotangent formula is exactly the "
    "gradient of the surface area with respect to the vertex positions, divided by the vertex "
    "area, i.e. the mean curvature flow direction: moving vertices against it shrinks the area "
    "fastest. Its length is 2|H|; its sign relative to the outward normal tells convex (H > 0 "
    "here) from saddle or concave (H < 0). On {mesh} the median |H| is {median:.3g} (2–98% range "
    "{p2:.3g} … {p98:.3g}), {positive:.0%} of the vertices convex: thin tubes have large H ≈ "
    "1/(2r), flat parts small H. Mean curvature is extrinsic: {pair_sentence} The same formula "
    "with the uniform Laplacian correlates with the cotangent H by {uniform_corr:.2f}: the "
    "umbrella vector points to the mean of the neighbours, which has tangential components "
    "wherever the sampling is uneven and a length set by edge lengths rather than areas, so it is "
    "no curvature.")
PAIR_CORRELATION = ("between the two poses of a pair the per-vertex H correlates by {corr:.3f}, "
                    "changing at the bent joints.")
NO_PAIR_CORRELATION = "it changes with bending even where the metric does not."

Q_BAND = "What do the band-limited approximations show?"
A_BAND = (
    "On {mesh}, relative M-norm errors ‖f − f̂‖/‖f‖ of the band-limited approximations: {errors}. "
    "The geodesic distance is smooth except for a cone at the source and creases at the cut locus, "
    "so its energy sits in the low frequencies and {few} eigenfunctions reproduce it; the delta "
    "has a flat spectrum (its M-inner product with φᵢ is mₛ φᵢ(s) for every i), so any truncation "
    "leaves most of it out: f̂ is a blurred bump of width about the wavelength of φₖ, with Gibbs "
    "ringing around it, that sharpens as k grows (it is the spectral analogue of a sinc).")

Q_LAPLACIAN = "For a given function f, plot M⁻¹Lf. Explain what you see."
A_LAPLACIAN = (
    "M⁻¹Lf ≈ −Δf. For the delta it is a discrete second difference: {delta} — the operator is "
    "local. For the distance r from a point, Δr ≈ 1/r on a smooth surface (the curvature of the "
    "geodesic circles), so −r·M⁻¹Lr should be ≈ 1 near the source: its median over the vertices "
    "3–8 edge lengths away is {ring}. Vertex by vertex the field is noisy: the fast-marching "
    "distance carries O(h) kinks that a second difference turns into O(1/h) noise; it is large at "
    "the source and along the cut locus, where geodesic fronts meet: r has a ridge there, so Δr is "
    "strongly negative and M⁻¹Lr positive.")
DELTA_ONE = ("a spike of {spike:.3g} ({cls}) at the source and negative values on its one-ring "
             "({negative} negative vertices), zero elsewhere")
RING_ONE = "{value:.2f} with the {cls} Laplacian (quartiles {q1:.2f}–{q3:.2f})"

Q_DISCRETISATIONS = ("Qualitatively explain the difference between the results with each "
                     "discretization.")
A_DISCRETISATIONS = (
    "The cotangent Laplacian discretises the Laplace–Beltrami operator of the surface (it "
    "converges under refinement and sees only the metric: angles and areas); the uniform (graph) "
    "Laplacian ignores edge lengths and angles and sees only the connectivity, so its "
    "eigenfunctions follow the triangulation (dense regions get more of the spectrum, the same "
    "shape with another mesh gives another spectrum) and M⁻¹Lᵤ V is no mean curvature. "
    "{shared}{comparison}")
SHARED_TRIANGULATION = (
    "On these pairs the triangulation is shared, so the uniform stiffness matrix is identical for "
    "the two poses (checked: exactly equal) and only the mass matrix differs; its eigenfunctions "
    "are thus as pose-stable as the cotangent ones here for a reason unrelated to isometry. ")
COMPARISON = (
    "On {mesh} the uniform φ1–φ4 have |cos| = {cosines} with the cotangent ones, and eigenvalues "
    "{ratios} times theirs: the low frequencies are similar on a fairly regular mesh, the details "
    "and the scale are not (the uniform eigenvalues have no geometric units).")
ONE_CLASS = ("Only the {cls} Laplacian was computed in this run (--cls), so the two are not "
             "compared here.")

CAPTION_EIGENFUNCTIONS = (
    "φ0–φ4 of the {cls} Laplacian (M-orthonormal, each scaled to max |φ| = 1){pairs}; the second "
    "mesh of a pair is rigidly aligned to the first for display (Kabsch rotation through the "
    "correspondence), and shows the cosine with its partner's φᵢ (−1: a sign flip).")
CAPTION_CORRESPONDENCE = (
    "Cosines between the first {k} eigenfunctions of the two poses of each pair, vertex by vertex "
    "through the correspondence: red diagonal = same function, blue diagonal = sign flip, "
    "off-diagonal weight = order swap or mixing within a near-degenerate eigenspace.")
CAPTION_CURVATURE = (
    "Signed mean curvature ½|M⁻¹LV|·sign(⟨M⁻¹LV, n⟩) from the cotangent Laplacian{uniform} (red "
    "convex, blue saddle or concave). Colour scale symmetric about 0 and robust: linear up to ±the "
    "median |H| of each mesh, logarithmic beyond, saturating at ±the {pct:.0f}th percentile of |H| "
    "(median / {pct:.0f}th percentile per mesh: {scales}), so that thin parts (fingers, toes), "
    "whose H is tens of times the trunk's, do not flatten the rest to one colour.")
CAPTION_BAND = (
    "Rows: delta (δ) and geodesic distance (r) from the yellow vertex, for each Laplacian. "
    "Columns: the function, its band-limited approximations for increasing k (delta panels each "
    "scaled to their own max |value|, distance panels on the distance's range), and M⁻¹Lf: for δ "
    "only the source and its one-ring are non-zero (drawn as large dots in their colour, scaled by "
    "the largest value off the source); for r scaled by the 75th percentile of |value| beyond "
    "three edge lengths from the source, the spike at the source clipped.")
CAPTION_BAND_ERROR = ("Relative M-norm error of the band-limited approximations against k, for "
                      "both functions and each Laplacian.")
