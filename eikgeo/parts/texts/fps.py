"""Answer templates of the farthest-point-sampling part (item 1.5), filled from `eikgeo.parts.fps`.

Every ``{field}`` is a path into the part's numbers (see `eikgeo.report.answers.answer`); the
per-mesh
summaries and the words that depend on the run are computed into ``numbers["words"]``.
"""

Q_COVERING = "How well does farthest point sampling cover the shapes as n grows?"
A_COVERING = (
    "The covering radius (the largest geodesic distance from any vertex to its nearest sample, "
    "i.e. the distance of the next point FPS would pick; the table above gives it for every mesh "
    "and n) {trend} as n grows; an even "
    "spread over an area A would give about √(2A/(3√3·n)) (hexagonal discs, the thinnest "
    "covering), and the measured radii are {ratio_min:.2f}–{ratio_max:.2f} times that. Greedy FPS "
    "is a 2-approximation of the optimal covering (the k-centre problem): its samples are at least "
    "one covering radius apart, so discs of half that radius around them are disjoint.")

Q_WEIGHTED = "What does the weighted (anisotropic) variant do?"
A_WEIGHTED = (
    "With slowness 1 + |H|/mean|H| (|H| the unsigned mean curvature clipped at its {clip:.0f}th "
    "percentile; range {cost_lo:.2f}–{cost_hi:.2f} on {mesh}), the most curved quarter of {mesh}'s "
    "area receives {share_w:.0%} of the first {n_ref} weighted samples against {share_u:.0%} of "
    "the uniform ones: the weighted metric {direction} curved regions, and "
    "FPS, which spreads points evenly in the metric it is given, {consequence}.")

#: Words for A_WEIGHTED chosen by the measured shares.
MORE_CURVED = ("stretches", "puts more points there and fewer on the flat parts")
NOT_MORE_CURVED = ("stretches", "does not put more points there on this mesh (the curvature is "
                   "too even for the weighting to matter)")

#: Caption texts of the figures.
CAPTION_UNIFORM = (
    "Farthest point sampling with increasing n (red dots over the grey mesh); each row (one "
    "mesh) is one greedy run from vertex {first}, so the points of a smaller n are the first "
    "points of the larger ones.")
CAPTION_WEIGHTED = (
    "Anisotropic FPS: the slowness 1 + |H|/mean|H| (right; |H| the unsigned mean curvature clipped "
    "at its {clip:.0f}th percentile; colour from 1 to the {colour:.0f}th percentile of the "
    "slowness, saturated above) and the samplings it "
    "gives (blue) next to uniform FPS (red) for the same n; one row per mesh.")
