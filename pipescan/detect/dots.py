"""Dot candidates along each laser's search band, and the choice among them (used by ``ring``).

Physics behind the choice
-------------------------
* **Matched filter.** A laser dot of 1 mrad is ~0.07 mm on the wall at 70 mm range, far below a
  pixel here, so its image is the camera's PSF (``camera.psf_sigma_px``, 0.7 px by default, a
  Gaussian applied to the irradiance) convolved with the pixel's box (variance 1/12 px^2):
  sigma ~ sqrt(0.7^2 + 1/12) = 0.76 px. The pre-filter ``blur_sigma_px`` (0.8 px) is that kernel;
  for white noise, correlating with the spot's own shape maximises the dot's SNR.
* **Bayer mosaic.** On a colour sensor the red laser is measured almost only by the red sites (the
  IMX477 QE at 650 nm is R 0.5, G 0.1, B 0.05: inverse-variance weights ~ QE^2 give the G and B
  sites 4 % and 1 % of an R site's weight). A dot on a blue site puts its light on a site that
  barely sees it and spills ~18 % of its peak onto each of the four diagonal red sites. The
  demosaiced red channel then shows it at 30-50 % of a dot on a red site. The least-squares
  amplitude of a spot of known shape ``k`` at ``x`` from the red sites only,
  ``A(x) = sum_i k(i - x) r_i / sum_i k(i - x)^2``, does not depend on where the dot sits on the
  mosaic. With a Gaussian ``k`` of width sigma, ``sum k r = 2 pi sigma^2 blur_sigma(M r)`` and
  ``sum k^2 = pi sigma^2 blur_{sigma/sqrt 2}(M)`` (``M`` = red-site mask), so
  ``A(x) / 2 = blur_sigma(M r)(x) / blur_{sigma/sqrt 2}(M)(x)``: :func:`bayer_matched_filter`.
  For ``M = 1`` this is the mono pre-filter, so both paths share thresholds. The red sites of the
  demosaiced frame hold the raw values (OpenCV keeps the measured samples), so this works from
  the saved RGB image.
* **First hit and continuity.** A dot lies where its laser ray first meets the wall. Light that the
  (polished) wall reflects specularly lights other wall points farther on; their images, and the
  light tracer's speckle, fall anywhere on the band, and may be brighter than the dot. Along the
  band, image radius grows monotonically with range (``sign``): the first hit is the candidate of
  least range. Around the ring the wall is continuous, so a dot's band radius varies smoothly
  from emitter to emitter (a step only where the wall opens, at a branch or crack): a running
  median over neighbouring emitters (edge preserving), or where that misses every candidate a
  robust running line (it follows the slope an off-centre robot puts on the band radii), is the
  reference each dot is chosen against.

Algorithm (vectorized over emitters; the only loop is ``iterations`` passes of the median)
-----------------------------------------------------------------------------------------------
1. Profile: the maximum of the filtered band per emitter and 1-px radial bin (band pixels are
   sorted by emitter and radius: one gather of a padded (bins, pixels per bin) table and a max).
2. Candidates: local maxima of the profile above the detection threshold; the ``candidates``
   strongest per emitter, after suppressing maxima within ``peak_window_px`` of a stronger one.
3. Initial pick: the strong candidate (>= ``strong_rel`` x that emitter's strongest) of least range.
   On a head with several cone angles, first drop the candidates that are a neighbour's dot seen
   in this band (:func:`neighbour_tails`): the cones' dots lie on different image circles, and a
   neighbour of the other cone whose dot lies nearer along this ray would win the first hit. The
   neighbour's dot is its own first hit (found without tails first): no other candidate of its
   band masks, since where dots saturate a third dot's tail there is as bright as a dot.
4. Reference: circular running median of the picked radii over ``window`` emitters in angle order
   (on a multi-cone head over the emitters of the same cone: each cone's circle is smooth alone);
   where no candidate lies near it, the running repeated-median line (:func:`_circular_line_median`),
   which follows the slope of an off-centre robot's band radii past ghosts.
5. Final pick: the strongest candidate within ``continuity_px`` of the reference; where there is
   none (the wall steps: an opening), the initial pick stands.
"""

from __future__ import annotations

import functools
import warnings

import cv2
import numpy as np

BAYER_RED_OFFSET = {"RGGB": (0, 0), "BGGR": (1, 1), "GRBG": (1, 0), "GBRG": (0, 1)}  # (x, y) of the R site in the 2x2 tile


def red_site_mask(shape, pattern: str, x0: int = 0, y0: int = 0) -> np.ndarray:
    """(h, w) float32 mask, 1 on the red sites of a ``pattern`` mosaic, for a crop at (x0, y0)."""
    ox, oy = BAYER_RED_OFFSET[pattern]
    h, w = shape
    ys = (np.arange(h) + y0 - oy) % 2 == 0
    xs = (np.arange(w) + x0 - ox) % 2 == 0
    return (ys[:, None] & xs[None, :]).astype(np.float32)


def bayer_matched_filter(red: np.ndarray, mask: np.ndarray, sigma_px: float, den: np.ndarray | None = None) -> np.ndarray:
    """Half the least-squares amplitude of a Gaussian spot (sigma ``sigma_px``) at every pixel,
    from the red sites only: ``blur_sigma(M r) / blur_{sigma/sqrt 2}(M)`` (see the module doc).

    ``red``: the red channel minus its background (float32); ``den``: the precomputed denominator.
    """
    num = cv2.GaussianBlur(red * mask, (0, 0), sigma_px)
    if den is None:
        den = bayer_denominator(mask, sigma_px)
    return num / den


def bayer_denominator(mask: np.ndarray, sigma_px: float) -> np.ndarray:
    return np.maximum(cv2.GaussianBlur(mask, (0, 0), sigma_px / np.sqrt(2.0)), 1e-6).astype(np.float32)


def fit_spots_on_sites(img: np.ndarray, mask: np.ndarray, uv: np.ndarray, sigma_px: float, half: int = 3,
                       iterations: int = 4, saturation: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares fit of a Gaussian spot (background, amplitude, position) to the measured sites
    of a mosaic around each ``uv``: the sub-pixel position of a dot that the red sites undersample.

    The red sites of a Bayer mosaic lie 2 px apart; a dot's image (the lens PSF times the pixel box,
    sigma ~0.76 px) is narrower than that, so any weighted centroid of the red samples, or of an
    image interpolated from them, is pulled toward the nearest red site (0.2 px rms on rendered
    IMX477 frames). The spot's shape is known, so its position is a 4-parameter least-squares fit
    to the ``(2 half + 1)^2`` window's red samples (Gauss-Newton with a little Levenberg damping,
    vectorised over the dots). A dot with a site at or above ``saturation`` keeps its start: its
    clipped top says nothing of its shape, and fitting the tails alone (censored least squares) was
    measured worse than the centroid on rendered IMX477 dots at 1 mW, which clip at ~10x the
    full well (rms 0.52 against 0.23 px): their tails, 2-3 px out, are where the lens PSF is least
    known (the film's Gaussian is truncated at 4 sigma; a real lens's tails are not Gaussian).

    ``img``: (h, w) float, the raw values on the sites where ``mask`` is 1; ``uv``: (m, 2) start
    positions in the same pixel coordinates (array index = pixel centre). Returns the fitted (m, 2)
    positions and an (m,) mask of fits that converged: no clipped site, no other ``uv`` within
    ``2 half`` px, at least 6 sites, a positive amplitude, and within 1.5 px of the start
    (elsewhere the start is kept)."""
    uv = np.asarray(uv, float)
    m = len(uv)
    if m == 0:
        return uv.copy(), np.zeros(0, bool)
    h, w = img.shape
    s2 = float(sigma_px) ** 2
    c0 = np.rint(uv).astype(int)
    dy, dx = np.mgrid[-half:half + 1, -half:half + 1]
    X = c0[:, :1] + dx.ravel()[None]
    Y = c0[:, 1:] + dy.ravel()[None]
    inside = (X >= 0) & (X < w) & (Y >= 0) & (Y < h)
    Xc, Yc = np.clip(X, 0, w - 1), np.clip(Y, 0, h - 1)
    z = img[Yc, Xc].astype(float)
    wt = (mask[Yc, Xc] > 0) & inside
    clipped = (wt & (z >= saturation)).any(1)
    n_sites = wt.sum(1)
    # a neighbour within 2 half px puts its spot in the window: such a dot keeps its start (on a
    # dense ring, 3 px apart, a joint fit of the undersampled spots did not converge)
    dist = np.hypot(uv[:, None, 0] - uv[None, :, 0], uv[:, None, 1] - uv[None, :, 1])
    np.fill_diagonal(dist, np.inf)
    crowded = dist.min(1) < 2 * half
    out = uv.copy()
    ok = ~clipped & ~crowded & (n_sites >= 6)
    todo = np.flatnonzero(ok)
    if len(todo):
        # the window's sites first (a quarter of its pixels on a Bayer mosaic), the rest padding
        K = int(n_sites[todo].max())
        sel = np.argsort(~wt[todo], axis=1, kind="stable")[:, :K]
        Xs, Ys, zs, ws = (np.take_along_axis(a[todo], sel, 1) for a in (X, Y, z, wt))
        zw = np.where(ws, zs, np.nan)
        c, A = np.nanmin(zw, 1), np.nanmax(zw, 1)
        A = A - c
        c, A, x, y = _gauss_newton(zs, ws, Xs, Ys, c, A, uv[todo, 0].copy(), uv[todo, 1].copy(), s2, iterations)
        fit = np.stack([x, y], 1)
        good = (A > 0) & np.isfinite(fit).all(1) & (np.hypot(*(fit - uv[todo]).T) < 1.5)
        out[todo[good]] = fit[good]
        ok[todo[~good]] = False
    return out, ok


def _gauss_newton(z, wt, X, Y, c, A, x, y, s2, iterations):
    """Gauss-Newton steps of the spot model ``c + A exp(-|p - (x, y)|^2 / 2 s2)`` on the sites ``wt``
    (a little Levenberg damping; steps of at most half a pixel)."""
    W = wt.astype(float)
    eye = np.eye(4)
    for _ in range(iterations):
        ex, ey = X - x[:, None], Y - y[:, None]
        k = np.exp(-(ex * ex + ey * ey) / (2 * s2))
        r = np.where(wt, z - (c[:, None] + A[:, None] * k), 0.0)
        Ak = A[:, None] * k / s2
        J = np.stack([W, k * W, Ak * ex * W, Ak * ey * W], 1)  # (m, 4, K), zero off the sites
        H = J @ J.transpose(0, 2, 1)
        g = (J @ r[..., None])[..., 0]
        H = H + (1e-6 * np.diagonal(H, axis1=1, axis2=2))[:, :, None] * eye + 1e-12 * eye
        with np.errstate(all="ignore"):
            d = np.linalg.solve(H, g[..., None])[..., 0]
        d = np.nan_to_num(d)
        d[:, 2:] = np.clip(d[:, 2:], -0.5, 0.5)
        c, A, x, y = c + d[:, 0], A + d[:, 1], x + d[:, 2], y + d[:, 3]
    return c, A, x, y


def range_sign(geo) -> np.ndarray:
    """(n,) +1 where a dot's band radius grows with range along its laser ray, -1 where it shrinks
    (cached on the geometry)."""
    s = getattr(geo, "_dots_range_sign", None)
    if s is None:
        t0 = 0.05
        c = geo.centre
        ok = np.ones(geo.n, bool)
        r = []
        for t in (t0, t0 + 0.01):
            P = geo.o + t * geo.l
            front = (P - geo.C) @ geo.R[:, 2] > 1e-9
            ok &= front
            q = np.full((geo.n, 2), np.nan)
            if front.any():
                q[front] = geo.project(P[front])
            r.append(np.hypot(q[:, 0] - c[0], q[:, 1] - c[1]))
        s = np.where(ok & (r[1] < r[0]), -1.0, 1.0)
        geo._dots_range_sign = s
    return s


def _window_index(order: np.ndarray, window: int, cones: np.ndarray | None = None) -> np.ndarray:
    """(n, 2h+1) indices: row ``j`` holds emitter ``j``'s ``window`` circular neighbours in ``order``.

    ``cones`` (n,): each emitter's cone angle on a multi-cone head. Neighbours are then taken among
    the emitters of the same cone only: the cones' dots lie on different circles in the image, and
    each circle is continuous on its own."""
    n = len(order)
    h = max(1, window // 2)
    if cones is not None and len(np.unique(cones)) > 1:
        out = np.empty((n, 2 * h + 1), np.intp)
        for c in np.unique(cones):
            sub = order[cones[order] == c]  # this cone's emitters, in angle order
            out[sub] = sub[(np.arange(len(sub))[:, None] + np.arange(-h, h + 1)[None, :]) % len(sub)]
        return out
    pos = np.empty(n, np.intp)
    pos[order] = np.arange(n)
    return order[(pos[:, None] + np.arange(-h, h + 1)[None, :]) % n]


def _circular_nanmedian(x: np.ndarray, order: np.ndarray, window: int, index: np.ndarray | None = None) -> np.ndarray:
    """Running median of ``x`` (n,) over ``window`` neighbours in circular ``order``, NaN ignored
    (NaN where a whole window is NaN). ``index``: :func:`_window_index` of (order, window), cached."""
    n = len(x)
    if index is None:
        index = _window_index(order, window)
    W = np.sort(x[index], axis=1)  # NaN last
    h = index.shape[1] // 2
    if not np.isnan(W[:, -1]).any():
        return W[:, h]  # a full (odd) window everywhere: its middle
    cnt = np.sum(np.isfinite(W), axis=1)
    rows = np.arange(n)
    lo = np.maximum(cnt - 1, 0) // 2
    hi = np.maximum(cnt, 1) // 2
    hi = np.where(cnt % 2 == 1, lo, hi)
    return np.where(cnt > 0, 0.5 * (W[rows, lo] + W[rows, np.minimum(hi, W.shape[1] - 1)]), np.nan)


def _circular_line_median(x: np.ndarray, window: int, index: np.ndarray) -> np.ndarray:
    """Running repeated-median line (Siegel) of ``x`` (n,) over each row of ``index`` (rows of
    :func:`_window_index`, (k, 2h+1)), evaluated at the row's centre; NaN ignored.

    Where the robot is off centre the dots' band radius runs with a slope around the ring (a 5 mm
    offset: 8 px over 15 emitters of one cone at 640 x 480). A running median then sits between the
    dots and whatever ghosts its window holds: three ghosts farther along their bands in a window of
    15 put it 2-3 px off the dots on a rendered polished wall, past ``continuity_px``, and two dots
    were taken at their ghosts. The repeated median's slope (the median over points of the median
    of their slopes to the others) and intercept keep its 50 % breakdown and follow the slope; a
    step (an opening) is kept as the median keeps it. Rows with fewer than 2 finite values give the
    plain median (slope 0)."""
    W = x[index].astype(np.float64)  # (n, m)
    m = W.shape[1]
    t = np.arange(m, dtype=np.float64) - m // 2
    dt = t[None, :] - t[:, None]
    np.fill_diagonal(dt, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows and slices
        S = (W[:, None, :] - W[:, :, None]) / dt[None]  # (n, m, m): slope from point k to point l
        slope = np.nanmedian(np.nanmedian(S, axis=2), axis=1)
        slope = np.where(np.isfinite(slope), slope, 0.0)
        return np.nanmedian(W - slope[:, None] * t[None, :], axis=1)


def _bins(geo):
    """The band's 1-px radial bins (cached on the geometry): one row per bin in band order
    (emitter, then radius), with one sentinel row (-inf) before each emitter's bins and after the
    last, so that a bin's neighbours along its band are the rows above and below. Returns the
    band indices of pixel ``j`` of every bin that has one (bins sorted by pixel count, most
    first: a prefix for each ``j``), each row's place in that order, and each row's emitter and
    mean radius."""
    e, rho = geo.band_emitter, geo.band_rho
    key = e.astype(np.int64) * (int(geo.key_scale) + 2) + np.floor(rho).astype(np.int64)
    st = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    cnt = np.diff(np.r_[st, len(key)])
    be = e[st]
    brho = np.bincount(np.repeat(np.arange(len(st)), cnt), rho, minlength=len(st)) / cnt
    first = np.r_[True, be[1:] != be[:-1]]  # the first bin of each emitter
    row = np.arange(len(st)) + np.cumsum(first)  # one sentinel row before each emitter's bins
    rows = (row[-1] + 2) if len(st) else 1
    k = int(cnt.max()) if len(cnt) else 1
    off = np.arange(k)
    G = np.full((rows, k), len(key), np.intp)
    G[row] = np.where(off[None, :] < cnt[:, None], st[:, None] + off[None, :], len(key))
    bep = np.full(rows, -1, np.intp)
    bep[row] = be
    brhop = np.full(rows, np.nan)
    brhop[row] = brho
    # the same maxima with no padding: the bins sorted by pixel count (most first), so that the
    # bins with a j-th pixel are a prefix; pixel j of each is a band index. ``inv``: each padded
    # row's place in that order (``len(st)``, a -inf slot, for the sentinel rows)
    bo = np.argsort(-cnt, kind="stable")
    cs = cnt[bo]
    pref = [st[bo[: int(np.count_nonzero(cs > j))]] + j for j in range(k)]
    inv = np.full(rows, len(st), np.intp)
    inv[row[bo]] = np.arange(len(st))
    return pref, inv, bep, brhop


@functools.lru_cache(maxsize=8)
def _pairs(K: int):
    """The index pairs (i, j), j < i < K, grouped by i, and where each group of i = 1 .. K-1
    starts (a pure function of K, cached; read-only)."""
    I, J = np.tril_indices(K, -1)  # row-major: grouped by i, j ascending
    starts = np.searchsorted(I, np.arange(1, K))
    for a in (I, J, starts):
        a.flags.writeable = False
    return I, J, starts


def candidates(v: np.ndarray | None, geo, thr: float, n_keep: int, sep_px: float, flat: np.ndarray | None = None):
    """The ``n_keep`` strongest local maxima of each emitter's band profile above ``thr``.

    ``v``: the filtered band's values (band order); or None and ``flat``: the filtered ROI,
    flattened (the band's pixels are gathered from it directly).

    Returns ``rho`` (n, n_keep) band radius (NaN where none) and ``amp`` (n, n_keep) filtered value
    (-inf where none), strongest first.
    """
    n = geo.n
    bins = getattr(geo, "_dots_bins", None)
    if bins is None:
        bins = _bins(geo)
        geo._dots_bins = bins
    pref, inv, be, brho = bins
    if v is None:
        src = flat
        pref = geo.__dict__.get("_dots_pref_roi")
        if pref is None:
            pref = geo._dots_pref_roi = [geo.band_index[p] for p in bins[0]]
    else:
        src = v
    # the profile: the maximum of each 1-px bin, pixel by pixel over the bins that have a j-th
    # pixel (a prefix of the count-sorted bins: no padding gathered), then put in band order; the
    # sentinel rows between emitters are -inf, so a bin's neighbours are rows +- 1
    nb = len(pref[0]) if pref else 0
    ps = np.empty(nb + 1, src.dtype)
    ps[nb] = -np.inf
    np.take(src, pref[0], out=ps[:nb], mode="wrap")
    for idx in pref[1:]:
        h = ps[: len(idx)]
        np.maximum(h, src.take(idx, mode="wrap"), out=h)
    pp = ps.take(inv, mode="wrap")
    p = pp[1:-1]
    left, right = pp[:-2], pp[2:]
    is_max = (p >= left) & (p > right) & (p > thr)
    ci = np.flatnonzero(is_max) + 1  # rows of the padded table
    ce, cr, ca = be[ci], brho[ci], pp[ci]
    # strongest first within each emitter, then keep a few more than needed for suppression
    o = np.lexsort((-ca, ce))
    ce, cr, ca = ce[o], cr[o], ca[o]
    K = 2 * n_keep
    start = np.searchsorted(ce, np.arange(n))
    rank = np.arange(len(ce)) - start[ce]
    keep = rank < K
    fk = (ce * K + rank)[keep]  # (row, rank) in the flat (n, K) tables
    R = np.full(n * K, np.nan)
    A = np.full(n * K, -np.inf)
    R[fk] = cr[keep]
    A[fk] = ca[keep]
    R, A = R.reshape(n, K), A.reshape(n, K)
    # non-maximum suppression: a maximum within sep_px of a stronger one of the same emitter is its shoulder
    # (only the pairs j < i: j is the stronger (sorted); laid out (pair, emitter), grouped by i,
    # so that the "any" over j is a reduceat over whole rows of emitters)
    I, J, starts = _pairs(K)
    RT = np.ascontiguousarray(R.T)
    close = np.abs(RT.take(I, axis=0) - RT.take(J, axis=0)) < sep_px
    sup = np.zeros((K, n), bool)
    if K > 1:
        sup[1:] = np.logical_or.reduceat(close, starts, axis=0)
    sup = sup.T
    A = np.where(sup, -np.inf, A)
    R = np.where(sup, np.nan, R)
    o = np.argsort(-A, axis=1, kind="stable")[:, :n_keep]
    return np.take_along_axis(R, o, 1), np.take_along_axis(A, o, 1)


TAIL_MARGIN = 1.3


def neighbour_tails(R: np.ndarray, A: np.ndarray, order: np.ndarray, cones: np.ndarray, tol_px: float,
                    masters: np.ndarray | None = None) -> np.ndarray:
    """(n, k) bool: candidates that are a neighbouring emitter's dot seen in this emitter's band.

    On a multi-cone head the neighbours around the ring belong to the other cone, so their dots lie
    at another image radius, and a bright (saturated) neighbour's tail crosses into this band there:
    nearer along the ray than this emitter's own dot, so the first-hit rule would take it. A
    candidate is such a tail when an emitter next to it around the ring (``order``: by angle) of
    another cone (``cones``: each emitter's tilt) has a candidate within ``tol_px`` of the same
    radius that stands ``TAIL_MARGIN`` times higher above the background (``A``: the excess) and is
    not itself such a tail (a second pass): its own dot, whose tail this is. This emitter's own dot is not masked by its tail in the neighbour's
    band, which is fainter than it; a dot near its band's edge can leave a tail as bright as itself
    in the next band (saturated dots are flat-topped), hence the margin, and the continuity pass
    that follows settles those.

    ``masters`` (n, k) bool: only these candidates may mask (:func:`choose` passes each band's
    initial pick, its own dot); else two passes, in which what the first pass found a tail masks
    nothing in the second.
    """
    n = len(order)
    pos = np.empty(n, np.intp)
    pos[order] = np.arange(n)
    steps = []
    for step in (-1, 1):
        j = order[(pos + step) % n]
        close = np.abs(R[:, :, None] - R[j][:, None, :]) <= tol_px  # NaN compares False
        brighter = A[j][:, None, :] > TAIL_MARGIN * np.maximum(A[:, :, None], 0.0)
        steps.append((j, close & brighter & (cones[j] != cones)[:, None, None]))
    # Two passes: a tail masks nothing. A bright dot's tail in the next band can be brighter than
    # the dot of the band beyond (a polished wall: dots 2-40x apart), and would mask it; so the
    # masters of the second pass are the candidates the first left standing.
    if masters is not None:
        tail = np.zeros(R.shape, bool)
        for j, cb in steps:
            tail |= (cb & masters[j][:, None, :]).any(2)
        return tail
    tail = np.zeros(R.shape, bool)
    for _ in range(2):
        new = np.zeros(R.shape, bool)
        for j, cb in steps:
            new |= (cb & ~tail[j][:, None, :]).any(2)
        tail = new
    return tail


def _first_hits(R: np.ndarray, ex: np.ndarray, valid: np.ndarray, strong_rel: float, sign: np.ndarray):
    """Per emitter the index of the strong valid candidate of least range (module doc, step 3) and
    whether there is one."""
    top = np.maximum.reduce(np.where(valid, ex, -np.inf).T, axis=0)  # (over the leading axis: whole rows at a time)
    strong = valid & (ex >= strong_rel * top[:, None])
    kk = np.where(strong, sign[:, None] * R, np.inf)  # the key grows with range along the laser ray
    first = np.argmin(kk, axis=1)
    return first, np.isfinite(kk[np.arange(len(R)), first])


def choose(R: np.ndarray, A: np.ndarray, geo, bg: float, strong_rel: float, window: int, tol_px: float,
           iterations: int = 2):
    """Pick one candidate per emitter by first hit and continuity (module doc, steps 3-5).

    Returns ``rho`` (n,) (NaN: no candidate) and ``amp`` (n,) (-inf: none).
    """
    n = geo.n
    valid = np.isfinite(R)
    if not valid.any():
        return np.full(n, np.nan), np.full(n, -np.inf)
    ex = A - bg
    sign = range_sign(geo)
    if geo.ring.multi_cone:
        cones = geo.ring.tilts_deg
        v1 = valid & ~neighbour_tails(R, ex, geo.phi_order, cones, tol_px)
        # a tail is masked by its neighbour's own dot only: each band's first hit without tails.
        # (Another candidate of that band may be a third dot's tail, as bright as a dot where both
        # are saturated: it masked the dot beyond, which was then taken at a ghost.)
        f1, h1 = _first_hits(R, ex, v1, strong_rel, sign)
        masters = np.zeros(R.shape, bool)
        masters[np.flatnonzero(h1), f1[h1]] = True
        valid &= ~neighbour_tails(R, ex, geo.phi_order, cones, tol_px, masters=masters)
    first, has = _first_hits(R, ex, valid, strong_rel, sign)
    # (X[rows, j] as a gather from the flat table: row r's j-th entry is r * width + j)
    base = np.arange(n) * R.shape[1]
    Rf, Af = R.ravel(), A.ravel()
    pick0 = np.where(has, first, 0)
    pick = pick0
    pick_rho = np.where(has, Rf.take(base + pick), np.nan)
    wi = geo.__dict__.setdefault("_dots_window", {})
    if window not in wi:
        wi[window] = _window_index(geo.phi_order, window, geo.ring.tilts_deg if geo.ring.multi_cone else None)
    for it in range(iterations):
        ref = _circular_nanmedian(pick_rho, geo.phi_order, window, wi[window])
        near = valid & (np.abs(R - ref[:, None]) <= tol_px)
        lost = np.flatnonzero(~near.any(axis=1) & valid.any(axis=1))
        if len(lost):
            # no candidate near the median: where the band radii run with a slope (an off-centre
            # robot) and ghosts fill the window, the median is off the dots; the robust line is
            # not (and costs a few ms for every emitter, so it is taken only here)
            ref[lost] = _circular_line_median(pick_rho, window, wi[window][lost])
            near[lost] = valid[lost] & (np.abs(R[lost] - ref[lost, None]) <= tol_px)
        an = np.where(near, A, -np.inf)
        best = np.argmax(an, axis=1)
        ok = np.isfinite(an.ravel().take(base + best))
        pick = np.where(ok, best, pick0)
        prev, pick_rho = pick_rho, np.where(ok | has, Rf.take(base + pick), np.nan)
        # (np.array_equal(prev, pick_rho, equal_nan=True))
        if it + 1 < iterations and ((prev == pick_rho) | (np.isnan(prev) & np.isnan(pick_rho))).all():
            break  # a fixed point: a further pass would repeat this one exactly
    amp = np.where(np.isfinite(pick_rho), Af.take(base + pick), -np.inf)
    return pick_rho, amp



def share_crowded(uv: np.ndarray, amp: np.ndarray, e: np.ndarray, px: np.ndarray, py: np.ndarray, wt: np.ndarray,
                  sigma_px: float, radius_px: float, cone: np.ndarray | None = None, iterations: int = 3) -> tuple[np.ndarray, int]:
    """Centroids of crowded dots with each window pixel's weight shared among the dots whose spots
    overlap there, in proportion to each spot's model (a Gaussian of ``sigma_px`` and amplitude
    ``amp``) at that pixel: the flux-sharing deblend of crowded-field photometry.

    Why: where two dots lie within a few spot widths (two cones' circles 5 px apart at 320 x 240,
    64 dots), a dot's centroid window holds its neighbour's tail above threshold and the two
    centroids pull toward each other, 1 px on rendered frames (3-4 mm of range on a 30 deg cone).
    Sharing each pixel by the spot models removes the pull; the models' positions are the
    centroids themselves, so it iterates (``iterations`` times) from the plain centroids.

    ``uv`` (n, 2): the plain centroids (NaN where no dot); ``amp`` (n,): each dot's peak above the
    background; ``e``, ``px``, ``py``, ``wt``: each window pixel's emitter, position and weight
    (> 0). Only dots with another dot within ``radius_px`` move; with ``cone`` (n,), each dot's
    cone angle, only a neighbour of another cone counts: neighbours on one cone's image circle lie
    across the band, and their pull moves a centroid off its epipolar line (the triangulation's gap),
    not along it (its range), while a spot model a little off the true one would move it along.
    Returns the centroids and the number of dots that moved (0: none, ``uv`` itself returned).
    """
    f = np.flatnonzero(np.isfinite(uv[:, 0]))
    if len(f) < 2:
        return uv, 0
    P = uv[f]
    d2 = (P[:, None, 0] - P[None, :, 0]) ** 2 + (P[:, None, 1] - P[None, :, 1]) ** 2
    np.fill_diagonal(d2, np.inf)
    near = d2 < radius_px * radius_px
    if cone is not None:
        c = np.asarray(cone)[f]
        near &= c[:, None] != c[None, :]
    deg = near.sum(1)
    if not deg.any():
        return uv, 0
    # neighbour table (n, K) of emitter ids, -1 padded
    K = int(deg.max())
    nb = np.full((len(uv), K), -1, np.intp)
    rows, cols = np.nonzero(near)
    slot = np.arange(len(rows)) - np.repeat(np.cumsum(deg) - deg, deg)  # (np.nonzero is row-major)
    nb[f[rows], slot] = f[cols]
    crowded = np.zeros(len(uv), bool)
    crowded[f[deg > 0]] = True
    sel = crowded[e]
    ec, xc, yc, wc = e[sel], px[sel], py[sel], wt[sel]
    nbc = nb[ec]  # (entries, K)
    has = nbc >= 0
    nbi = np.where(has, nbc, 0)
    a = np.where(np.isfinite(amp), np.maximum(amp, 0.0), 0.0)
    inv2s2 = 0.5 / float(sigma_px) ** 2
    out = uv.copy()
    for _ in range(iterations):
        gs = a[ec] * np.exp(-((xc - out[ec, 0]) ** 2 + (yc - out[ec, 1]) ** 2) * inv2s2)
        gn = np.where(has, a[nbi] * np.exp(-((xc[:, None] - out[nbi, 0]) ** 2 + (yc[:, None] - out[nbi, 1]) ** 2) * inv2s2), 0.0).sum(1)
        w = wc * gs / np.maximum(gs + gn, 1e-300)
        S = np.bincount(ec, w, minlength=len(uv))
        ok = crowded & (S > 0)
        out[ok, 0] = np.bincount(ec, w * xc, minlength=len(uv))[ok] / S[ok]
        out[ok, 1] = np.bincount(ec, w * yc, minlength=len(uv))[ok] / S[ok]
    return out, int(crowded.sum())
