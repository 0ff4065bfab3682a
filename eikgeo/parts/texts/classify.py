"""Answer templates of the classification part (item 2.6), filled from `eikgeo.parts.classify`.

Every ``{field}`` is a path into the part's numbers (see `eikgeo.report.answers.answer`);
sentences and
words that depend on the run (which descriptor is best, which HKS range was chosen) are computed
into ``numbers["words"]``.
"""

Q_TABLE = "Leave-one-out nearest-neighbour accuracy per descriptor and k"
A_TABLE = "{table}. Chance is about {chance:.0%} for either label."

Q_BEST = ("Which descriptor is most useful for shape (subject) classification? Which for pose "
          "classification?")
A_BEST = (
    "Subject: {best_subject} ({best_subject_acc:.0%}). {pose_best} ShapeDNA and HKS, functions of "
    "the Laplace–Beltrami spectrum that an isometry leaves unchanged (HKS through squares of "
    "eigenfunctions, blind to their signs), do best on subject with {intrinsic}.{intrinsic_pose} "
    "{intrinsic_verdict} Mean curvature is extrinsic — it changes where the body bends — and "
    "scores {curv}. Plain GPS does best on subject with {gps}. Aligning its eigenvector signs to "
    "the first mesh, GPS does best on subject with {gpsa}: {gps_verdict}{distortion}")
#: One descriptor at one k: its subject accuracy and, when scored, its pose accuracy at that k.
SCORE = "{label} ({subject:.0%} on subject{pose})"
SCORE_POSE = ", {pose:.0%} on pose"
SCORE_CURVATURE = "{subject:.0%} on subject{pose}"
INTRINSIC_POSE_BEST = " On pose, the best of them is {score}."
INTRINSIC_BODY = "They describe the body more than its posture."
INTRINSIC_POSE = ("Here they score at least as high on pose as on subject, so the subjects of this "
                  "collection differ less in their intrinsic geometry than its poses do.")
POSE_BEST = "Pose: {name} ({acc:.0%}), against a chance level of {chance:.0%}{relation}."
POSE_AT_CHANCE = ": no descriptor classifies pose better than chance here"
NO_POSE = "No pose labels were given, so pose classification is not scored."
GPS_SIGNS_MATTER = ("the sign ambiguity alone costs plain GPS {lost:.0f} percentage points of "
                    "subject accuracy at its best; order swaps and mixing of near-degenerate "
                    "eigenfunctions account for the rest.")
GPS_SIGNS_DO_NOT = ("sign alignment does not help here, so GPS's errors come from order swaps and "
                    "mixing of near-degenerate eigenfunctions rather than from signs.")
DISTORTION = (" On this built-in family the poses of a subject change geodesic distances by "
              "{within:.1%} on average (at most {within_max:.1%}), different subjects in one pose "
              "by {between:.1%} (at least {between_min:.1%}).")

Q_BANDWIDTH = "What is the effect of bandwidth on the embedding?"
A_BANDWIDTH = (
    "{bandwidth}. Correlation of each distance matrix with the one at k = {kmax}: {stability}. "
    "Larger k adds finer geometric detail (higher eigenvalues) but also more of the spectrum that "
    "is sensitive to the triangulation and to non-isometric deformation, and — for GPS — more "
    "eigenvectors with unstable signs and order. ShapeDNA's distance is dominated by its largest "
    "entries (λ grows about linearly with the index), so its high end weighs most. GPS divides φₗ "
    "by √λₗ, so the first eigenfunctions set its distances and {gps_change}.")
GPS_STABLE = ("its embeddings look alike at every k (the distance matrices correlate by "
              "{corr:.3f} or more with the one at k = {kmax})")
GPS_CHANGES = ("its embeddings change with k (the distance matrices correlate by only {corr:.3f} "
               "with the one at k = {kmax})")

Q_HKS = ("HKS: which start and stop are the most informative, and why is small t local and large "
         "t global?")
A_HKS = (
    "Tried ranges (10 times each, expspace(start, stop, 10)), scored by leave-one-out 1-NN "
    "subject accuracy at k = {kmax} (ties broken by the separation ratio, the mean over shapes of "
    "the distance to the nearest other-subject shape over that to the nearest same-subject one): "
    "{ranges}. Chosen: {chosen} ({chosen_start:.3g} … {chosen_stop:.3g}){why}; it is the range of "
    "every HKS entry of the tables. HKS(x, t) is the heat remaining at x after time t from a unit "
    "of heat put at x; heat spreads a distance ~√t, so for small t it only feels a neighbourhood "
    "of x (HKS ≈ 1/(4πt) + K(x)/(12π) + …, the Gaussian curvature) — a local descriptor — while "
    "for large t it has explored the whole shape and is dominated by the first eigenfunctions "
    "(global), tending to 1/area for t → ∞. Below 4 ln10/λₖ₋₁ the truncated sum misses the "
    "eigenvalues it would need; far beyond 4 ln10/λ₁ every vertex has the same value.")
RANGE_ONE = ("{name} {start:.3g}–{stop:.3g}: subject {subject:.0%}, pose {pose}, "
             "separation {sep:.2f}")
WHY_CRITERION = ", the highest subject accuracy"
WHY_GIVEN = ", given with --hks-times"

Q_PROBLEMS = "Detail any problems, explain their cause if possible."
A_PROBLEMS = (
    "Compared vertex by vertex with the first mesh through the correspondence, its first {tracked} "
    "non-constant eigenfunctions show on average {same_flips:.1f} sign flips and {same_swaps:.1f} "
    "order swaps on the other shapes of the same subject (mean |cos| {same_cos:.2f}) and "
    "{other_flips:.1f} flips and {other_swaps:.1f} swaps on other subjects (mean |cos| "
    "{other_cos:.2f}). GPS uses the eigenvectors themselves, so each flip negates a coordinate and "
    "each swap exchanges two: the concatenated GPS vectors of isometric shapes end up far apart. "
    "Aligning signs to the first mesh (GPS sign-aligned) removes the first problem only; order "
    "swaps between nearly equal eigenvalues (and rotations within repeated ones) remain. ShapeDNA "
    "(eigenvalues only) and HKS (squares, summed over all eigenvectors) are immune to both. GPS is "
    "compared on all {vertices} vertices: the pairwise distances are accumulated per pair from "
    "float32 per-mesh signatures on disk, never holding all of them at once. Without a "
    "correspondence GPS would have to be compared through distributions (e.g. histograms of GPS "
    "distances), and per-vertex HKS and curvature too.")

CAPTION_MDS = (
    "{name}: the pairwise L2 distance matrix of the {n} shapes embedded in R² by classical MDS, "
    "coloured by {labels}{rows}. Ids are 1-based as in the assignment.")
CAPTION_GPS_NOTE = (
    " GPS divides φₗ by √λₗ, so the first eigenfunctions dominate and the embeddings barely change "
    "with k; each panel title gives the correlation of its distance matrix with the one at the "
    "largest k, which shows how small the difference is.")
CAPTION_MATRICES = ("L2 distance matrices (shapes ordered by subject, then pose): blocks on the "
                    "diagonal mean a descriptor groups the poses of a subject.")
CAPTION_HKS = (
    "Heat kernel signature (k = {kmax}) on an isometric pair ({a} and {b} side by side), one row "
    "per tried range (local, middle, global, and the full range 4 ln10/λₖ₋₁ … 4 "
    "ln10/λ₁{given}), at the first, middle and last of its {times} times (the {shown} column "
    "pairs); colour log10 of HKS over its area-weighted mean, one scale per pair (the bar below "
    "it). The chosen range (*): {chosen}.")
CAPTION_ACCURACY = ("Leave-one-out nearest-neighbour accuracy for subject and pose, per descriptor "
                    "and k (HKS with the chosen range).")
