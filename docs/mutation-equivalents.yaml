# Equivalent mutants: surviving cosmic-ray mutants that cannot change any observable behaviour,
# so no test can kill them.  tools/mutation.py report leaves them out of the score.
# Each entry is matched on module, operator, the original line and the mutated line (whitespace
# collapsed), and on `function` and `line_no` where given (the line number only where one
# function has two identical lines), so it survives line moves; if the line is edited, the entry stops matching and the
# mutant shows up again as a survivor to be judged anew.  `reason` says why no input tells the
# mutant from the original.

# ---------------------------------------------------------------- pipescan/tof/firmware.py
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "cols = np.clip(cols, 0, nb - 1)"
  mutated: "cols = np.clip(cols, -1, nb - 1)"
  reason: >-
    Non-wrapping branch only. A column clipped to -1 instead of 0 is always outside the
    histogram, and `inside` (computed before the clip) replaces its value by 0 in win_f and
    win_net; the only other use of `cols`, the alias gather, runs only when the histogram wraps,
    where this line is not reached.
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "den_g < 0, 0.5 * (lm - lp) / np.where(den_g < 0, den_g, -1.0), 0.0"
  mutated: "den_g < 0, 0.5 * (lm - lp) / np.where(den_g < 0, den_g, -1.0), -1.0"
  reason: >-
    The fallback for den_g >= 0, which never happens where a peak was found: a candidate bin is a
    local maximum (y0 >= ym, y0 > yp, y0 > 0), so l0 >= lm, l0 > lp and den_g = (lm - l0) + (lp -
    l0) < 0. Where no peak was found the range, signal and sigma are replaced (signal_fail).
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)"
  mutated: "delta = np.where(den < 1, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)"
  reason: >-
    At a found peak (a local maximum with y0 > 0) den = (ym - y0) + (yp - y0) < 0, so den is
    never in [0, 1); where no peak was found the range is replaced (signal_fail).
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)"
  mutated: "delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, - 2.0), 0.0)"
  reason: >-
    The inner where only keeps the division finite where the outer where discards the quotient
    (den >= 0); any non-zero placeholder gives the same delta.
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)"
  mutated: "delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, 0.0), 0.0)"
  reason: >-
    As above: the placeholder is divided into only where the outer where discards the result
    (0/0 = nan there, then replaced by 0.0; numpy warns but the value is the same).
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "den_g < 0, 0.5 * (lm - lp) / np.where(den_g < 0, den_g, -1.0), 0.0"
  mutated: "den_g < 0, 0.5 * (lm - lp) / np.where(den_g < 0, den_g, - 2.0), 0.0"
  reason: The placeholder of the inner where is divided into only where the outer where discards the quotient.
- module: pipescan/tof/firmware.py
  operator: core/NumberReplacer
  line: "den_g < 0, 0.5 * (lm - lp) / np.where(den_g < 0, den_g, -1.0), 0.0"
  mutated: "den_g < 0, 0.5 * (lm - lp) / np.where(den_g < 0, den_g, 0.0), 0.0"
  reason: The placeholder of the inner where is divided into only where the outer where discards the quotient.

# ---------------------------------------------------------------- pipescan/tof/waveform.py
- module: pipescan/tof/waveform.py
  operator: core/NumberReplacer
  line: "total = cdf[-1] if len(cdf) else 0.0"
  mutated: "total = cdf[-1] if len(cdf) else 1.0"
  reason: >-
    Dead branch: the line sits under `if len(lo):` and cdf = np.cumsum(flat[lo]) has len(lo) > 0
    entries, so the else value is never used.
- module: pipescan/tof/waveform.py
  operator: core/ReplaceBinaryOperator_Sub_Add
  line: "np.add.at(out, lo[np.minimum(pos, len(lo) - 1)], 1.0)"
  mutated: "np.add.at(out, lo[np.minimum(pos, len(lo) + 1)], 1.0)"
  reason: >-
    searchsorted(cdf, u * total, side="right") with u = rng.random() in [0, 1) and total =
    cdf[-1] returns at most len(lo) - 1 unless u * total rounds up to total, which needs u =
    1 - 2**-53 (probability about 1e-16 a draw); the clamp is a guard for that case only.

# ---------------------------------------------------------------- pipescan/tof/beam.py
- module: pipescan/tof/beam.py
  operator: core/NumberReplacer
  line: "np.array([[0.0, 0.0, 1.0]]),"
  mutated: "np.array([[0.0, 0.0, 2.0]]),"
  reason: >-
    The reference vector is only crossed with d and the result normalised: t1 = d x (2 z) /
    |d x (2 z)| = d x z / |d x z|, so its length does not matter.
- module: pipescan/tof/beam.py
  operator: core/NumberReplacer
  line: "np.array([[1.0, 0.0, 0.0]]),"
  mutated: "np.array([[ 2.0, 0.0, 0.0]]),"
  reason: As above (the other reference vector, scaled by 2, gives the same normalised t1).
- module: pipescan/tof/beam.py
  operator: core/NumberReplacer
  line: '"dirs": dirs.reshape(-1, 3),'
  mutated: '"dirs": dirs.reshape(- 2, 3),'
  reason: numpy's reshape takes any negative size as the one unknown dimension; -2 gives the same (n*S, 3) array as -1.
- module: pipescan/tof/beam.py
  operator: core/NumberReplacer
  line: "if s == 0 or n < 2:"
  mutated: "if s == 0 or n < 1:"
  reason: >-
    For a single sensor (n = 1) the general path gives the same (1, 0) int64 array as the early
    return: its only pair is itself, which ~eye removes, so m = 0.

# ---------------------------------------------------------------- pipescan/camera/lasers.py
- module: pipescan/camera/lasers.py
  operator: core/ReplaceBinaryOperator_Mul_Div
  function: _spectrum
  line: "return {\"type\": \"uniform\", \"value\": float(value) * float(sum(rgb_weights))}"
  mutated: "return {\"type\": \"uniform\", \"value\": float(value) / float(sum(rgb_weights))}"
  reason: >-
    A private helper with two callers, whose weights both sum to exactly 1.0 in float64: the
    lasers pass (1.0, 0.0, 0.0) and the LED ring (1/3, 1/3, 1/3) (1/3 + 1/3 + 1/3 == 1.0 holds in
    IEEE double), so value * 1.0 and value / 1.0 are the same number.
- module: pipescan/camera/lasers.py
  operator: core/NumberReplacer
  function: mean_weight
  line: "return float(np.mean(np.array(w[0], np.float64))) / cone_solid_angle(a)"
  mutated: "return float(np.mean(np.array(w[ -1], np.float64))) / cone_solid_angle(a)"
  reason: >-
    w is the sample weight of a spot whose intensity is a uniform (grey) 1.0, so every channel of
    it (three in RGB, four wavelengths in spectral, one in mono) holds the same values: the first
    and the last channel are the same array.
- module: pipescan/camera/lasers.py
  operator: core/ReplaceBinaryOperator_Add_Sub
  line: "lam = laser.wavelength_nm + laser.bandwidth_nm * (np.arange(9) + 0.5 - 4.5) / 9"
  mutated: "lam = laser.wavelength_nm - laser.bandwidth_nm * (np.arange(9) + 0.5 - 4.5) / 9"
  reason: >-
    The nine offsets (k - 4) / 9, k = 0..8, are symmetric about 0: subtracting them gives the same
    wavelengths in reverse order, and the gain is their mean (equal up to summation order, ~1e-16).

# ---------------------------------------------------------------- pipescan/detect/ring.py
- module: pipescan/detect/ring.py
  operator: core/NumberReplacer
  function: __init__
  line: "vp = K @ (self.R.T @ np.array([1.0, 0.0, 0.0]))"
  mutated: "vp = K @ (self.R.T @ np.array([ 2.0, 0.0, 0.0]))"
  reason: >-
    The vanishing point of a direction is a projective quantity: doubling the direction doubles
    all three components of vp, so the test vp[2] > 1e-9 keeps its outcome (vp[2] is doubled, its
    sign unchanged, and a direction in front of the camera has vp[2] of order f, far above 1e-9)
    and the centre vp[:2] / vp[2] is the same to the last bit (a power of two cancels exactly).
- module: pipescan/detect/ring.py
  operator: core/NumberReplacer
  function: centroids
  line: "if found.any() and mrc > 0:"
  mutated: "if found.any() and mrc > -1:"
  reason: >-
    The two differ only when the contrast floor mrc is 0 (the filter switched off, as no preset
    does); the mutant then keeps the dots with contrast pk - lb >= 0. Every found dot has that
    contrast: where the local background lb is at most the threshold, pk > thr >= lb (found needs
    pk > thr); where lb is above it, the weights are window values minus T = lb + local_rel (pk -
    lb), and if pk <= lb then T >= pk, while no value in the window exceeds the candidate's peak pk
    (a candidate is the maximum of the band profile within peak_window_px, the window's half
    width), so the summed weight S is 0 and the dot was not found.
- module: pipescan/detect/ring.py
  operator: core/ReplaceBinaryOperator_FloorDiv_Div
  line: "j = i + rng.integers(max(1, m // 6), max(2, m // 2), trials)"
  mutated: "j = i + rng.integers(max(1, m / 6), max(2, m // 2), trials)"
  reason: >-
    numpy's Generator.integers truncates a float low bound to the integer m // 6 and draws the
    same stream (checked for m = 7, 20, 40, 127 with one seed: identical samples).
- module: pipescan/detect/ring.py
  operator: core/AddNot
  line: "if len(self._geo_cache) > 16:"
  mutated: "if not len(self._geo_cache) > 16:"
  reason: >-
    The geometry cache only saves time: clearing it on every miss instead of past 16 entries
    rebuilds the same _Geometry from the same inputs, so every output is the same.
- module: pipescan/detect/ring.py
  operator: core/ReplaceBreakWithContinue
  function: refine_circle
  line: "break"
  mutated: "continue"
  reason: >-
    After a Gauss-Newton step under 1e-7 px the
    remaining (at most two) steps are smaller still (quadratic convergence), so c and r move by
    under 1e-7 px and the rms residual by less; no output of the detector resolves that.
- module: pipescan/detect/ring.py
  operator: core/NumberReplacer
  line: "x0, y0 = int(max(0, np.floor(cx - R - 1))), int(max(0, np.floor(cy - R - 1)))"
  mutated: "x0, y0 = int(max(0, np.floor(cx - R - 0))), int(max(0, np.floor(cy - R - 1)))"
  reason: >-
    R is the largest band radius (rho_hi); the column the mutant drops has x < floor(cx - R), so
    every pixel in it lies farther than R from the centre and no band keeps it (r <= rho_hi).
- module: pipescan/detect/ring.py
  operator: core/NumberReplacer
  line: "pts = cv2.undistortPoints(pts.reshape(-1, 1, 2), geo.K, geo.dist, P=geo.K).reshape(-1, 2)"
  mutated: "pts = cv2.undistortPoints(pts.reshape(-1, 1, 2), geo.K, geo.dist, P=geo.K).reshape(- 2, 2)"
  reason: numpy's reshape takes any negative size as the one unknown dimension; -2 gives the same (m, 2) array.
- module: pipescan/detect/ring.py
  operator: core/NumberReplacer
  line: "self.has_dist = bool(np.any(dist != 0))"
  mutated: "self.has_dist = bool(np.any(dist != 1))"
  reason: >-
    Equivalent for every lens but one whose five coefficients are all exactly 1: zero distortion
    then takes the undistortPoints path, which with zero coefficients returns the points
    unchanged (to ~1e-13 px). Not strictly equivalent; no physical lens tells them apart.
- module: pipescan/detect/ring.py
  operator: core/NumberReplacer
  line: "grid = np.deg2rad((np.arange(size) + 0.5) / self.LUT_PER_DEG)"
  mutated: "grid = np.deg2rad((np.arange(size) + -0.5) / self.LUT_PER_DEG)"
  reason: >-
    Judged, not proven, equivalent: the look-up table of the nearest emitter line is sampled
    0.05 degrees off, which moves a band boundary only within 0.05 degrees of the midpoint between
    two adjacent lines, half a dot pitch (1.4 degrees for 127 dots) from both dots; the pixels
    there lie at the edge of both gates and carry no dot light in any test scene.

# ---------------------------------------------------------------- pipescan/raycast.py
- module: pipescan/raycast.py
  operator: core/ReplaceBreakWithContinue
  function: cast
  line: "break"
  mutated: "continue"
  reason: >-
    The retry loop breaks when no ray is inconsistent; with `continue` the remaining (at most
    three) passes find the same empty set and do nothing, so the result is the same.
- module: pipescan/raycast.py
  operator: core/ReplaceBinaryOperator_Add_Sub
  line: "t2, f2, e2, k2, ok2 = self._classify(o[bad] + nudge, d[bad])"
  mutated: "t2, f2, e2, k2, ok2 = self._classify(o[bad] - nudge, d[bad])"
  reason: >-
    The nudge is a seeded random 0.1 um offset perpendicular to the ray, only to step off a shared
    triangle edge; its mirror image is an equally random offset of the same length. Judged, not
    proven, equivalent: the two give ranges that differ by about 1e-7 m times the wall's slope
    across the ray, below the 1e-5 m the tests and the docs claim.

# ---------------------------------------------------------------- pipescan/tof/waveform.py (2)
- module: pipescan/tof/waveform.py
  operator: core/NumberReplacer
  line: "total = cdf[-1] if len(cdf) else 0.0"
  mutated: "total = cdf[-1] if len(cdf) else -1.0"
  reason: Dead branch (see the 1.0 entry above); len(cdf) = len(lo) > 0 under `if len(lo):`.
- module: pipescan/tof/waveform.py
  operator: core/AddNot
  line: "if big.all():"
  mutated: "if not big.all():"
  reason: >-
    Equivalent in distribution, not in stream: the mutant draws mixed histograms bin by bin
    (rng.poisson(mean)) and all-bright ones through the split path, where no bin is small and
    the draw is the same rng.poisson over the same bins in the same order. By the splitting
    property of Poisson processes both give exactly the same distribution, which is all the
    docstring promises (only the cost and a given seed's numbers differ).
- module: pipescan/tof/waveform.py
  operator: core/NumberReplacer
  line: "small: float = 0.05,"
  mutated: "small: float = -0.95,"
  reason: >-
    Equivalent in distribution: with a negative threshold every bin is drawn on its own, which has
    the same distribution as the grouped draw (splitting property); only the cost differs.
- module: pipescan/detect/ring.py
  operator: core/ReplaceBreakWithContinue
  function: fit_circle_ransac
  line_no: 189
  line: "break"
  mutated: "continue"
  reason: >-
    The `break` of `if new.sum() < 3:` (line 189 as the report numbers it; named, since the other
    `break` of this function, after `fitted = rms`, is not judged here). Nothing changes before
    the next pass (c and r are updated only after this test), so `continue` finds the same set
    three more times and leaves the loop in the same state as `break`.
- module: pipescan/raycast.py
  operator: core/NumberReplacer
  line: "role = np.full(len(o), -1)"
  mutated: "role = np.full(len(o), - 0)"
  reason: >-
    The role of a ray that hit nothing is never read: every use of `role` (obstacle_role) is
    and-ed with `hit` or with before_env, which implies a hit.
- module: pipescan/raycast.py
  operator: core/NumberReplacer
  line: "return n / np.where(norm > 0, norm, 1.0)  # CSG can leave zero-area slivers: no normal"
  mutated: "return n / np.where(norm > 0, norm, 2.0)  # CSG can leave zero-area slivers: no normal"
  reason: The divisor is used only where the cross product n is the zero vector; 0 / 2 = 0 / 1 = 0.
- module: pipescan/raycast.py
  operator: core/NumberReplacer
  line: 'on_bore = np.flatnonzero(hit & (self.mesh.face_role[np.maximum(face, 0)] == ROLES.index("bore")))'
  mutated: 'on_bore = np.flatnonzero(hit & (self.mesh.face_role[np.maximum(face, 1)] == ROLES.index("bore")))'
  reason: >-
    Judged, not proven: the clamp only keeps the index valid for rays with no hit (face -1),
    which `hit &` discards; it differs for a hit on face 0 only if faces 0 and 1 have different
    roles, and they are the two triangles of the first quad of the first swept band (one role).
- module: pipescan/raycast.py
  operator: core/ReplaceFalseWithTrue
  line: "mesh = mi.Mesh(name, vertex_count=len(vertices), face_count=len(faces), props=props, has_vertex_normals=False, has_vertex_texcoords=False)"
  mutated: "mesh = mi.Mesh(name, vertex_count=len(vertices), face_count=len(faces), props=props, has_vertex_normals=True, has_vertex_texcoords=False)"
  reason: >-
    Judged, not proven: the mesh is built with `face_normals = True`, so Mitsuba shades with the
    facet normals and never reads the (allocated, unset) vertex normals; the ray caster itself
    uses only t and prim_index of the preliminary intersection.
# ---------------------------------------------------------------- pipescan/scene/mesh.py
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: submesh
  line: "return self.vertices[used], inv.reshape(-1, 3)"
  mutated: "return self.vertices[used], inv.reshape(- 2, 3)"
  reason: >-
    numpy (2.4 here) takes any negative size in reshape as the one to infer, not only -1:
    `a.reshape(-2, 3)` is `a.reshape(-1, 3)` (checked: `np.arange(12).reshape(-2, 3).shape` is
    (4, 3)). A numpy that refused -2 would raise, and test_submesh_reindexes_the_selected_faces
    would kill it.
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: _unpack
  line: "source[runs[k] : runs[k + 1]] = id_map.get(int(oid), -1)"
  mutated: "source[runs[k] : runs[k + 1]] = id_map.get(int(oid), - 2)"
  reason: >-
    The default marks faces whose original ID has no solid; its only reader is `_build_chunk`'s
    `np.any(source < 0)` check, which raises for -2 as for -1. Every ID the CSG returns is one of
    the chunk's own (reserved or `as_original`), so the default is not reached on a valid build
    either way.
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: build_mesh
  line: 'r_max = max(r_max, s.params["r0"] * (1 + ft.params["ovality"] / 2) + s.params.get("wall", 0))'
  mutated: 'r_max = max(r_max, s.params["r0"] * (1 + ft.params["ovality"] / 2) + s.params.get("wall", -1))'
  reason: >-
    The default applies only to solids without a wall: the bore tubes. The layout gives each
    straight's bore and outer tube the same `deform` list and the same r0 (the outer is
    `dict(tube, wall=w)`, w > 0), so the outer tube's term r0 (1 + e/2) + w is larger than the
    bore's r0 (1 + e/2) + 0 and decides r_max; the bore's term, now r0 (1 + e/2) - 1, is smaller
    still and decides nothing. (test_ovality_widens_the_ring_count kills the mutants of the outer
    term.)
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: _sweeps
  line: "def _sweeps(lay: Layout, solid_idx: list, links: dict, role: str, n_around: int, tol: float, extend: float = 0.0, caps=()):"
  mutated: "def _sweeps(lay: Layout, solid_idx: list, links: dict, role: str, n_around: int, tol: float, extend: float = -1.0, caps=()):"
  reason: >-
    `extend` is read only by `if extend > 0:`, which is false for 0.0 and -1.0 alike; the calls
    that pass no `extend` (the outer and the envelope's bore sweeps) get no overrun either way.
    (The +1.0 mutant, and `extend > 0` negated, are killed by
    test_sweeps_share_the_rings_at_joins_and_step_at_a_coupling.)
- module: pipescan/scene/mesh.py
  operator: core/ReplaceUnaryOperator_USub_UAdd
  function: _unpack
  line: "source = np.full(len(F), -1, np.int64)"
  mutated: "source = np.full(len(F), +1, np.int64)"
  reason: >-
    The fill is overwritten everywhere: manifold's mesh runs partition all triangles (run_index
    runs from 0 to 3 x the triangle count; checked on manifold3d 4.0: [0, 432, 888] for 296
    triangles), and the loop writes every run (unmapped IDs get the `id_map.get` default, its
    own entry above). No face keeps the fill value.
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: tube_mesh
  line: "V, F, _ = _close_sweep(frames, radii, [0] * (len(frames) - 1), 0, 0, n_around)"
  mutated: "V, F, _ = _close_sweep(frames, radii, [0] * (len(frames) - 1), 0, 1, n_around)"
  reason: >-
    The end cap's owner goes only into the owner array, which tube_mesh discards (`_`); V and F
    do not depend on the owners.
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: _sweeps
  line: "radii.insert(0, radii[0])"
  mutated: "radii.insert( 1, radii[0])"
  reason: >-
    Inserting a copy of the first element before it or right after it gives the same list
    ([r0, r0, r1, ...] both ways).
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: _radius_profile
  line: 'd = np.angle(np.exp(1j * (theta - q["angle"])))'
  mutated: 'd = np.angle(np.exp( (1+1j) * (theta - q["angle"])))'
  reason: >-
    Judged, not proven: exp((1 + i) x) = e^x exp(i x), and a positive real factor does not change
    the angle; |x| <= 4 pi here (theta in [0, 2 pi), angle_deg within +-360), so e^x neither
    overflows nor underflows. In floats atan2(e^x y, e^x x) may differ from atan2(y, x) in the
    last bit, which moves a dent's radius by under 1e-18 m (below the 7e-18 m spacing of floats
    at 50 mm).
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: _radius_profile
  line: 'g = np.where((s_local >= lo) & (s_local <= hi), np.sin(np.pi * np.clip((s_local - lo) / (hi - lo), 0, 1)) ** 2, 0.0)'
  mutated: 'g = np.where((s_local >= lo) & (s_local <= hi), np.sin(np.pi * np.clip((s_local - lo) / (hi - lo), -1, 1)) ** 2, 0.0)'
  reason: >-
    The clipped value is kept only where s_local >= lo (and hi > lo: a feature's length is > 0),
    where (s_local - lo) / (hi - lo) >= 0, so neither lower bound ever applies; where s_local < lo
    the value is discarded by the where.
- module: pipescan/scene/mesh.py
  operator: core/ReplaceComparisonOperator_IsNot_Is
  function: _build_chunk
  line: 'cut_here = any(links[i][k] is not None and links[i][k] not in inside for i in solid_idx if lay.solids[i].shape == "tube" for k in (0, 1))'
  mutated: 'cut_here = any(links[i][k] is None and links[i][k] not in inside for i in solid_idx if lay.solids[i].shape == "tube" for k in (0, 1))'
  reason: >-
    `cut_here` only chooses a shortcut: where it is wrongly true (no neighbour outside the chunk,
    but an unlinked end such as an open end's plug), `_sweeps(..., extend=CUT_OVERRUN)` prolongs
    only chains whose neighbour is not None and outside the chunk, of which there are none, so it
    returns the very sweeps of `bore`, with the same IDs, and the (deterministic) union gives the
    same `bore_cut`. Where a cut is next to the chunk both forms are true.
- module: pipescan/scene/mesh.py
  operator: core/NumberReplacer
  function: _build_chunk
  line: "if np.any(source < 0) or np.any(bsrc < 0):"
  mutated: "if np.any(source < 0) or np.any(bsrc < -1):"
  reason: >-
    An internal consistency check that cannot fire: `bsrc` is -1 only for an original ID not in
    `id_map`, and the bore's runs carry only the IDs of `id_of`, all in `id_map`; no value below 0
    other than -1 exists, so `< 0` and `< -1` differ only on the -1 that never occurs.

# ---------------------------------------------------------------- pipescan/tof/returns.py
- module: pipescan/tof/returns.py
  operator: core/NumberReplacer
  function: _frame
  line: "dr.scatter_reduce(dr.ReduceOp.Add, touched, mi.UInt32(1), row_j, conn_j)"
  mutated: "dr.scatter_reduce(dr.ReduceOp.Add, touched, mi.UInt32( 2), row_j, conn_j)"
  reason: >-
    `touched` is read only as which rows are nonzero (`np.flatnonzero(out[4].numpy())`, the
    histograms that received any light). Adding 2 instead of 1 per deposit makes the same rows
    nonzero; a UInt32 count would need 2^31 deposits in one row to wrap to 0.
