# ring: laser-dot camera detector using the ring-head physics (pipescan/detect/ring.py).
# Image thresholds in grey levels of the chosen channel; geometry thresholds in mm (radial).
channel: red             # red (RGB order) | gray | max
blur_sigma_px: 0.8       # Gaussian pre-filter (matched to ~1 mm laser dots at 0.2 m); 0 = none
bayer_blur_sigma_px: 1.2 # at least this on images demosaiced from a Bayer mosaic (meta.sensor.bayer), unless bayer_raw
bayer_raw: false         # true: Bayer frames filtered on the red sites only (dots.py); finds more dots, centroids 0.1 px worse (docs/detectors.md)
bayer_pattern: RGGB      # the mosaic when the frame says only that it is Bayer (both shipped colour presets are RGGB)
bayer_fit: true          # on Bayer frames, each dot's position from a least-squares fit of its spot to the red sites (dots.py)
spot_sigma_px: 0.76      # the dot image's sigma for that fit, px: lens PSF 0.7 (camera.psf_sigma_px) with the pixel box
deblend: true            # dots closer than the window + 3 spot widths share each pixel by their spot models (dots.share_crowded)
dot_candidates: 4        # local maxima kept per search band (the strongest, >= peak_window_px apart)
dot_strong_rel: 0.5      # a candidate counts for the first hit when >= this x the band's strongest (above background; polished walls put weaker reflections nearer)
dot_continuity_window: 15 # emitters in the running median of band radius around the ring (resists ghost runs up to 7)
dot_continuity_px: 2.0   # a candidate this close to that median is the dot (the strongest such); else the first hit
noise_stride: 4          # subsample stride for the background median / MAD noise estimate
k_sigma: 3.0             # threshold >= background + k_sigma * noise (of the smoothed image)
rel_threshold: 0.05      # ... and >= background + rel_threshold * (peak - background)
abs_threshold: 2.0       # ... and >= background + abs_threshold
min_range_m: 0.0         # search each beam's epipolar segment for its dot from this range ...
max_range_m: 0.3         # ... to this one (m along the beam; beyond it a dot counts as no return)
band_pad_px: 3.0         # the segment's radial extent in the image, padded by this
peak_window_px: 4.0      # a dot is the pixels within this (radially) of its brightest point on the segment
local_rel: 0.25          # where the local background is above threshold (glow): a dot is above it + local_rel x (peak - it)
gate_px: 2.5             # a pixel belongs to an emitter's dot within this of its epipolar line
max_offset_px: 0.8       # a centroid further than this from its epipolar line is a neighbour's tail, not a dot
min_rel_weight: 0.2      # a dot needs at least this fraction of the median dot's summed weight
min_rel_contrast: 0.6    # ... and a peak above its local background of at least this fraction of the median dot's
bayer_min_rel_contrast: 0.3 # ... on a demosaiced Bayer frame (a dot on a blue site peaks at 30-50 % of one on a red site)
min_radius_px: 5.0       # ignore pixels this close to the projected axis
min_dot_weight: 0.5      # a dot needs summed (value - threshold) >= this x (threshold - background)
ref_range_m: 0.07        # range along a beam used to find its epipolar line's angle
ransac_trials: 48
ransac_threshold_px: 0.6
ransac_seed: 0
min_dots: 8              # fewer dots -> unknown
gap_max_mm: 3.0          # camera ray and laser ray must pass within this of each other
# sector analysis (see pipescan/detect/sectors.py)
tol_mm: 0.3
far_mm: 1.0
near_mm: 0.5
obstacle_mm: 3.0
min_run_deg: 5.0
min_run_beams: 2         # ... and this many beams: one lost or stray dot (a glint on polished steel) is not a feature
lone_beam_factor: 1.5    # the same for one dot (with min_run_beams 2 it applies only where one beam is a run)
crack_max_width_deg: 30.0
crack_missing_frac: 0.5
min_valid_frac: 0.25
min_valid_beams: 8
min_ok_frac: 0.35
max_runs_few_ok: 3       # ... unless the deviating beams form at most this many runs (bend, cross)
max_isolated_frac: 0.15
bend_opposite_deg: 60.0
diameter_change_mm: 2.0
cap_diameter_frac: 0.6
ovality_threshold: 0.02
smooth_rms_mm: 0.3
ovality_max_shift_mm: 1.0
nominal_diameter_mm: null
noise_k: 4.0
# pipe-pose fit (pipescan/detect/sectors.py fit_pipe_pose): judge the wall against a cylinder fitted
# to the wall points, so that a robot off the axis or tilted still reads a straight pipe
pose_fit: true
pose_gate_mm: 0.6          # a point within this of the fitted bore (and within 2 tol_mm) is an inlier
pose_init_gate_mm: 8.0     # the starting circle uses points within this of their median radius
pose_huber_mm: 0.2         # Huber scale of the robust weights (at least tol_mm / 2)
pose_noise_mm: 0.05        # wall-point noise assumed for the tilt prior and its standard error (calibrate raises it to the measured)
pose_tilt_prior_deg: 3.0   # Gaussian prior on the tilt (it is weakly observable from one ring)
pose_min_inlier_frac: 0.5  # fewer beams on the fitted bore -> fall back to the robot axis
pose_max_gap_deg: 200.0    # ... or a wider gap between inliers around the ring
pose_max_offset_mm: 15.0   # ... or a larger offset
pose_max_tilt_deg: 4.0     # ... or a larger tilt (then the circle at the station, tilt taken as 0)
pose_iterations: 3         # Gauss-Newton steps of the tilted cylinder (after 3 of the circle)
pose_tilt_k: 3.0           # keep the fitted tilt only when it is this many standard errors from 0 (else tilt 0)
pose_min_gain_frac: 0.1    # the fitted pipe replaces the robot axis when it puts this fraction of the beams more on the wall
pose_fit_tilt: false        # fit the tilt too (second order): off, rendered frames gave false tilts of 1-4 deg (benchmarks/accuracy_robustness.py)
