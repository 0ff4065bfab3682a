"""Spectrum slicing for the low end of ``L φ = λ M φ`` (private; used by :mod:`spectral.eigen`).

The interval ``[b_0, b_S)`` holding the first ``k`` eigenvalues (``ν(b_0) = 0 < k ≤ ν(b_S)``,
bracketed from Weyl's law) is cut into slices of about 60 eigenvalues (80 from k = 600). The
Sylvester inertia of ``L − βM`` at each boundary β, read off the pivots of its sparse LDLᵀ, counts
exactly the eigenvalues below β. Each slice ``[a, b)`` is solved by block Lanczos with full
M-orthogonalization on the two-shift operator ``T₁T₂``, ``T_i = (L − σ_iM)⁻¹ M``, with
``σ_{1,2} = c ∓ d/√2`` around a centre c near the midpoint (d its distance to the nearer edge):
``μ = 1/((λ − σ₁)(λ − σ₂))``, and every eigenvalue of the slice, on either side of the shifts or
between them, has ``|μ|`` at least its least value at the edges (the threshold; with c off the
midpoint, eigenvalues just beyond the nearer edge may pass it too, and the Rayleigh–Ritz
values outside the slice are dropped). The bottom slice (``a < 0``) is one-sided: σ = a and
``T`` itself. Shifts found (after three block steps) to make ``|μ|`` exceed 40000 times the
slice's least value (an eigenvalue within ~1e-5 d of a shift) are moved: to the first trial
centre (±5 %, ±10 %, … of the half-width) clear of the eigenvalues near the shifts that those
steps estimate. Converged Ritz vectors get one more step of the operator and a Rayleigh–Ritz
with ``L``. A slice is accepted only when the number of
pairs found in it equals its inertia count and every pair passes the residual test: that proves
that no eigenvalue was missed or repeated. A converged slice with a few pairs just above the
residual bound (the rounding floor of the slice's edge) refines them by one inverse-iteration
step at their own shifts and a new Rayleigh–Ritz. A slice that fails within its Krylov budget is
split in two at a counted middle (a half that fails again recounts its ends); a slice pays at
most ``SLICE_FACTORIZATIONS`` factorizations before it is split. A big pencil moves its inner
boundaries out of clusters seen by a short shift-invert probe of each boundary's count. The
solves of an indefinite factor whose pivot-free LDLᵀ has grown (the backward error of its first
solve, measured) get one step of iterative refinement each (:class:`_CheckedFactor`); a big
pencil's slice first moves its shifts once instead (:class:`_Grown`). Slices run on a thread
pool, one BLAS thread each, each started as soon as its two boundaries are placed.

Use: ``evals, evecs, info = slice_spectrum(L, M, k, tol=1e-10, n_jobs=2)`` for sparse symmetric
``L`` (positive semi-definite) and ``M`` (positive definite); it raises :class:`SlicingError`
(public as :class:`spectral.SlicingError`) when ``L`` is not semi-definite and
:class:`NotConvergedError` when a slice cannot be certified, on which
:func:`spectral.sparse_spectrum` falls back to :func:`shift_invert_spectrum`, the certified
ARPACK route. Measurements and the history of these choices: ``docs/library/spectral.md``.
"""

import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from threadpoolctl import threadpool_limits

from meshgeo import Progress
from meshgeo.tolerances import BACKWARD_ERROR_FLOOR, EIGENVALUE_CLUSTER_RTOL, ORTHONORMALITY_ATOL

from . import _ldl_kernels as _k
from ._ldl import ShiftedPencil
from ._options import UNSET, resolve_jobs

#: Trial centres of a slice (the middle, then ±5 %, ±10 %, … of its half-width), tried in turn
#: while the shifts lie too close to an eigenvalue.
SHIFT_ATTEMPTS = 12
#: A converged slice with at most this many pairs above the residual bound refines them
#: (inverse iteration at their own shifts) instead of building more Krylov vectors.
REFINE_MAX_PAIRS = 32
#: A refinement factors once for each group of pairs closer than this fraction of the slice's
#: width (a cluster's members, often exactly degenerate, share one shift and one inverse
#: iteration of their block; the icosphere's l = 7 cluster made one factorization a pair).
REFINE_GROUP = 1e-6
#: Refinements tried per Lanczos run of a slice: after a failed one the Lanczos steps go on (a
#: refinement at every later check factored again for every pair: 998 factorizations for one
#: k = 200 spectrum of the 41k icosphere).
REFINE_ATTEMPTS = 2
#: Factorizations one slice may pay (its shifts, moved shifts and refinements) before it is
#: given up and split: the bound of a slice's cost.
SLICE_FACTORIZATIONS = 10
#: Slice boundaries of a big pencil are probed (a few shift-invert block steps on the factor of
#: the count) and moved into a gap when at least ``EDGE_CLUSTER`` eigenvalues lie within
#: ``EDGE_NEAR`` of the slice width of them: a cluster just beyond a slice's edge has nearly the
#: edge's ``|μ|`` and keeps the slice from converging (the 164k icosphere's boundaries 1.9 % and
#: 1.2 % of a width below its 21- and 27-fold clusters made two slices fail and split).
EDGE_NEAR = 0.03
EDGE_CLUSTER = 6
#: How far (fraction of the slice width) a boundary may move, and the block steps of its probe.
EDGE_WINDOW = 0.2
EDGE_PROBE_STEPS = 6
#: The pivot-free LDLᵀ of an indefinite ``L − σM`` can grow (a small pivot met on the way): its
#: solves are then backward stable only to ``η ‖L − σM‖`` with η far above ε (the 164k icosphere's
#: shift 112.6: η = 8.8e-13, 4000 ε), and every pair the factor serves has its relative residual
#: floored near ``η ‖L − σM‖ / λ`` (7.8e-10 there, against tol 1e-10). The first solve of a factor
#: of a slice measures η; when that floor would exceed ``SOLVE_ACCURACY · tol`` at the slice's
#: smallest λ, every solve of the factor gets one step of iterative refinement (η → ε). A pair's
#: residual measured at 0.5–0.8 of that floor; 0.1 refined all 6 indefinite factors of k = 200 on
#: the 164k sphere (27.0 s wall), 0.5 only the one at 112.6 (17.8–19.7 s), same certificate.
SOLVE_ACCURACY = 0.5
#: A big pencil's slice whose shift factorization has grown moves its shifts (once) instead
#: of refining every solve (:class:`_Grown`).
MOVE_GROWN = True
#: Slices on a pool start as soon as their boundaries are placed (:func:`_solve_pipelined`)
#: instead of after the whole plan.
PIPELINE = True
#: Partial reorthogonalization: a new block is corrected against the basis only when some
#: coefficient of it exceeds √ε of its norm (semi-orthogonality keeps the Ritz values and
#: vectors accurate to rounding, Simon 1984), and then the next block too.
PARTIAL_ORTHO = float(np.sqrt(np.finfo(np.float64).eps))
TOO_CLOSE = "too close"
#: Two-sided slices: shifts ``σ_c ± SHIFT_SPREAD · d`` (d the distance of σ_c to the nearer edge)
#: and the operator ``(L − σ₁M)⁻¹M (L − σ₂M)⁻¹M``, ``μ = 1/((λ − σ₁)(λ − σ₂))``; 0 would be the
#: folded ``((L − σ_cM)⁻¹M)²``. With 1/√2, ``|μ|`` is the same at the nearer edge and midway
#: between the shifts (the least over the slice), and falls off outside twice as steeply as
#: folded (relative gap 4ε against 2ε at ε beyond the edge); an eigenvalue at δ from a shift
#: raises ``|μ|`` only as 1/δ, not 1/δ² (measurements: docs/library/spectral.md).
SHIFT_SPREAD = float(np.sqrt(0.5))
#: The first convergence check after this many Krylov vectors per pair of a two-sided slice.
FIRST_CHECK = 2.6
#: The largest ``|μ|`` allowed over the slice's threshold (an eigenvalue nearer a shift drowns
#: the slice's edge in rounding: the shifts are moved); folded, a distance of 1/200 half-width.
DYNAMIC_RANGE = 200.0**2


class _Stopped(Exception):
    """A slice abandoned because the spectrum was interrupted (:attr:`_Problem.stop`)."""


class _OverBudget(Exception):
    """A slice that would pay more than ``SLICE_FACTORIZATIONS`` factorizations (it is split)."""


class _Grown(Exception):
    """A slice's shift whose factorization has grown (:class:`_CheckedFactor`): the slice moves
    its shifts (one more attempt) instead of refining every solve."""


def _filter(shifts, lam):
    """``|Π_i 1/(λ − σ_i)|`` at the points ``lam`` (inf at a shift)."""
    out = np.ones_like(np.asarray(lam, dtype=np.float64))
    for shift in shifts:
        out = out * np.abs(np.asarray(lam) - shift)
    with np.errstate(divide="ignore"):
        return 1.0 / out


def _threshold(shifts, lower, upper):
    """The least ``|Π 1/(λ − σ_i)|`` over ``λ ∈ [lower, upper]``: at an edge or, for two shifts,
    midway between them."""
    points = [lower, upper] + ([0.5 * (shifts[0] + shifts[1])] if len(shifts) == 2 else [])
    return float(_filter(shifts, np.array(points)).min())


class SlicingError(RuntimeError):
    """The slicing solver could not certify a slice (count mismatch after all retries)."""


class NotConvergedError(SlicingError):
    """A slice (or the whole count) could not be certified within the solver's budget; the input
    itself is fine, another solver may succeed."""


def _identity(x):
    return x


def _cholesky_or_none(gram):
    """Upper ``R`` with ``gram = Rᵀ R`` when ``gram`` is safely positive definite (every pivot
    above ``1e-20`` of the largest diagonal entry, as the eigenvalue test of the rank-deficient
    path), else None."""
    try:
        chol = np.linalg.cholesky(gram).T
    except np.linalg.LinAlgError:
        return None
    pivots = np.diag(chol) ** 2
    if not (pivots > 1e-20 * max(gram.diagonal().max(), 1e-300)).all():
        return None
    return chol


class _CheckedFactor:
    """A factorization used for solves, with iterative refinement when it needs it.

    The first :meth:`solve` measures the normwise backward error η of its result (one product
    with ``L − σM``); if ``η ‖L − σM‖₁ > SOLVE_ACCURACY · tol · scale`` (``scale`` the smallest
    ``|λ|`` the factor serves), that solve and every later one take one refinement step,
    ``x += F⁻¹ (b − (L − σM) x)``; otherwise the solves are the factor's own, bit for bit. A
    positive definite factor (no negative pivot) is backward stable and never checked.
    """

    def __init__(self, problem, factor, scale, *, movable=False):
        self.problem = problem
        self.factor = factor
        self.shift = factor.shift
        self.negative = factor.negative
        self.scale = abs(scale)
        self.refine = False if factor.negative == 0 else None  # None: not yet measured
        self.backward_error = None
        self.movable = movable  # raise _Grown instead of refining (a slice's shift)

    def _residual(self, rhs, x):
        problem = self.problem
        return rhs - (problem.work_stiffness @ x - self.shift * problem.apply_mass(x))

    def solve(self, rhs, *, overwrite=False):
        """``(L − σM)⁻¹ rhs`` (work space), refined when the factor needs it."""
        if self.refine is False:
            return self.factor.solve(rhs, overwrite=overwrite)
        saved = rhs.copy() if overwrite else rhs
        x = self.factor.solve(rhs, overwrite=overwrite)
        if self.refine is None:
            problem = self.problem
            residual = self._residual(saved, x)
            norm = problem.work_norm + abs(self.shift) * problem.work_mass_norm
            scale = norm * np.linalg.norm(x, axis=0) + np.linalg.norm(saved, axis=0)
            eta = float((np.linalg.norm(residual, axis=0) / scale).max())
            self.backward_error = eta
            self.refine = eta * norm > SOLVE_ACCURACY * problem.tol * max(self.scale, 1e-300)
            if self.refine and self.movable:
                raise _Grown
            if self.refine:
                with problem._count_lock:
                    problem.refined_factors += 1
                x += self.factor.solve(residual, overwrite=True)
            return x
        x += self.factor.solve(self._residual(saved, x), overwrite=True)
        return x


class _Problem:
    """One pencil: its factorizations, residual tests and the slice solver.

    With a diagonal ``M`` the work is done on the standard form ``S⁻¹ L S⁻¹ y = λ y``,
    ``S = M^½``, ``φ = S⁻¹ y`` (Euclidean inner products: no mass products in the
    orthogonalization); residuals are always judged on the original pencil.
    """

    def __init__(self, stiffness, mass, *, tol, block, seed):
        self.stiffness = stiffness.tocsr()
        self.mass = mass.tocsr()
        self.n = stiffness.shape[0]
        self.tol = tol
        self.block = block
        self.seed = seed
        self.stiffness_norm = float(abs(self.stiffness).sum(axis=0).max())  # ‖L‖₁
        self.mass_norm = float(abs(self.mass).sum(axis=0).max())
        self.scale = self.stiffness_norm / self.mass_norm  # ~ the largest eigenvalue
        off_diagonal = self.mass - sp.diags(self.mass.diagonal())
        off_diagonal.eliminate_zeros()
        if off_diagonal.nnz == 0:
            self.mass_diagonal = self.mass.diagonal()
            self.unscale = 1.0 / np.sqrt(self.mass_diagonal)
            scaling = sp.diags(self.unscale)
            self.work_stiffness = (scaling @ self.stiffness @ scaling).tocsr()
            work_mass = sp.identity(self.n, format="csr")
            self.apply_mass = _identity
        else:
            self.mass_diagonal = None
            self.unscale = None
            self.work_stiffness = self.stiffness
            work_mass = self.mass
            self.apply_mass = lambda x: self.mass @ x
        self.identity_mass = self.unscale is not None
        self.work_norm = float(abs(self.work_stiffness).sum(axis=0).max())  # ‖·‖₁ of the work
        self.work_mass_norm = float(abs(work_mass).sum(axis=0).max())  # pencil, for _CheckedFactor
        self.pencil = ShiftedPencil(self.work_stiffness, work_mass)
        self.factorizations = 0
        self._count_lock = threading.Lock()  # factorizations run on several threads
        self.splits = 0
        self.refined = 0
        self.refined_factors = 0  # factors whose solves are iteratively refined
        self.kept = {}  # shift -> factorization kept from an inertia count for a later solve
        self.map = map  # how independent factorizations run; slice_spectrum may use a pool
        # set by slice_spectrum when the caller is interrupted (Ctrl-C) or a slice failed: the
        # slices still running on the pool's threads stop at their next factorization or block
        # step instead of running to the end (the pool's exit waits for them)
        self.stop = threading.Event()

    def to_original(self, vectors):
        """Work-space vectors ``y`` as eigenvectors ``φ`` of the original pencil."""
        return vectors if self.unscale is None else vectors * self.unscale[:, None]

    # ------------------------------------------------------------------ inertia
    def factor(self, shift, budget=None):
        """A non-singular factorization at ``shift`` (nudged off an exact pivot breakdown);
        ``budget`` (a one-item list, a slice's factorizations left) is decremented, and
        :class:`_OverBudget` raised when it is spent."""
        scale = max(abs(shift), 1e-6 * self.scale)
        for attempt in range(8):
            if self.stop.is_set():
                raise _Stopped
            if budget is not None:
                if budget[0] <= 0:
                    raise _OverBudget
                budget[0] -= 1
            factor = self.pencil.factor(shift)
            with self._count_lock:  # `+=` from two threads could lose one
                self.factorizations += 1
            if not factor.singular:
                return factor
            shift = shift + scale * 1e-9 * 10.0**attempt
        raise NotConvergedError(f"L − σM stays singular near σ = {shift:g}")

    def count_below(self, bound, *, keep=False):
        """``(bound, ν)``: the exact number of eigenvalues below ``bound`` (possibly nudged).

        ``keep=True`` keeps the factorization for :meth:`factor_kept` (the bottom slice solves
        at its lower bound, which the plan has already factored for its count).
        """
        factor = self.factor(bound)
        if keep:
            self.kept[factor.shift] = factor
        return factor.shift, factor.negative

    def nearby(self, factor, width, seed):
        """Estimates of the eigenvalues nearest ``factor.shift``: ``EDGE_PROBE_STEPS`` block
        steps of ``(L − σM)⁻¹M`` (shift-invert: the nearest eigenvalues dominate) and a
        Rayleigh–Ritz with ``L``; only Ritz values whose residual bound ``‖Ly − θMy‖`` (an
        eigenvalue lies that close) is below ``EDGE_NEAR · width`` are returned, ascending (the
        Ritz values themselves are closer: the 164k icosphere's 21-fold cluster at 109.93 is
        seen at 109.91–109.94 with residuals 0.5–3 from a boundary 1.3 below it). Not a
        certificate: where the boundary goes only decides how fast the slices converge."""
        rng = np.random.default_rng([self.seed, seed, 7])
        b = min(self.block, self.n)
        q, mq, _ = self._orthonormalize(rng.standard_normal((self.n, b)), None, None, rng)
        blocks, mass_blocks = [q], [mq]
        for _ in range(EDGE_PROBE_STEPS - 1):
            if self.stop.is_set():
                raise _Stopped
            basis = np.concatenate(blocks, axis=1)
            mass_basis = basis if self.identity_mass else np.concatenate(mass_blocks, axis=1)
            q, mq, _ = self._orthonormalize(factor.solve(mq), basis, mass_basis, rng)
            blocks.append(q)
            mass_blocks.append(mq)
        basis = np.concatenate(blocks, axis=1)
        stiff = self.work_stiffness @ basis
        projected = basis.T @ stiff
        theta, z = np.linalg.eigh(0.5 * (projected + projected.T))
        mass_basis = basis if self.identity_mass else np.concatenate(mass_blocks, axis=1)
        residual = np.linalg.norm(stiff @ z - (mass_basis @ z) * theta, axis=0)
        return np.sort(theta[residual <= EDGE_NEAR * width])

    def place_boundary(self, bound, width, seed):
        """``(bound, ν)`` of a slice boundary planned at ``bound``: kept where the probe
        (:meth:`nearby`) sees fewer than ``EDGE_CLUSTER`` eigenvalues within ``EDGE_NEAR ·
        width``, else moved to the middle of the widest gap between the estimates within
        ``EDGE_WINDOW · width`` (the window's ends count as estimates) and counted there."""
        factor = self.factor(bound)
        estimates = self.nearby(factor, width, seed)
        if (np.abs(estimates - factor.shift) < EDGE_NEAR * width).sum() < EDGE_CLUSTER:
            return factor.shift, factor.negative
        low, high = factor.shift - EDGE_WINDOW * width, factor.shift + EDGE_WINDOW * width
        points = np.r_[low, estimates[(estimates > low) & (estimates < high)], high]
        widest = int(np.argmax(np.diff(points)))
        return self.count_below(0.5 * (points[widest] + points[widest + 1]))

    def factor_kept(self, shift, budget=None):
        """The factorization at ``shift``: the one kept by :meth:`count_below` if any (then
        released), otherwise a new one."""
        factor = self.kept.pop(shift, None)
        return factor if factor is not None else self.factor(shift, budget)

    # ------------------------------------------------------------------ residuals
    def residuals(self, evals, evecs):
        """Relative residuals ``‖Lφ − λMφ‖ / ‖Lφ‖`` and normwise backward errors of work-space
        pairs, measured on the original pencil."""
        if self.mass_diagonal is not None:  # one fused pass over the rows (no (n, k) temporaries)
            stiffness = self.stiffness
            res, stiff, norm = _k.pair_residuals(
                stiffness.indptr, stiffness.indices, stiffness.data, self.unscale,
                self.mass_diagonal, np.ascontiguousarray(evecs, dtype=np.float64),
                np.ascontiguousarray(evals, dtype=np.float64))
            res, stiff, norm = np.sqrt(res), np.sqrt(stiff), np.sqrt(norm)
            with np.errstate(divide="ignore", invalid="ignore"):
                relative = res / stiff
            backward = res / ((self.stiffness_norm + np.abs(evals) * self.mass_norm) * norm)
            return relative, backward
        evecs = self.to_original(evecs)
        stiff = self.stiffness @ evecs
        if self.mass_diagonal is not None:
            mass = self.mass_diagonal[:, None] * evecs
        else:
            mass = self.mass @ evecs
        res = np.linalg.norm(stiff - mass * evals, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            relative = res / np.linalg.norm(stiff, axis=0)
        backward = res / (
            (self.stiffness_norm + np.abs(evals) * self.mass_norm) * np.linalg.norm(evecs, axis=0)
        )
        return relative, backward

    def accepted(self, evals, evecs):
        """Relative residual ≤ tol, or a backward error at the rounding floor: the pair is then an
        exact eigenpair of ``(L + E, M + F)``, ``‖E‖ ≤ 1e-13 ‖L‖``, ``‖F‖ ≤ 1e-13 ‖M‖``, as
        accurate as floating point allows (the relative residual's own floor ``ε ‖L‖ ‖φ‖ / ‖Lφ‖``
        is above tol for numerically zero λ and for smooth φ on meshes with a huge vertex
        valence)."""
        relative, backward = self.residuals(evals, evecs)
        return (relative <= self.tol) | (backward <= BACKWARD_ERROR_FLOOR)

    # ------------------------------------------------------------------ orthonormalization
    def _orthonormalize(self, w, basis, mass_basis, rng, *, state=None):
        """M-orthonormalize ``w`` (n, b) against ``basis`` and itself.

        Returns ``(q, M q, coef)`` with ``w − basis (basisᵀ M w) ≈ q coef``. Block classical
        Gram–Schmidt (a second pass when needed; with ``state``, the Lanczos loop's, the
        correction is skipped while every coefficient is below ``PARTIAL_ORTHO`` of the column's
        norm), then Cholesky QR twice; directions lost to rank deficiency (an invariant subspace
        was found) are replaced by fresh random ones, with ``coef`` rows 0.
        """
        mw = self.apply_mass(w)
        gram = w.T @ mw
        if basis is not None:
            # "twice is enough" (Kahan–Parlett): a second pass only when the first removed most
            # of some column, i.e. when cancellation may have left it non-orthogonal
            before = np.sqrt(gram.diagonal())
            # thin products as (b, n)·(n, m): measured 1.2–1.5× the speed of (m, n)·(n, b) here
            h = (w.T @ mass_basis).T
            if state is None or state["force"] or (np.abs(h) > PARTIAL_ORTHO * before).any():
                wt = w.T
                wt -= h.T @ basis.T
                removed = np.einsum("ij,ij->j", h, h)
                if (removed <= 0.01 * before**2).all():
                    # w' = w − Q h has w'ᵀMw' = wᵀMw − hᵀh (QᵀMQ = I, h = QᵀMw), to ε‖w‖² as
                    # the product itself; no cancellation: a column keeps ≥ 99 % of its norm²
                    gram = gram - h.T @ h
                else:
                    mw = self.apply_mass(w)
                    gram = w.T @ mw
                    if (np.sqrt(np.maximum(gram.diagonal(), 0.0)) < 0.7 * before).any():
                        wt -= (w.T @ mass_basis) @ basis.T
                        gram = w.T @ self.apply_mass(w)
                if state is not None:  # the next block is corrected too (partial reorth.)
                    state["force"] = not state["force"]
                    state["done"] += 1
            elif state is not None:
                state["skipped"] += 1
        gram = 0.5 * (gram + gram.T)
        chol = _cholesky_or_none(gram)
        if chol is not None:  # full rank (the usual case): gram = Rᵀ R, one Cholesky QR done
            w = w @ np.linalg.inv(chol)
            coef = chol
        else:  # rank deficient: an eigensolve finds the lost directions
            s, u = np.linalg.eigh(gram)
            keep = s > 1e-20 * max(s.max(), 1e-300)
            coef = np.eye(w.shape[1])
            if not keep.all():
                good = int(keep.sum())
                w = np.concatenate([(w @ u[:, keep]) / np.sqrt(s[keep]),
                                    rng.standard_normal((self.n, w.shape[1] - good))], axis=1)
                coef = np.zeros_like(gram)
                coef[:good] = np.sqrt(s[keep])[:, None] * u[:, keep].T
                for _ in range(2):
                    if basis is not None:
                        w[:, good:] -= basis @ (mass_basis.T @ w[:, good:])
                    w[:, good:] -= w[:, :good] @ (self.apply_mass(w[:, :good]).T @ w[:, good:])
        # Cholesky QR (again): after a first pass the Gram matrix is I to about κ² ε, and the
        # second makes the block orthonormal to rounding
        for _ in range(1 if chol is not None else 2):
            gram = w.T @ self.apply_mass(w)
            chol = np.linalg.cholesky(0.5 * (gram + gram.T)).T  # gram = Rᵀ R
            w = w @ np.linalg.inv(chol)
            coef = chol @ coef
        return w, self.apply_mass(w), coef

    # ------------------------------------------------------------------ one slice
    def solve_slice(self, lower, upper, count, index):
        """All ``count`` eigenpairs in ``[lower, upper)``; ``(evals, evecs, stats)``, or None
        when the slice cannot be certified within its Krylov and factorization budgets."""
        if count == 0:
            return np.zeros(0), np.zeros((self.n, 0)), {"krylov": 0}
        budget = [SLICE_FACTORIZATIONS]
        try:
            return self._solve_slice(lower, upper, count, index, budget)
        except _OverBudget:
            return None

    def _solve_slice(self, lower, upper, count, index, budget):
        # The bottom slice (lower < 0 ≤ λ) is one-sided: σ = lower makes L − σM positive definite
        # and T alone puts the slice at the top of its spectrum; keeping |λ − σ| ~ λ there also
        # keeps ‖Lφ − λMφ‖/‖Lφ‖ small for the smallest λ, which a midpoint shift would not.
        one_sided = lower < 0
        half = 0.5 * (upper - lower)
        near = np.zeros(0)  # eigenvalues seen too close to a shift tried before
        # a big pencil moves the shifts once when a factorization of them has grown (its solves
        # would each need a refinement step: ~2 solves and a product, for the whole slice) at
        # the price of two factorizations; a second growth is refined
        movable = self.pencil.structure.supernodal and MOVE_GROWN
        for attempt in range(SHIFT_ATTEMPTS):
            if one_sided:
                shifts = (lower,)
            else:  # the middle, then ±5 %, ±10 %, … of the half-width
                center = lower + half * (1.0 + (-1) ** attempt * 0.05 * ((attempt + 1) // 2))
                apart = SHIFT_SPREAD * min(center - lower, upper - center)
                shifts = (center - apart, center + apart)
                # skip, without factoring, shifts that would be too close to an eigenvalue
                # estimated by an earlier attempt (a quarter of the dynamic range allowed:
                # estimates are rough)
                if len(near) and (_filter(shifts, near).max() / _threshold(shifts, lower, upper)
                                  > 0.25 * DYNAMIC_RANGE):
                    continue
            # the pairs' smallest |λ| is the slice's lower edge (two-sided: lower > 0)
            if one_sided:
                factors = (_CheckedFactor(self, self.factor_kept(lower, budget), lower),)
            elif shifts[0] == shifts[1]:
                factors = (_CheckedFactor(self, self.factor(shifts[0], budget), lower,
                                          movable=movable),) * 2
            else:
                factors = (_CheckedFactor(self, self.factor(shifts[0], budget), lower,
                                          movable=movable),
                           _CheckedFactor(self, self.factor(shifts[1], budget), lower,
                                          movable=movable))
            try:
                out = self._lanczos(factors, lower, upper, count, index, budget)
            except _Grown:
                movable = False
                continue
            if isinstance(out, tuple) and out[0] is TOO_CLOSE:
                near = np.concatenate([near, out[1]])
                continue
            return out
        return None

    def _lanczos(self, factors, lower, upper, count, index, budget):
        """Block Lanczos of one slice on ``Π_i (L − σ_i M)⁻¹ M`` (the factors at σ_i): pairs,
        None, or ``(TOO_CLOSE, estimates)`` (move the shifts away from the eigenvalues estimated
        near them)."""
        one_sided = len(factors) == 1
        shifts = tuple(factor.shift for factor in factors)
        threshold = _threshold(shifts, lower, upper)
        rng = np.random.default_rng([self.seed, index])
        b = min(self.block, self.n)
        max_dim = min(self.n, int(3 * count + 12 * b + 100))
        basis = np.empty((self.n, max_dim + b), order="F")  # column blocks stay contiguous
        mass_basis = basis if self.identity_mass else np.empty((self.n, max_dim + b), order="F")
        alphas, betas = [], []
        start = rng.standard_normal((self.n, b))
        q, mq, _ = self._orthonormalize(start, None, None, rng)
        ortho = {"force": False, "done": 0, "skipped": 0}
        basis[:, :b] = q
        if not self.identity_mass:
            mass_basis[:, :b] = mq
        # Measured on FAUST slices of 25–150 pairs: all pairs converge at 2.6–4 Krylov vectors
        # per pair with two shifts (3.2–3.6 folded), 5–6.5 one-sided; the first look (an
        # O(dim³) projected eigensolve) comes about then, later ones are paced by the pairs
        # still missing
        next_check = max(int((4.5 if one_sided else FIRST_CHECK) * count), 3 * b)
        dim = b
        refinements = [REFINE_ATTEMPTS]
        while True:
            if self.stop.is_set():
                raise _Stopped
            # the two-shift operator T₁T₂: the slice's eigenvalues become its largest in
            # magnitude, |μ| ≥ threshold
            w = factors[0].solve(mq)
            if not one_sided:
                w = factors[1].solve(self.apply_mass(w))
            if dim > b:
                w -= basis[:, dim - 2 * b : dim - b] @ betas[-1].T
            alpha = mq.T @ w
            alpha = 0.5 * (alpha + alpha.T)
            w -= q @ alpha
            alphas.append(alpha)
            q, mq, beta = self._orthonormalize(w, basis[:, :dim], mass_basis[:, :dim], rng,
                                               state=ortho if PARTIAL_ORTHO else None)
            betas.append(beta)
            if len(alphas) == 3 and not one_sided:
                # An eigenvalue very near a shift would make the slice's edge eigenvalues
                # DYNAMIC_RANGE times smaller than the largest |μ| and drown them in rounding.
                # That eigenvalue dominates the Krylov space at once, so three block steps show
                # it; move the shifts then.
                mu, s = np.linalg.eigh(self._projection(alphas, betas))
                if np.abs(mu).max() > DYNAMIC_RANGE * threshold:
                    # the eigenvalues nearest a shift dominate the Krylov space: the Rayleigh
                    # quotients of the top Ritz vectors estimate them, so that the next shifts
                    # can avoid them
                    top = np.argsort(np.abs(mu))[-b:]
                    y = basis[:, :dim] @ s[:, top]
                    quotients = (np.einsum("ij,ij->j", y, self.work_stiffness @ y)
                                 / np.einsum("ij,ij->j", y, self.apply_mass(y)))
                    return TOO_CLOSE, quotients
            if dim >= next_check or dim + b > max_dim:
                result = self._extract(alphas, betas, basis[:, :dim], factors, threshold,
                                       lower, upper, count, budget, refinements)
                if not isinstance(result, int):
                    evals, evecs = result
                    return evals, evecs, {"krylov": dim, "shifts": shifts,
                                          "reorthogonalized": ortho["done"],
                                          "reorthogonalization_skipped": ortho["skipped"]}
                if dim + b > max_dim:
                    return None
                next_check = dim + max(b, int(2.5 * result))
            basis[:, dim : dim + b] = q
            if not self.identity_mass:
                mass_basis[:, dim : dim + b] = mq
            dim += b

    @staticmethod
    def _projection(alphas, betas):
        """The block tridiagonal projection ``T_m`` (symmetric, dense)."""
        b = alphas[0].shape[0]
        m = len(alphas)
        tri = np.zeros((m * b, m * b))
        for j in range(m):
            tri[j * b : (j + 1) * b, j * b : (j + 1) * b] = alphas[j]
            if j + 1 < m:
                tri[(j + 1) * b : (j + 2) * b, j * b : (j + 1) * b] = betas[j]
                tri[j * b : (j + 1) * b, (j + 1) * b : (j + 2) * b] = betas[j].T
        return tri

    def _extract(self, alphas, betas, basis, factors, threshold, lower, upper, count, budget,
                 refinements):
        """Converged ``(evals, evecs)`` of the slice, or the number of pairs still missing;
        every λ of ``[lower, upper]`` has ``|μ| = |Π 1/(λ − σ_i)| ≥ threshold``. A refinement
        (:meth:`_refine`) is tried while ``refinements[0]`` (decremented) is positive."""
        b = alphas[0].shape[0]
        tri = self._projection(alphas, betas)
        # dense divide and conquer on the (m b)² projection: measured 2.5–3× faster than the
        # banded selective solver (dsbevx) at the sizes met here (m b = 170–400, b = 8)
        mu, s = np.linalg.eigh(tri)
        top = np.abs(mu) >= 0.8 * threshold
        mu, s = mu[top], s[:, top]
        ritz_residual = np.linalg.norm(betas[-1] @ s[-b:], axis=0)
        wanted = np.abs(mu) >= threshold
        converged = ritz_residual <= self.tol * np.abs(mu)
        missing = count - int((wanted & converged).sum())
        if missing > 0 or not converged[wanted].all():
            return max(missing, 1)
        # One more step of the operator damps what rounding left along far eigenvectors (the
        # iteration stalls at ‖Lφ − λMφ‖/‖Lφ‖ ~ 1e-10 without it); then Rayleigh–Ritz with L
        # separates λ that share a μ (either side of the shifts) and any cluster it mixes.
        take = converged
        # in place where the argument is a temporary (the solve's, the triangular solve's), so
        # that the extraction holds at most two (n, ~count) blocks beside the basis: at 655k
        # vertices, k = 50, the peak of a spectrum 4.13 → 3.47 GB with the shared row indices
        # of spectral._ldl (session 12)
        ritz = factors[0].solve(self.apply_mass(basis @ s[:, take]), overwrite=True)
        if len(factors) == 2 and factors[1] is not factors[0]:
            # the whole product T₁T₂, not T₁ alone: T₁ would amplify what is left along the
            # eigenvectors just below the slice (nearer σ₁) in the pairs of its upper part; FAUST
            # poses 0, 1, 25, 50, 77: ‖ΦᵀMΦ − I‖ 3.0, 1.4, 1.7, 4.0, 1.8e-10 → 0.49, 0.22,
            # 0.47, 1.1, 4.5e-10, and pose 77 refines 24 pairs instead of splitting a slice
            ritz = factors[1].solve(self.apply_mass(ritz), overwrite=True)
        gram = ritz.T @ self.apply_mass(ritz)
        chol = np.linalg.cholesky(0.5 * (gram + gram.T))
        ritz = sl.solve_triangular(chol, ritz.T, lower=True, overwrite_b=True).T
        projected = ritz.T @ (self.work_stiffness @ ritz)
        lam, z = np.linalg.eigh(0.5 * (projected + projected.T))
        inside = (lam >= lower) & (lam < upper)
        if inside.sum() != count:
            return 1
        vecs = ritz @ z[:, inside]
        vals = lam[inside]
        good = self.accepted(vals, vecs)
        if not good.all():
            if refinements[0] <= 0:
                return 1
            refinements[0] -= 1
            refined = self._refine(vals, vecs, good, lower, upper, count, budget)
            if refined is None:
                return 1
            vals, vecs = refined
        return vals, vecs

    def _refine(self, vals, vecs, good, lower, upper, count, budget=None):
        """A slice whose Ritz values all converged and whose count is right, but with a few pairs
        just above the residual bound: one inverse-iteration step for each of them, then a
        Rayleigh–Ritz with ``L`` of the slice's vectors; ``(vals, vecs)`` if every pair then
        passes, else None.

        The pairs of a slice edge sit at a rounding floor of about ``ε R / (relative gap)``
        (R the ratio of the largest ``|μ|`` to the edge's): with R near ``DYNAMIC_RANGE`` it can
        exceed tol, and more Lanczos steps do not help. A shift
        within ``1e-9 λ`` of the pair damps its error along every other eigenvector by ~1e-9.
        """
        bad = np.flatnonzero(~good)
        if len(bad) > REFINE_MAX_PAIRS:
            return None
        vecs = vecs.copy()
        # pairs closer than REFINE_GROUP of the width share a shift (at the first of them) and
        # one solve of their block; vals are ascending
        width = upper - lower
        cuts = np.flatnonzero(np.diff(vals[bad]) > REFINE_GROUP * width) + 1
        for group in np.split(bad, cuts):
            lam = vals[group[0]]
            factor = _CheckedFactor(self, self.factor(lam + 1e-9 * max(abs(lam), width), budget),
                                    lower)
            if len(group) == 1:
                vecs[:, group[0]] = factor.solve(self.apply_mass(vecs[:, group[0]]))
            else:
                vecs[:, group] = factor.solve(self.apply_mass(vecs[:, group]))
        for _ in range(2):  # Cholesky QR twice: the refined columns are far from unit length
            gram = vecs.T @ self.apply_mass(vecs)
            try:
                chol = np.linalg.cholesky(0.5 * (gram + gram.T))
            except np.linalg.LinAlgError:  # two refined vectors found the same eigenvector
                return None
            vecs = sl.solve_triangular(chol, vecs.T, lower=True).T
        projected = vecs.T @ (self.work_stiffness @ vecs)
        lam, z = np.linalg.eigh(0.5 * (projected + projected.T))
        if ((lam >= lower) & (lam < upper)).sum() != count:
            return None
        vecs = vecs @ z
        if not self.accepted(lam, vecs).all():
            return None
        self.refined += len(bad)
        return lam, vecs


def _plan(problem, k, estimate, n_slices, pipelined=False, submit=None):
    """Boundaries ``b_0 < … < b_S`` and counts ``ν(b_j)``: ``ν(b_0) = 0``, ``ν(b_S) ≥ k``.

    The independent inertia counts at the inner boundaries go through ``problem.map`` (a thread
    pool's map factors them in parallel). ``pipelined``: the inner boundaries are left to the
    caller, and ``((b_0, b_S, ν(b_S)), place, S − 1)`` returned, ``place(j)`` giving
    ``(b_{j+1}, ν(b_{j+1}))``. ``submit`` (a pool's): the lower bound's count is made
    speculatively beside each count of the bracket (:func:`_speculate`).
    """
    speculative = {}
    # bracket λ_k: ν(low) < k ≤ ν(upper), then aim ν(upper) at ~1.5% above k by interpolation
    low, low_count = 0.0, 0
    upper = estimate
    for _ in range(60):
        _speculate(problem, submit, speculative, upper)
        upper, count = problem.count_below(upper)
        if count >= k:
            break
        low, low_count = upper, count
        upper = upper * (max(1.2, 1.2 * k / count) if count > 0 else 4.0)
    else:
        raise NotConvergedError(f"could not bracket the first {k} eigenvalues")
    target = 1.015 * k + 4
    # a big pencil keeps a count up to ~15 % above k rather than pay another factorization (its
    # extra pairs cost a few Krylov vectors each; a sphere's clusters of 2l + 1 made k = 200 take
    # six more counts that could not get closer)
    slack = 0.15 * k + 30 if problem.pencil.structure.supernodal else 0.04 * k + 8
    for _ in range(6):
        if count <= k + slack:
            break
        trial = low + (upper - low) * (target - low_count) / (count - low_count)
        _speculate(problem, submit, speculative, trial)
        trial, trial_count = problem.count_below(trial)
        if trial_count >= k:
            upper, count = trial, trial_count
        else:
            low, low_count = trial, trial_count
    lower = -1e-4 * upper
    first = speculative.pop(upper, None)  # the count of exactly this lower bound, if made
    for future in speculative.values():  # the others' kept factors are released
        problem.kept.pop(future.result()[0], None)
    for attempt in range(10):
        if attempt == 0 and first is not None:
            lower, below = first.result()
        else:
            lower, below = problem.count_below(lower, keep=True)
        if below == 0:
            break
        problem.kept.clear()
        lower *= 10.0
    else:
        raise SlicingError("L − σM keeps negative eigenvalues below σ < 0: L is not semi-definite")
    bounds = [lower]
    counts = [0]
    # Weyl's law: counts grow about linearly in λ, so equal widths give equal slices; the bottom
    # slice (one-sided, slower to converge) gets half a width
    widths = np.r_[0.5, np.ones(n_slices - 1)] if n_slices > 1 else np.ones(1)
    edges = np.cumsum(widths) / widths.sum()
    inner = [lower + (upper - lower) * edges[j - 1] for j in range(1, n_slices)]
    if problem.pencil.structure.supernodal:
        # a big pencil places its inner boundaries in gaps of the spectrum (a probe of a few
        # solves on each count's factor; the factorizations dominate there); the small path
        # keeps its plans, so FAUST's spectra stay the same bits
        width = (upper - lower) / widths.sum()

        def place(j):
            return problem.place_boundary(inner[j], width, j)
    else:
        def place(j):
            return problem.count_below(inner[j])
    if not pipelined:
        for bound, nu in problem.map(place, range(len(inner))):
            bounds.append(bound)
            counts.append(nu)
        bounds.append(upper)
        counts.append(count)
        return bounds, counts
    return (lower, upper, count), place, len(inner)


def slice_spectrum(stiffness, mass, k, *, tol=1e-10, block=8, slices=None, n_jobs=None, seed=0,
                   progress=False, callback=None, workers=UNSET):
    """The ``k`` smallest eigenpairs of the pencil, certified by inertia counts.

    ``n_jobs`` threads (``None`` or ``-1``: every core) solve the slices, each with one BLAS
    thread; ``progress``/``callback`` count finished slices (:class:`meshgeo.Progress`);
    ``workers`` is the deprecated name of ``n_jobs``. Returns ``(evals (k,), evecs (n, k), info)``
    with ``info`` a dict of statistics.
    """
    n_jobs = resolve_jobs(n_jobs, workers)
    started = time.perf_counter()
    problem = _Problem(stiffness, mass, tol=tol, block=block, seed=seed)
    # Weyl's law on a closed surface, N(λ) ≈ area λ / 4π: λ_k ≈ 4π k / area; a big pencil, whose
    # factorizations cost most, aims the first count at the plan's target count instead, so
    # that it usually brackets λ_k at once (k = 10 on a sphere: 2 factorizations instead of 3)
    aim = 1.015 * k + 4 if problem.pencil.structure.supernodal else k
    estimate = 4.0 * np.pi * aim / float(problem.mass.sum())
    if slices is None:
        # ~60 pairs a slice, an even number of slices (whole rounds of two threads); from
        # k = 600, ~80 (a two-shift slice costs ~150 Krylov vectors plus ~1.7 a pair: FAUST
        # k = 1000 in 12 slices builds 2848, in 16 3192); the plan does not depend on n_jobs, so
        # neither do the results (to the last bit)
        slices = max(1, int(round(k / 60)))
        if slices > 1:
            slices = max(2, 2 * int(round(k / (160 if k >= 600 else 120))))
    evecs = np.empty((problem.n, k))  # each slice writes its columns as it finishes
    parallel = n_jobs > 1 and slices > 1
    # thin (n, b) products are memory bound: one BLAS thread per worker is fastest
    with threadpool_limits(limits=1), ThreadPoolExecutor(n_jobs if parallel else 1) as pool:
        if parallel:
            problem.map = pool.map
        try:
            bounds, counts, results = _solve_all(problem, pool, parallel, evecs, k, estimate,
                                                 slices, progress, callback)
        except BaseException:  # an interrupt (Ctrl-C), a failed slice or a callback's exception
            problem.stop.set()  # the slices still running stop at their next step
            raise
    tasks = range(len(bounds) - 1)
    evals = np.concatenate([results[j][0] for j in range(len(tasks))])
    if len(evals) != counts[-1]:
        raise NotConvergedError(
            f"found {len(evals)} eigenvalues below {bounds[-1]:g}, expected {counts[-1]}"
        )
    # slices are disjoint consecutive intervals, each sorted: the concatenation is ascending
    info = {
        "slices": len(tasks),
        "bounds": bounds,
        "counts": counts,
        "krylov": int(sum(r[2]["krylov"] for r in results.values())),
        "reorthogonalization_skipped": int(sum(r[2].get("reorthogonalization_skipped", 0)
                                               for r in results.values())),
        "factorizations": problem.factorizations,
        "splits": problem.splits,
        "refined": problem.refined,
        "refined_factors": problem.refined_factors,
        "ordering": problem.pencil.structure.ordering,
        "factor_nnz": problem.pencil.factor_nnz,
        "factor_nnz_exact": problem.pencil.structure.exact_nnz,
        "analysis_seconds": problem.pencil.structure.seconds,
        "factorization_seconds": problem.pencil.factor_seconds,
        "seconds": time.perf_counter() - started,
    }
    return evals[:k], evecs, info


def _speculate(problem, submit, speculative, guess):
    """While the calling thread counts ``guess`` (a bracket's upper end), count the lower
    bound ``−1e-4 guess`` that the plan takes if ``guess`` ends the bracket, on the pool (a big
    pencil only: a core idles through the plan's serial counts, 1.3–2.1 s at 164k vertices).
    The same factorization the plan would make after the bracket, so the same bits; one
    wasted on the idle core for each guess that does not end it."""
    if submit is not None and guess not in speculative:
        speculative[guess] = submit(problem.count_below, -1e-4 * guess, keep=True)


def _solve_all(problem, pool, parallel, evecs, k, estimate, slices, progress, callback):
    """The plan and every slice (into ``evecs``): ``(bounds, counts, results)``."""
    if parallel and PIPELINE:
        return _solve_pipelined(problem, pool, evecs, k, estimate, slices, progress, callback)
    bounds, counts = _plan(problem, k, estimate, slices)
    results = {}
    tasks = [
        (bounds[j], bounds[j + 1], counts[j + 1] - counts[j], j, counts[j])
        for j in range(len(bounds) - 1)
    ]
    with Progress(len(tasks), progress=progress, callback=callback,
                  desc="spectrum slices") as bar:
        if not parallel:
            for task in tasks:
                results[task[3]] = _solve_into(problem, evecs, *task)
                bar.advance()
        else:
            # the largest slices first (the bottom one, one-sided, converges slower), so
            # that the last to finish are small ones and no thread idles long at the end
            ordered = sorted(tasks, key=lambda t: -t[2] * (1.5 if t[0] < 0 else 1.0))
            futures = {pool.submit(_solve_into, problem, evecs, *task): task[3]
                       for task in ordered}
            try:
                for future in as_completed(futures):
                    results[futures[future]] = future.result()
                    bar.advance()  # here, in the calling thread: callbacks need no lock
            except BaseException:  # a failed slice, an interrupt or a callback's exception
                for future in futures:
                    future.cancel()
                raise
    return bounds, counts, results


def _solve_pipelined(problem, pool, evecs, k, estimate, slices, progress, callback):
    """:func:`_solve_all` on a pool, each slice started as soon as its two boundaries are
    placed (no thread waits for the last boundary while slices could run): among the slices
    ready, the largest first (the bottom one, one-sided, weighs 1.5×). The same plan and the
    same slices as :func:`_solve_all`, so the same results to the bit."""
    big = problem.pencil.structure.supernodal
    (lower, upper, count), place, n_inner = _plan(problem, k, estimate, slices, pipelined=True,
                                                  submit=pool.submit if big else None)
    placed = [pool.submit(place, j) for j in range(n_inner)]
    ready = threading.Condition()
    for future in placed:
        future.add_done_callback(lambda _: _notify(ready))
    pending = list(range(n_inner + 1))

    def boundary(j):  # (b_j, ν(b_j)), j = 0 … S
        if j == 0:
            return lower, 0
        if j == n_inner + 1:
            return upper, count
        return placed[j - 1].result()

    def available(j):
        return all(j == 0 or j == n_inner + 1 or placed[j - 1].done() for j in (j, j + 1))

    def run():
        with ready:
            while True:
                if problem.stop.is_set():
                    raise _Stopped
                choice = [j for j in pending if available(j)]
                if choice:
                    def weight(j):
                        (a, na), (_, nb) = boundary(j), boundary(j + 1)
                        return (nb - na) * (1.5 if a < 0 else 1.0)
                    j = max(choice, key=weight)
                    pending.remove(j)
                    break
                ready.wait(0.05)
        (a, na), (b, nb) = boundary(j), boundary(j + 1)
        return j, a, b, na, _solve_into(problem, evecs, a, b, nb - na, j, na)

    results = {}
    bounds = [lower] + [None] * n_inner + [upper]
    counts = [0] + [None] * n_inner + [count]
    with Progress(n_inner + 1, progress=progress, callback=callback,
                  desc="spectrum slices") as bar:
        futures = [pool.submit(run) for _ in range(n_inner + 1)]
        try:
            for future in as_completed(futures):
                j, a, b, na, result = future.result()
                results[j] = result
                bounds[j], counts[j] = a, na
                bar.advance()  # here, in the calling thread: callbacks need no lock
        except BaseException:
            for future in futures + placed:
                future.cancel()
            raise
    for j in range(1, n_inner + 1):
        bounds[j], counts[j] = placed[j - 1].result()
    return bounds, counts, results


def _notify(condition):
    with condition:
        condition.notify_all()


def _solve_into(problem, out, lower, upper, count, index, start):
    """Solve a slice (:func:`_solve_recursive`) and write its eigenvectors, as eigenvectors of the
    original pencil, to columns ``start …`` of ``out`` (those below ``out``'s width); returns
    ``(evals, None, stats)``."""
    evals, vecs, stats = _solve_recursive(problem, lower, upper, count, index, 0, start)
    take = min(vecs.shape[1], out.shape[1] - start)
    if len(evals) == count and take > 0:  # a wrong count fails the check of slice_spectrum
        if problem.unscale is None:
            out[:, start : start + take] = vecs[:, :take]
        else:
            np.multiply(vecs[:, :take], problem.unscale[:, None], out=out[:, start : start + take])
    return evals, None, stats


def _solve_recursive(problem, lower, upper, count, index, depth=0, base=0):
    """Solve a slice (``base`` eigenvalues below ``lower``, ``count`` in it); when it cannot be
    certified, split it at a counted middle and solve both halves."""
    out = problem.solve_slice(lower, upper, count, index)
    if out is not None:
        return out
    if depth >= 5:
        raise NotConvergedError(
            f"slice [{lower:g}, {upper:g}) with {count} eigenvalues did not converge"
        )
    problem.splits += 1
    if depth >= 1:
        # a half that failed again recounts its ends: a wrong count (the tests tamper with one)
        # is caught there; the first split trusts the plan's counts (1 factorization, not 3)
        _, base = problem.count_below(lower)
        _, top = problem.count_below(upper)
        count = top - base
    middle, nu_mid = problem.count_below(0.5 * (lower + upper))
    below = nu_mid - base
    left = _solve_recursive(problem, lower, middle, below, 2 * index + 1000, depth + 1, base)
    right = _solve_recursive(problem, middle, upper, count - below, 2 * index + 1001, depth + 1,
                             nu_mid)
    stats = {"krylov": left[2]["krylov"] + right[2]["krylov"]}
    return (np.concatenate([left[0], right[0]]), np.concatenate([left[1], right[1]], axis=1), stats)


# extra pairs the shift-invert fallback computes, to find a gap above the k-th eigenvalue
FALLBACK_EXTRA = 8


def shift_invert_spectrum(stiffness, mass, k, *, tol=1e-10, seed=0):
    """The ``k`` smallest eigenpairs by ARPACK shift-invert (``eigsh``), certified as slicing is.

    The fallback for pencils the slicing solver cannot certify. ``eigsh`` at σ below 0 computes
    ``k + 8`` pairs; every pair must pass :meth:`_Problem.accepted`, and the inertia of ``L − βM``,
    β in the first gap above the k-th eigenvalue (and at σ), must count exactly the pairs found
    below β (and none below σ): then no eigenvalue was missed. Returns ``(evals, evecs, info)``.

    Raises
    ------
    NotConvergedError
        When the pairs or the counts cannot be certified.
    """
    started = time.perf_counter()
    problem = _Problem(stiffness, mass, tol=tol, block=1, seed=seed)
    wanted = min(k + FALLBACK_EXTRA, problem.n - 1)
    estimate = 4.0 * np.pi * k / float(problem.mass.sum())  # Weyl's law
    sigma, below = problem.count_below(-1e-3 * estimate)
    if below:
        raise SlicingError("L − σM has negative eigenvalues below σ < 0: L is not semi-definite")
    start = np.random.default_rng(seed).standard_normal(problem.n)
    if problem.identity_mass:
        evals, evecs = sla.eigsh(problem.work_stiffness.tocsc(), wanted, sigma=sigma, v0=start)
    else:
        evals, evecs = sla.eigsh(problem.work_stiffness.tocsc(), wanted, problem.mass.tocsc(),
                                 sigma=sigma, v0=start)
    order = np.argsort(evals)
    evals, evecs = evals[order], evecs[:, order]
    if not problem.accepted(evals, evecs).all():
        raise NotConvergedError("shift-invert eigsh: some pairs fail the residual test")
    gram = evecs.T @ problem.apply_mass(evecs)
    if np.abs(gram - np.eye(wanted)).max() > ORTHONORMALITY_ATOL:
        raise NotConvergedError("shift-invert eigsh: the eigenvectors are not M-orthonormal")
    # the first gap at or above the k-th eigenvalue: β between two clusters
    gaps = np.flatnonzero(np.diff(evals) > EIGENVALUE_CLUSTER_RTOL * np.abs(evals[1:]))
    gaps = gaps[gaps >= k - 1]
    if len(gaps) == 0:
        raise NotConvergedError(f"no gap among the {wanted} computed eigenvalues above the k-th")
    j = int(gaps[0]) + 1  # pairs below β
    bound, count = problem.count_below(0.5 * (evals[j - 1] + evals[j]))
    if count != j or not evals[j - 1] < bound < evals[j]:
        raise NotConvergedError(
            f"shift-invert eigsh found {j} eigenvalues below {bound:g}; the inertia counts {count}"
        )
    info = {"bounds": [sigma, bound], "counts": [0, count], "factorizations":
            problem.factorizations, "seconds": time.perf_counter() - started}
    return evals[:k], problem.to_original(evecs[:, :k]), info
