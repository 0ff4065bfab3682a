"""Answer templates of the segmentation part (item 1.3), filled from `eikgeo.parts.segment` numbers.

Per-image templates read ``numbers[image][...]``; words that depend on the run (how much a
contour covers, which parts it misses, whether the chosen setting was the best of the sweep) are
computed into the numbers from the pieces below.
"""

Q_IMAGE = "How did the segmentation behave on {name}?"
A_IMAGE = (
    "{name} ({kind}; σ = {sigma:g} px because {sigma_reason}): {iterations:d} iterations, stopped "
    "because {stop_reason}; E {e0:.1f} → {e1:.1f}. {coverage}")

#: Coverage sentences, the first where a reference exists.
COVERAGE_TRUTH = (
    "Against its reference ({source}) the final contour has IoU {iou:.3f}{spread}: it covers "
    "{covered_pct:.1f}% of the object and {extra_pct:.1f}% of what it encloses is background. "
    "{missed} Verdict: it {verdict} ({why}). {state}")
SPREAD = " ({low:.3f}–{high:.3f} were the reference's outline {tol:g} px off all round)"
VERDICT_WORD = {"succeeds": "succeeds", "partial": "succeeds only in part", "fails": "fails"}
WHY_NONE = "it follows the outline but for small parts"
WHY_STATE = "the contour {state}"
WHY_MISSED = "{pct:.1f}% of the object lies outside the contour{where}"
WHY_EXTRA = "{pct:.1f}% of what it encloses is background"
STATE_OK = "It neither collapsed nor leaked."
STATE_FLAGGED = "Flagged: {warning}"
MISSED_NONE = "No part of the object larger than 1% of it lies outside the contour."
MISSED_PARTS = "Cut off: {parts}."
MISSED_PART = "{pct:.1f}% of the object in {count:d} {pieces} at the {where}"
COVERAGE_NO_TRUTH = (
    "No reference mask for this image (give one with --truth): the final contour encloses "
    "{area_pct:.1f}% of its box; how much of the object it covers is not measured. {state}")

#: The warnings (`eikgeo.parts.segment.ContourWarning`), also quoted in the report.
WARN_COLLAPSED = (
    "segment: the final contour of {name} encloses only {area_pct:.1f}% of its box (below "
    "{limit_pct:.0f}%): it has probably collapsed onto part of the object. Try a higher --gain "
    "(now {gain:g}) so the object's edges cost less than short cuts across it, a larger --eps "
    "(now {eps:g}) to stop before it shrinks further, or a --box drawn tighter around the object.")
WARN_LEAKED = (
    "segment: the final contour of {name} runs along or outside its box for {on_box_pct:.0f}% "
    "of its length ({limit_pct:.0f}% or more) and encloses {area_pct:.1f}% of the box: it has "
    "probably leaked past the object's edge (or the box fits a box-shaped object exactly). Try a "
    "higher --gain (now {gain:g}) or a larger --sigma (now {sigma:g}) so the object's edge stands "
    "out from the background, or a --box with a margin of a few pixels around the object.")

DATA_BUILTIN = (
    "built-in: {images}. Each has a reference mask for its IoU (scikit-image's horse silhouette, "
    "the star's exact mask, and for the others an outline kept in "
    "eikgeo/parts/shared/segment_references.py)")
#: the built-in-data box of 1.3: why these pictures, not the assignment's
DATA_NOTE = (
    "The assignment supplies no images for 1.3 (it asks for a few from the web), so this item "
    "runs on scikit-image's test pictures (skimage.data) and a generated star; --image (and "
    "--truth for a reference mask) runs your own.")

Q_VERDICT = "On which images does the segmentation succeed, and on which does it fail?"
A_VERDICT = (
    "Judged by IoU with each image's reference, with thresholds fixed beforehand (not tuned): "
    "IoU ≥ {success:.2f} succeeds, below {failure:.2f} fails (the PASCAL VOC criterion for "
    "finding an object at all), between is partial. {summary} {reasons} {shaky} Contours flagged "
    "as collapsed (less than {collapsed:.0%} of the box) or leaked (along or outside the box for "
    "{leaked:.0%} of their length or more): {flagged}.")
VERDICT_GROUP = {"succeeds": "Succeeds: {names}.", "partial": "Partial: {names}.",
                 "fails": "Fails: {names}."}
VERDICT_NONE = "No image of this run has a reference, so none is judged."
VERDICT_REASON = "{name}: {why}."
VERDICT_ALL_SUCCEED = "Every judged image succeeds."
VERDICT_SHAKY = ("These verdicts would change were the reference's outline off by its tolerance "
                 "all round (IoU range): {names}.")
VERDICT_FIRM = "No verdict changes were a reference's outline off by its tolerance all round."
FLAGGED_NONE = "none"

Q_WHY = "Why does the four-pronged contour cut parts off?"
A_WHY = (
    "The contour is four minimal geodesics of g ds joined at four points, so it has at most four "
    "'corners' and each arc between them is the cheapest path between its ends. An arc follows an "
    "edge into a concavity only when that detour, although cheap per pixel, costs less in total "
    "than the short cut across the mouth of the concavity; for deep, narrow concavities (between "
    "legs, under a handle) the detour is several times longer and the "
    "arc takes the short cut, cutting off the part beyond it. Protrusions fare the same: only the "
    "four points can sit at their tips. Against the references this run measured: "
    "{truth_summary}. The energy has no area or balloon term, so nothing rewards enclosing more.")
TRUTH_SUMMARY_ITEM = "{name} IoU {iou:.3f} with {missed_pct:.1f}% of the object outside the contour"

Q_TUNING = "How were σ and λ chosen?"
A_TUNING = (
    "One gain λ = {gain:g} for every image: grey levels are in [0, 1] and a unit step smoothed at "
    "σ = 2 px has |∇(K_σ * I)| ≈ 0.2 per px, so λ = 1 (the formula read literally) would leave g ≥ "
    "0.83 on the strongest edge, while λ = 100 puts g ≈ 0.05 there. σ is set by hand per image, "
    "for the reason given with each image (larger where texture or clutter would otherwise make "
    "edges everywhere); it comes from no rule blind to the references. {tuned} So the choice is "
    "shown against the spread over the settings tried, each varied alone (every IoU in the "
    "table above): {sweep}. {verdict} "
    "{fragility}")
SIGMA_TUNED = ("Tuned on the reference mask itself: {names} (σ picked as the best of its sweep), "
               "so that image's IoU is an optimistic measure.")
SIGMA_NOT_TUNED = "No image's σ was picked from its sweep in this run."
SWEEP_IMAGE = "{name} IoU {low:.3f}–{high:.3f}"
FRAGILE_ITEM = "{name}: {low:d} of {total:d} settings give IoU below 0.5"
FRAGILITY = "How robust the choice is: {items}."
SWEEP_BEST = "The chosen setting is the best of its sweep on every such image."
SWEEP_NOT_BEST = "The chosen setting is not the best of its sweep on: {names}."
SWEEP_NONE = "no image with a reference was run"

Q_ENERGY = "Why does Dₚᵢ(pⱼ) equal ∫ g ds along the geodesic from pᵢ to pⱼ?"
A_ENERGY = (
    "Dₚᵢ solves the eikonal equation |∇D| = g with D(pᵢ) = 0, so it is the minimal weighted "
    "length, the least ∫ g ds over the curves C from pᵢ (the value function of the minimisation; "
    "FMM computes it). Along the minimiser, which is the curve of steepest descent of D (the "
    "characteristic, dC/ds = −∇D/|∇D|), dD/ds = ∇D · dC/ds = |∇D| = g, and integrating from pⱼ "
    "back to pᵢ gives Dₚᵢ(pⱼ) − 0 = ∫ g ds. Measured here: the sum of the four ∫ g ds along "
    "the traced geodesics matches the energy read off the distance maps to within {final_pct:.2f}% "
    "at the last iteration of every image and {worst_pct:.2f}% at worst over all iterations (the "
    "residual is the FMM and path-tracing discretisation, relatively largest when points are close "
    "together).")
