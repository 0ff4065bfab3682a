"""Point clouds sampled on meshes, seeded: the clouds of the point-cloud tests and benchmarks."""

import numpy as np
import numpy.typing as npt


def sample_surface(vertices: npt.ArrayLike, faces: npt.ArrayLike, n: int, *,
                   seed: int = 0) -> npt.NDArray[np.float64]:
    """``n`` points drawn uniformly (by area) on a triangle mesh.

    Faces are picked with probability proportional to their area, then a point uniformly in the
    face (``√r₁`` barycentric warp), all from ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    vertices : (nv, 3) array_like of float
    faces : (m, 3) array_like of int
        At least one face of positive area.
    n : int
        Number of points, at least 1.
    seed : int, optional
        Seed of the generator (the same seed gives the same points).

    Returns
    -------
    points : (n, 3) float64 array

    Raises
    ------
    ValueError
        If ``n < 1``, the shapes are wrong, or every face has zero area.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> p = sample_surface(v, np.array([[0, 1, 2]]), 100)
    >>> p.shape, bool((p[:, :2].sum(axis=1) <= 1 + 1e-12).all())
    ((100, 3), True)
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"`vertices` must have shape (nv, 3); got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"`faces` must have shape (m, 3); got {f.shape}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"`n` must be an integer >= 1; got {n!r}")
    rng = np.random.default_rng(seed)
    area = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    if not area.sum() > 0:
        raise ValueError("`faces`: every face has zero area; nothing to sample")
    pick = rng.choice(len(f), n, p=area / area.sum())
    r1, r2 = rng.random((2, n))
    s = np.sqrt(r1)
    return ((1 - s)[:, None] * v[f[pick, 0]] + (s * (1 - r2))[:, None] * v[f[pick, 1]]
            + (s * r2)[:, None] * v[f[pick, 2]])
