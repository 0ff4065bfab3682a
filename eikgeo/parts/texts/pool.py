"""Answer templates of the pool part (item 1.2), filled from `eikgeo.parts.pool` numbers.

Every ``{field}`` is a key of the part's numbers (see `eikgeo.report.answers.answer`); words that
depend
on the run (``bends towards`` / ``does not bend towards``, ``longer`` / ``shorter``) are computed
into the numbers.
"""

Q_OPL = "What is the optical path length between the two points, and is it symmetric?"
A_OPL = (
    "FMM with slowness n gives OPL {opl_s2t:.2f} from the source (water) point to the target (air) "
    "point and {opl_t2s:.2f} the other way ({sym_pct:.2g}% apart). Integrating n along the traced "
    "paths gives {cost_t2s:.2f} and {cost_s2t:.2f}; the straight segment would cost "
    "{straight:.2f}, so the bent ray's optical path differs from the straight one's by "
    "{saving_pct:+.1f}%. The ray is {length:.1f} px long, of which {pockets:.1f} px run below the "
    "surface layer through cells whose index is nearer air's than water's (air pockets), where "
    "light is faster.")

Q_SNELL = "Does the traced path obey Snell's law at the air–water surface?"
A_SNELL = (
    "Measured on chords of the traced path in uniform air (rows {air_r0:.0f}–{air_r1:.0f}) and "
    "uniform water (rows {water_r0:.0f}–{water_r1:.0f}) on either side of the transition layer "
    "(rows {layer_top}–{layer_bottom}, 98% of the index change): θ = {theta_air:.2f}° to the "
    "normal in air and {theta_water:.2f}° in water, so n₁ sin θ₁ = {s_air:.4f} against n₂ sin θ₂ = "
    "{s_water:.4f} ({snell_pct:.2g}% apart). The ray {bend} the normal on entering the slower "
    "(denser) medium, and Snell's law predicts θ₂ = {predicted:.2f}° in water from the measured "
    "θ₁. In a layered medium n·sin θ is constant along the ray, the continuous form of the same "
    "law; the figure shows it along the traced path through the layer.")
A_SNELL_NOT_APPLICABLE = (
    "The Snell check needs a horizontal surface between a low-index medium at the target and a "
    "high-index one at the source; on this index image it does not apply: {reason}.")

Q_GRAPH = ("Repeating 1.1c: how does Dijkstra on the index-of-refraction image compare with the "
           "FMM optical path?")
A_GRAPH = (
    "On the 8-connected pixel graph with edge weight (nᵤ + nᵥ)/2 × edge length (1 or √2 px), "
    "Dijkstra (scipy.sparse.csgraph, exact on its graph) gives OPL {dij_s2t:.2f} from the source "
    "and {dij_t2s:.2f} from the target, {dij_pct:+.2f}% against FMM's {fmm:.2f}: the graph path is "
    "{dij_word}. The graph measures each step only along its eight lattice directions, so a "
    "segment at angle φ to the nearest axis costs cos φ + (√2 − 1) sin φ times its Euclidean "
    "length (up to 1/cos 22.5° ≈ 1.082 at φ = 22.5°): measured so, the FMM ray itself would cost "
    "{lattice_fmm:.2f} ({lattice_pct:+.2f}%). Dijkstra's optimum {dij_vs_lattice}. Its path is a "
    "staircase of {steps:d} axis and diagonal steps that stays within {max_dev:.1f} px of the FMM "
    "ray (mean {mean_dev:.1f} px); it refracts only in the average sense (it cannot hold any angle "
    "but 0°, 45° or 90°), while the FMM ray solves the continuous eikonal equation |∇T| = n and "
    "may hold any angle.")
#: Words for ``dij_vs_lattice``, chosen by the numbers.
BELOW_LATTICE = ("does not exceed that: it may trade the ray's exact angles for lattice-friendlier "
                 "ones")
ABOVE_LATTICE = ("exceeds that: the graph samples n only at pixel centres, where the ray's "
                 "polyline is sampled between them")
