"""Private numba kernels: sparse LDLᵀ without pivoting (up-looking, after T. Davis's LDL), solves.

The matrix is given by its upper triangle in CSC form (``col_ptr``, ``row_idx``, ``values``; row
indices ``<= column``), already symmetrically permuted. The symbolic phase (elimination tree and
column counts) depends on the pattern only and is reused for every shift.
"""

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


@njit(cache=True, nogil=True)
def ldl_symbolic(n, col_ptr, row_idx):
    """Elimination tree ``parent`` (n,) and column pointers ``l_ptr`` (n + 1,) of the factor L."""
    parent = np.full(n, -1, dtype=np.int64)
    flag = np.empty(n, dtype=np.int64)
    counts = np.zeros(n, dtype=np.int64)
    for k in range(n):
        flag[k] = k
        for p in range(col_ptr[k], col_ptr[k + 1]):
            i = row_idx[p]
            while i < k and flag[i] != k:
                if parent[i] == -1:
                    parent[i] = k
                counts[i] += 1
                flag[i] = k
                i = parent[i]
    l_ptr = np.zeros(n + 1, dtype=np.int64)
    for k in range(n):
        l_ptr[k + 1] = l_ptr[k] + counts[k]
    return parent, l_ptr


@njit(cache=True, nogil=True)
def ldl_numeric(n, col_ptr, row_idx, values, parent, l_ptr, l_idx, l_val, d):
    """Fill ``l_idx``, ``l_val`` (strictly lower L, CSC) and ``d`` in place; return the inertia.

    Returns ``(negative, zero)``: how many pivots ``d`` are < 0 and == 0. A zero pivot stops the
    factorization (the remaining entries are then meaningless).
    """
    y = np.zeros(n)
    pattern = np.empty(n, dtype=np.int64)
    flag = np.empty(n, dtype=np.int64)
    fill = np.zeros(n, dtype=np.int64)
    negative = 0
    for k in range(n):
        top = n
        flag[k] = k
        for p in range(col_ptr[k], col_ptr[k + 1]):
            i = row_idx[p]
            y[i] += values[p]
            length = 0
            while i < k and flag[i] != k:
                pattern[length] = i
                length += 1
                flag[i] = k
                i = parent[i]
            while length > 0:
                top -= 1
                length -= 1
                pattern[top] = pattern[length]
        dk = y[k]
        y[k] = 0.0
        for t in range(top, n):
            i = pattern[t]
            yi = y[i]
            y[i] = 0.0
            end = l_ptr[i] + fill[i]
            for p in range(l_ptr[i], end):
                y[l_idx[p]] -= l_val[p] * yi
            lki = yi / d[i]
            dk -= lki * yi
            l_idx[end] = k
            l_val[end] = lki
            fill[i] += 1
        d[k] = dk
        if dk < 0.0:
            negative += 1
        elif dk == 0.0:
            return negative, 1
    return negative, 0


#: Right-hand sides are solved in groups of this many columns (padded to a multiple of it).
LANES = 8
#: Wider groups where the block allows: each entry of the factor is then loaded once per 16
#: columns (measured 0.047 -> 0.039 ms per column on FAUST's factor).
WIDE_LANES = 16

_I32 = ir.IntType(32)


def _splat(builder, value, vector):
    """``value`` broadcast to every lane of an LLVM ``vector`` type."""
    one = builder.insert_element(ir.Constant(vector, ir.Undefined), value, ir.Constant(_I32, 0))
    mask = ir.Constant(ir.VectorType(_I32, vector.count), [0] * vector.count)
    return builder.shuffle_vector(one, ir.Constant(vector, ir.Undefined), mask)


def _row_pointer(builder, data, row, vector):
    """Pointer to row ``row`` of a flat float64 buffer of rows of ``vector.count``, as a vector."""
    offset = builder.mul(row, ir.Constant(row.type, vector.count))
    return builder.bitcast(builder.gep(data, [offset]), vector.as_pointer())


def _load_index(builder, array, p):
    value = builder.load(builder.gep(array.data, [p]))
    return builder.sext(value, ir.IntType(64)) if value.type.width < 64 else value


def _row_kernels(lanes):
    """The two inner loops of the triangular solves on rows of ``lanes`` float64 values, as numba
    intrinsics written in LLVM vector IR.

    Numba leaves LLVM's SLP vectorizer off, so the unrolled scalar form of these loops ran one
    lane at a time; as vectors (no fast-math flags: a multiply and a subtraction or addition per
    lane, never fused) every lane gets exactly the operations, in the same order, of the scalar
    loop, so the results are the same bits, 2.2-2.4x faster.
    """
    vector = ir.VectorType(ir.DoubleType(), lanes)

    @intrinsic
    def scatter_rows(typingctx, x, l_idx, l_val, start, stop, j):
        """``x[l_idx[p]] -= l_val[p] * x[j]`` for ``p`` in ``[start, stop)`` (rows of ``x``,
        a flat buffer; every ``l_idx[p] != j``)."""
        sig = types.void(x, l_idx, l_val, types.int64, types.int64, types.int64)

        def codegen(context, builder, signature, args):
            x_arg, idx_arg, val_arg, start, stop, j = args
            xs = context.make_array(signature.args[0])(context, builder, x_arg)
            idx = context.make_array(signature.args[1])(context, builder, idx_arg)
            val = context.make_array(signature.args[2])(context, builder, val_arg)
            source = builder.load(_row_pointer(builder, xs.data, j, vector), align=8)
            with cgutils.for_range(builder, stop, start=start) as loop:
                p = loop.index
                target = _row_pointer(builder, xs.data, _load_index(builder, idx, p), vector)
                lv = _splat(builder, builder.load(builder.gep(val.data, [p])), vector)
                update = builder.fsub(builder.load(target, align=8), builder.fmul(lv, source))
                builder.store(update, target, align=8)
            return context.get_dummy_value()

        return sig, codegen

    @intrinsic
    def gather_rows(typingctx, x, l_idx, l_val, start, stop, j, inv):
        """``x[j] = x[j] * inv − Σ_p l_val[p] * x[l_idx[p]]``, the sum taken from 0 in the
        order of ``p``."""
        sig = types.void(x, l_idx, l_val, types.int64, types.int64, types.int64, types.float64)

        def codegen(context, builder, signature, args):
            x_arg, idx_arg, val_arg, start, stop, j, inv = args
            xs = context.make_array(signature.args[0])(context, builder, x_arg)
            idx = context.make_array(signature.args[1])(context, builder, idx_arg)
            val = context.make_array(signature.args[2])(context, builder, val_arg)
            acc = cgutils.alloca_once_value(builder, ir.Constant(vector, [0.0] * lanes))
            with cgutils.for_range(builder, stop, start=start) as loop:
                p = loop.index
                row = builder.load(
                    _row_pointer(builder, xs.data, _load_index(builder, idx, p), vector), align=8)
                lv = _splat(builder, builder.load(builder.gep(val.data, [p])), vector)
                builder.store(builder.fadd(builder.load(acc), builder.fmul(lv, row)), acc)
            target = _row_pointer(builder, xs.data, j, vector)
            scaled = builder.fmul(builder.load(target, align=8), _splat(builder, inv, vector))
            builder.store(builder.fsub(scaled, builder.load(acc)), target, align=8)
            return context.get_dummy_value()

        return sig, codegen

    return scatter_rows, gather_rows


_scatter8, _gather8 = _row_kernels(LANES)
_scatter16, _gather16 = _row_kernels(WIDE_LANES)


@njit(cache=True, nogil=True)
def _sweeps8(n, l_ptr, l_idx, l_val, d, x):
    """``x ← D⁻¹ L⁻¹ x`` then ``x ← L⁻ᵀ x`` on a flat buffer of n rows of 8."""
    for j in range(n):  # L y = x: row j scattered below
        _scatter8(x, l_idx, l_val, l_ptr[j], l_ptr[j + 1], j)
    for j in range(n - 1, -1, -1):  # Lᵀ z = D⁻¹ y: rows below gathered into row j
        _gather8(x, l_idx, l_val, l_ptr[j], l_ptr[j + 1], j, 1.0 / d[j])


@njit(cache=True, nogil=True)
def _sweeps16(n, l_ptr, l_idx, l_val, d, x):
    """:func:`_sweeps8` on rows of 16."""
    for j in range(n):
        _scatter16(x, l_idx, l_val, l_ptr[j], l_ptr[j + 1], j)
    for j in range(n - 1, -1, -1):
        _gather16(x, l_idx, l_val, l_ptr[j], l_ptr[j + 1], j, 1.0 / d[j])


@njit(cache=True, nogil=True)
def ldl_solve(n, perm, l_ptr, l_idx, l_val, d, rhs, out):
    """``out = A⁻¹ rhs`` for (n, b) C-contiguous blocks (any ``b``),
    ``A[perm][:, perm] = L D Lᵀ``.

    Sixteen columns at a time (then eight), each entry of L loaded once per group and applied to
    a whole row of the group as one vector operation: the forward sweep scatters row j, the
    backward one gathers into row j (``(x_j / d_j) − Σ l_ij x_i``, the sum in the order of the
    factor's entries). Every column gets the same operations in the same order whatever the
    group width, so its solution does not depend on ``b`` or on its place in the block. The
    groups are those of ``b`` rounded up to a multiple of eight; the lanes of a last, partial
    group start at zero and are not stored (no padded copy of ``rhs`` or ``out``: at 655k
    vertices a Ritz block of 70 columns is 0.37 GB). ``out`` may be ``rhs`` (a group's columns
    are all read before any is written).
    """
    b = rhs.shape[1]
    padded = (b + LANES - 1) // LANES * LANES
    x16 = np.empty(n * WIDE_LANES if padded >= WIDE_LANES else 0)
    x8 = np.empty(n * LANES if padded % WIDE_LANES else 0)  # for a last group of eight
    g = 0
    while g < b:
        lanes = WIDE_LANES if padded - g >= WIDE_LANES else LANES
        live = min(lanes, b - g)
        x = x16 if lanes == WIDE_LANES else x8
        if live == lanes:
            for i in range(n):
                src = perm[i]
                for c in range(lanes):
                    x[lanes * i + c] = rhs[src, g + c]
        else:
            for i in range(n):
                src = perm[i]
                for c in range(live):
                    x[lanes * i + c] = rhs[src, g + c]
                for c in range(live, lanes):
                    x[lanes * i + c] = 0.0
        if lanes == WIDE_LANES:
            _sweeps16(n, l_ptr, l_idx, l_val, d, x)
        else:
            _sweeps8(n, l_ptr, l_idx, l_val, d, x)
        for i in range(n):
            dst = perm[i]
            for c in range(live):
                out[dst, g + c] = x[lanes * i + c]
        g += lanes


@njit(cache=True, nogil=True)
def pair_residuals(indptr, indices, data, scale, mass, y, evals):
    """Squared norms ``(‖Lφ − λMφ‖², ‖Lφ‖², ‖φ‖²)`` (each (k,)) of the pairs ``(λ_c, φ_c)``,
    ``φ = scale ⊙ y`` (``y`` (n, k) C-contiguous), ``L`` in CSR form (``indptr``, ``indices``,
    ``data``) and ``M = diag(mass)``: one pass over the rows, ``Lφ`` never stored.
    """
    n, k = y.shape
    acc = np.empty(k)
    res = np.zeros(k)
    stiff = np.zeros(k)
    norm = np.zeros(k)
    for i in range(n):
        acc[:] = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            a = data[p] * scale[j]
            for c in range(k):
                acc[c] += a * y[j, c]
        si = scale[i]
        mi = mass[i] * si
        for c in range(k):
            yc = y[i, c]
            r = acc[c] - evals[c] * (mi * yc)
            res[c] += r * r
            stiff[c] += acc[c] * acc[c]
            phi = si * yc
            norm[c] += phi * phi
    return res, stiff, norm


# ---------------------------------------------------------------- supernodal (multifrontal) LDLᵀ


@njit(cache=True, nogil=True)
def etree_postorder(n, parent):
    """A postorder ``post`` (n,) of the forest ``parent`` (children in increasing order)."""
    head = np.full(n, -1, dtype=np.int64)
    nxt = np.full(n, -1, dtype=np.int64)
    for j in range(n - 1, -1, -1):  # children lists, each in increasing order
        p = parent[j]
        if p >= 0:
            nxt[j] = head[p]
            head[p] = j
    post = np.empty(n, dtype=np.int64)
    stack = np.empty(n, dtype=np.int64)
    k = 0
    for root in range(n):
        if parent[root] != -1:
            continue
        top = 0
        stack[0] = root
        while top >= 0:
            j = stack[top]
            child = head[j]
            if child == -1:
                top -= 1
                post[k] = j
                k += 1
            else:
                head[j] = nxt[child]
                top += 1
                stack[top] = child
    return post


@njit(cache=True, nogil=True)
def supernodal_symbolic(n, parent, l_ptr, lower_ptr, lower_idx, relax):
    """Supernodes of a postordered factor: ``(sup_ptr, below_ptr, below, children, l_ptr,
    stack_size, front_size)``.

    Fundamental supernodes (column j + 1 joins j when j's parent is j + 1, j + 1 has no other
    child and their structures nest), relaxed by :func:`_relaxed` when ``relax`` is true.
    ``below`` lists, sorted, the rows of each supernode under its own columns; ``children``
    counts each supernode's children; ``l_ptr`` (n + 1,) are the column pointers of the factor
    they imply (explicit zeros included); ``stack_size`` is the peak length of the update-matrix
    stack and ``front_size`` the largest front, both in float64 entries.
    """
    counts = np.diff(l_ptr)
    n_children = np.zeros(n, dtype=np.int64)
    for j in range(n):
        if parent[j] >= 0:
            n_children[parent[j]] += 1
    starts = [0]
    for j in range(1, n):
        fundamental = (parent[j - 1] == j and counts[j - 1] == counts[j] + 1
                       and n_children[j] == 1)
        if not fundamental:
            starts.append(j)
    starts.append(n)
    if relax:
        starts = _relaxed(starts, parent, counts)
    n_super = len(starts) - 1
    sup_ptr = np.empty(n_super + 1, dtype=np.int64)
    for s in range(n_super + 1):
        sup_ptr[s] = starts[s]
    column_super = np.empty(n, dtype=np.int64)
    for s in range(n_super):
        for j in range(sup_ptr[s], sup_ptr[s + 1]):
            column_super[j] = s
    # rows below each supernode: its own entries below it and its children's rows below it
    below_ptr = np.zeros(n_super + 1, dtype=np.int64)
    for s in range(n_super):
        last = sup_ptr[s + 1] - 1
        below_ptr[s + 1] = below_ptr[s] + counts[last]
    below = np.empty(below_ptr[n_super], dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    children = np.zeros(n_super, dtype=np.int64)
    fill = np.zeros(n_super, dtype=np.int64)
    head = np.full(n_super, -1, dtype=np.int64)  # children lists of the supernodal tree
    nxt = np.full(n_super, -1, dtype=np.int64)
    for s in range(n_super):
        p_last = parent[sup_ptr[s + 1] - 1]
        if p_last >= 0:
            q = column_super[p_last]
            children[q] += 1
            nxt[s] = head[q]
            head[q] = s
    for s in range(n_super):  # a child precedes its parent: its rows are complete
        first = sup_ptr[s]
        last = sup_ptr[s + 1] - 1
        base = below_ptr[s]
        for j in range(first, last + 1):
            for p in range(lower_ptr[j], lower_ptr[j + 1]):
                i = lower_idx[p]
                if i > last and mark[i] != s:
                    mark[i] = s
                    below[base + fill[s]] = i
                    fill[s] += 1
        child = head[s]
        while child >= 0:
            for t in range(below_ptr[child], below_ptr[child] + fill[child]):
                i = below[t]
                if i > last and mark[i] != s:
                    mark[i] = s
                    below[base + fill[s]] = i
                    fill[s] += 1
            child = nxt[child]
    for s in range(n_super):
        segment = below[below_ptr[s] : below_ptr[s] + fill[s]]
        segment.sort()
    new_l_ptr = np.zeros(n + 1, dtype=np.int64)
    front_size = 0
    for s in range(n_super):
        nc = sup_ptr[s + 1] - sup_ptr[s]
        nb = fill[s]
        m = nc + nb
        front_size = max(front_size, m * m)
        for c in range(nc):
            j = sup_ptr[s] + c
            new_l_ptr[j + 1] = m - c - 1
    for j in range(n):
        new_l_ptr[j + 1] += new_l_ptr[j]
    # the update stack in postorder: each supernode pops its children and pushes its own
    used = 0
    depth = 0
    sizes = np.empty(n_super, dtype=np.int64)
    stack_size = 0
    for s in range(n_super):
        for _ in range(children[s]):
            depth -= 1
            used -= sizes[depth]
        nb = fill[s]
        sizes[depth] = nb * nb
        depth += 1
        used += nb * nb
        stack_size = max(stack_size, used)
    return sup_ptr, below_ptr, below, children, new_l_ptr, stack_size, front_size


#: Relaxed supernodes (CHOLMOD's defaults): a child is merged into its parent when the merged
#: supernode has at most ``RELAX_COLUMNS[i]`` columns and explicit zeros at most
#: ``RELAX_ZEROS[i]`` of its entries, for some i (always at most 4 columns).
RELAX_COLUMNS = (4, 16, 48)
RELAX_ZEROS = (1.0, 0.8, 0.1, 0.05)


@njit(cache=True, nogil=True)
def _relaxed(starts, parent, counts):
    """Merge fundamental supernodes (first columns ``starts``, then n) into relaxed ones: each
    supernode absorbs the one just before it while that is its child and the rule of
    :data:`RELAX_COLUMNS` allows; returns the new first columns, then n."""
    k = len(starts) - 1
    first = [starts[0]]
    nb = [0]
    zeros = [0.0]
    stored = [0.0]
    first.clear()
    nb.clear()
    zeros.clear()
    stored.clear()
    for s in range(k):
        f = starts[s]
        last = starts[s + 1] - 1
        nc = last - f + 1
        below = counts[last]
        z = 0.0
        total = nc * (nc + 1) / 2 + nc * below
        while len(first) > 0:
            t = len(first) - 1
            t_last = f - 1
            if parent[t_last] < f or parent[t_last] > last:
                break
            t_nc = f - first[t]
            t_m = t_nc + nb[t]
            m_new = t_nc + nc + below
            cols = t_nc + nc
            new_zeros = zeros[t] + z + t_nc * (m_new - t_m)
            new_total = cols * (cols + 1) / 2 + cols * below
            ratio = new_zeros / new_total
            ok = cols <= RELAX_COLUMNS[0]
            for i in range(3):
                if cols <= RELAX_COLUMNS[i] and ratio <= RELAX_ZEROS[i]:
                    ok = True
            if ratio <= RELAX_ZEROS[3]:
                ok = True
            if not ok:
                break
            f = first.pop()
            nb.pop()
            zeros.pop()
            stored.pop()
            nc = cols
            z = new_zeros
            total = new_total
        first.append(f)
        nb.append(below)
        zeros.append(z)
        stored.append(total)
    first.append(starts[k])
    return first


#: Columns of a front factored together before one trailing update by a matrix product.
PANEL = 32
#: Columns of the trailing matrix updated by one product.
STRIP = 256


@njit(cache=True, nogil=True)
def multifrontal_ldl(n, sup_ptr, below_ptr, below, children, lower_ptr, lower_idx, values,
                     l_ptr, l_val, d, stack_size, front_size):
    """Numeric LDLᵀ (no pivoting) by the multifrontal method; fills ``l_val`` (strict lower L,
    CSC by ``l_ptr``, its row indices those of :func:`supernodal_row_indices`) and ``d`` in
    place; returns ``(negative, zero)`` as :func:`ldl_numeric`. The matrix is its lower
    triangle in CSC (``lower_ptr``, ``lower_idx``, ``values``); fronts are column-major, updated
    by panels of :data:`PANEL` columns, the trailing part by matrix products (BLAS) strip by
    strip."""
    n_super = len(sup_ptr) - 1
    relpos = np.empty(n, dtype=np.int64)
    front = np.empty(front_size)
    stack = np.empty(stack_size)
    stack_id = np.empty(n_super, dtype=np.int64)
    stack_at = np.empty(n_super, dtype=np.int64)
    depth = 0
    used = 0
    negative = 0
    for s in range(n_super):
        first = sup_ptr[s]
        nc = sup_ptr[s + 1] - first
        b0 = below_ptr[s]
        nb = below_ptr[s + 1] - b0
        m = nc + nb
        for j in range(m):
            for i in range(j, m):
                front[i + j * m] = 0.0
        for t in range(nc):
            relpos[first + t] = t
        for t in range(nb):
            relpos[below[b0 + t]] = nc + t
        for c in range(nc):
            j = first + c
            for p in range(lower_ptr[j], lower_ptr[j + 1]):
                front[relpos[lower_idx[p]] + c * m] += values[p]
        for _ in range(children[s]):
            depth -= 1
            child = stack_id[depth]
            at = stack_at[depth]
            cb0 = below_ptr[child]
            cnb = below_ptr[child + 1] - cb0
            for bb in range(cnb):
                col = relpos[below[cb0 + bb]] * m
                src = at + bb * cnb
                for a in range(bb, cnb):
                    front[relpos[below[cb0 + a]] + col] += stack[src + a]
            used = at
        # partial factorization of the first nc columns, panel by panel
        for c0 in range(0, nc, PANEL):
            c1 = min(c0 + PANEL, nc)
            for c in range(c0, c1):
                dc = front[c + c * m]
                if dc < 0.0:
                    negative += 1
                elif dc == 0.0:
                    return negative, 1
                inv = 1.0 / dc
                cm = c * m
                for j in range(c + 1, c1):
                    scale = front[j + cm] * inv
                    jm = j * m
                    for i in range(j, m):
                        front[i + jm] -= front[i + cm] * scale
            r = m - c1
            if r > 0 and c1 > c0:
                width = c1 - c0
                panel = np.empty((r, width))  # W = L D below the panel, row by row
                scaled = np.empty((r, width))  # L
                for c in range(c0, c1):
                    inv = 1.0 / front[c + c * m]
                    for i in range(r):
                        w = front[c1 + i + c * m]
                        panel[i, c - c0] = w
                        scaled[i, c - c0] = w * inv
                for j0 in range(0, r, STRIP):
                    j1 = min(j0 + STRIP, r)
                    # update[jj, i] = Σ_c L[j0 + jj, c] W[j0 + i, c]: columns j0..j1 of the
                    # trailing matrix from their diagonal down
                    update = np.dot(scaled[j0:j1], panel[j0:].T)
                    for jj in range(j1 - j0):
                        col = (c1 + j0 + jj) * m + c1 + j0
                        for i in range(jj, r - j0):
                            front[col + i] -= update[jj, i]
        # the factor's columns and pivots
        for c in range(nc):
            j = first + c
            dc = front[c + c * m]
            d[j] = dc
            inv = 1.0 / dc
            p = l_ptr[j]
            for i in range(c + 1, nc):
                l_val[p] = front[i + c * m] * inv
                p += 1
            for t in range(nb):
                l_val[p] = front[nc + t + c * m] * inv
                p += 1
        if nb > 0:  # push the update matrix (lower triangle, column-major)
            stack_id[depth] = s
            stack_at[depth] = used
            depth += 1
            for bb in range(nb):
                src = nc + bb + (nc + bb) * m
                dst = used + bb * nb
                for a in range(bb, nb):
                    stack[dst + a] = front[src + a - bb]
            used += nb * nb
    return negative, 0


@njit(cache=True, nogil=True)
def supernodal_row_indices(sup_ptr, below_ptr, below, l_ptr, l_idx):
    """Fill ``l_idx`` with the row indices of the supernodal factor (CSC by ``l_ptr``): column
    ``c`` of a supernode holds the supernode's rows after ``c``, then its rows ``below``, in
    the order :func:`multifrontal_ldl` stores their values. They depend on the structure only,
    so every factorization of a pattern shares them (186 MB at 655k vertices)."""
    for s in range(len(sup_ptr) - 1):
        first = sup_ptr[s]
        nc = sup_ptr[s + 1] - first
        b0 = below_ptr[s]
        nb = below_ptr[s + 1] - b0
        for c in range(nc):
            p = l_ptr[first + c]
            for i in range(c + 1, nc):
                l_idx[p] = first + i
                p += 1
            for t in range(nb):
                l_idx[p] = below[b0 + t]
                p += 1
