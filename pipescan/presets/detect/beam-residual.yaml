# beam-residual: ToF ring detector using the beam geometry (pipescan/detect/beam_residual.py).
# All residual thresholds are radial wall displacements in mm: (range - t0) * sin(tilt).
# calibrate(frames) on a straight pipe raises them to noise_k x the measured scatter (never lower).
status_classes:          # ToF status code -> valid | missing | short | ignore
  valid: valid
  signal_fail: missing   # nothing came back: opening or crack
  out_of_range: missing
  wrap_around: missing   # target beyond the ambiguity distance: far
  below_min_range: short # something closer than the sensor can range: obstacle
  sigma_fail: ignore
  merged_target: ignore
tol_mm: 0.3              # |residual| <= tol: the beam sees the straight wall
far_mm: 1.0              # residual > far: the wall is missing or further (opening)
near_mm: 0.5             # residual < -near: something is nearer (dent or obstacle)
obstacle_mm: 3.0         # a near run at least this deep is an obstacle, else a dent (diameter_change)
min_run_deg: 5.0         # runs narrower than this are noise (>= 1 beam always)
min_run_beams: 1         # ... and of fewer beams (1: an 8-beam ring still sees a crack that one beam falls in)
lone_beam_factor: 1.5    # a run of one beam with a valid range counts only this far past far_mm / near_mm (noise; a missing return still counts)
crack_max_width_deg: 30.0   # a far run no wider than this, mostly missing returns, is a crack
crack_missing_frac: 0.5
min_valid_frac: 0.25     # fewer valid beams than this fraction -> unknown
min_valid_beams: 4
min_ok_frac: 0.35        # fewer beams on a common wall -> unknown (garbage, misalignment)
max_runs_few_ok: 3       # ... unless the deviating beams form at most this many runs (bend, cross)
max_isolated_frac: 0.15  # more isolated deviating beams -> unknown (incoherent)
bend_opposite_deg: 60.0  # a near run within this of the opening's antipode makes it a bend
diameter_change_mm: 2.0  # |D - D_nominal| above this with no local runs -> diameter_change
cap_diameter_frac: 0.6   # D below this fraction of nominal reads as a closed end (obstacle)
nominal_diameter_mm: null   # set by calibrate() or by hand; null disables diameter_change
noise_k: 4.0
no_return_atol_m: 1.0e-9
range_offset_mm: 0.0     # the sensor's range bias, mm: ranges are read as range - offset (calibrate(frames, reference_diameter_mm=D) measures it)
footprint_model: true    # take out the wide beam's footprint bias at the fitted pose (pipescan/detect/footprint.py; frames that name their ToF preset)
footprint_wall: lambertian   # the wall's BRDF in that model: lambertian, or the pipe's material (materials/*.yaml, e.g. polished_steel: its glossy lobe weights the footprint)
ovality_threshold: 0.02  # (Dmax - Dmin)/Dnom of a smooth whole-ring profile above this -> diameter_change
smooth_rms_mm: 0.3       # ... if the 2-theta Fourier fit leaves at most this rms
ovality_max_shift_mm: 1.0   # ... and the profile is not shifted (a shift is a bend or a decentred robot)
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
pose_fit_tilt: false        # fit the tilt too (second order): off, rendered VL53L4CD frames (1 mm range steps) gave false tilts of 1-3 deg
