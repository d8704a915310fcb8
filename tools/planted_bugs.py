#!/usr/bin/env python
"""Planted-bug check (issue 9): each bug the issue lists, planted in a private worktree, must be
caught by the named tests.

Each catalogue entry is one minimal, plausible edit of the current code (``old`` -> ``new``, the
``old`` snippet must match exactly once in ``file``) and the pytest node ids that must fail with it.

    .venv/bin/python tools/planted_bugs.py --list
    .venv/bin/python tools/planted_bugs.py run [--only ID,ID] [--timeout S]
    .venv/bin/python tools/planted_bugs.py report      # rewrite report.md from report.json

``run`` makes a detached git worktree of HEAD (``/tmp/planted-wt`` by default), first checks that
every named test passes there unmodified (an entry whose tests fail on HEAD is ``invalid``), then per
entry: resets the worktree, applies the edit, runs only that entry's tests with
``PYTHONPATH=<worktree>`` and this interpreter, and records

    caught   the tests failed with the bug planted
    MISSED   the tests passed with the bug planted
    broken   the ``old`` snippet is not found exactly once (the code changed: update the entry)
    invalid  the named tests do not pass on unmodified HEAD
    error    the tests errored (import, collection, fixture) with the bug planted: no catch
    timeout  the tests ran past the per-entry limit (counted as neither)

and writes ``out/planted_bugs/report.md`` (+ ``report.json``). The working tree of the repository
itself is never touched.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "out" / "planted_bugs"


@dataclass(frozen=True)
class Bug:
    id: str
    issue: str  # the issue's wording
    file: str
    old: str
    new: str
    tests: tuple[str, ...]
    note: str = ""


@dataclass(frozen=True)
class NotApplicable:
    id: str
    issue: str
    reason: str


T_PHYS = "tests/test_tof_physics.py"
T_FW = "tests/test_tof_firmware.py"
T_WF = "tests/test_tof_waveform.py"
T_RP = "tests/test_ring_pipeline.py"
T_PB = "tests/test_planted_bugs.py"

CATALOGUE: list[Bug] = [
    # ---------------------------------------------------------------- ToF returns
    Bug(
        "tof-shadow-ray",
        "ToF returns: the shadow ray (occlusion) removed",
        "pipescan/tof/returns.py",
        "        conn &= ~scene.ray_test(si.spawn_ray_to(rx), conn)\n",
        "",
        (f"{T_PHYS}::test_shadow_ray_occludes_the_receiver",),
    ),
    Bug(
        "tof-bsdf-weight",
        "ToF returns: the BSDF sample weight of multi-bounce paths dropped",
        "pipescan/tof/returns.py",
        "                thr = thr * bw[self.channel]\n",
        "                thr = thr * (bw[self.channel] > 0)\n",
        (f"{T_WF}::test_mirror_two_bounce_matches_analytic", f"{T_WF}::test_two_bounce_peaks_and_relative_heights"),
    ),
    Bug(
        "tof-wrap-never-recorded",
        "ToF returns: wrap-around never recorded",
        "pipescan/tof/returns.py",
        'raw["fine_alias"] = np.array(out[3].numpy(), dtype=np.float32) if self.wrap else None',
        'raw["fine_alias"] = None',
        (f"{T_PHYS}::test_wrap_folds_returns_beyond_the_span_and_flags_them",),
    ),
    Bug(
        "tof-photon-budget-x1.3",
        "ToF returns: the emitted photon budget x1.3",
        "pipescan/tof/waveform.py",
        "        o.mean_power_W\n        * o.integration_time_s\n",
        "        1.3 * o.mean_power_W\n        * o.integration_time_s\n",
        ("tests/test_mutants_waveform.py::test_photons_emitted_by_hand", f"{T_PHYS}::test_photon_budget_and_ambient_end_to_end"),
    ),
    Bug(
        "tof-ambient-x2",
        "ToF returns: ambient x2",
        "pipescan/tof/waveform.py",
        "        (wf.ambient_rate_cps + wf.dark_count_rate_cps)\n        * o.integration_time_s\n",
        "        (2 * wf.ambient_rate_cps + wf.dark_count_rate_cps)\n        * o.integration_time_s\n",
        ("tests/test_mutants_waveform.py::test_ambient_per_bin_by_hand", f"{T_PHYS}::test_photon_budget_and_ambient_end_to_end"),
    ),
    Bug(
        "tof-beam-profile-0.5",
        "ToF returns: the Gaussian beam profile exp(-2 th^2/th_half^2) changed to exp(-0.5 th^2/th_half^2)",
        "pipescan/tof/beam.py",
        "w = np.exp(-2.0 * (theta / div) ** 2)",
        "w = np.exp(-0.5 * (theta / div) ** 2)",
        (f"{T_PHYS}::test_gaussian_beam_weights_by_hand",),
    ),
    # ---------------------------------------------------------------- ToF firmware
    Bug(
        "fw-unit-scale-not-applied",
        "ToF firmware: the per-unit scale error never applied",
        "pipescan/tof/firmware.py",
        "    r = _quantise(r * (1 + scale) + offset, fw.range_resolution_m)\n",
        "    r = _quantise(r + offset, fw.range_resolution_m)\n",
        (f"{T_FW}::test_unit_scale_and_offset_are_applied",),
    ),
    Bug(
        "fw-no-range-rounding",
        "ToF firmware: range rounding to range_resolution_m removed",
        "pipescan/tof/firmware.py",
        "    return np.round(r / res) * res if res > 0 else r\n",
        "    return r\n",
        (f"{T_FW}::test_range_rounded_to_resolution",),
    ),
    Bug(
        "fw-ambient-rate-rep-rate",
        "ToF firmware: the reported ambient rate off by the repetition rate (about 1e8)",
        "pipescan/tof/firmware.py",
        "    ambient = a / (wf.bin_width_s * op.rep_rate_hz * t_int) * fw.signal_scale\n",
        "    ambient = a / (wf.bin_width_s * t_int) * fw.signal_scale\n",
        (f"{T_FW}::test_reported_ambient_is_a_rate",),
    ),
    Bug(
        "fw-signal-window-1-sigma",
        "ToF firmware: the signal window +-1 sigma instead of +-2 sigma",
        "pipescan/tof/firmware.py",
        "    W = max(1, math.ceil(2 * sigma_bins))  # signal window half-width, bins\n",
        "    W = max(1, math.ceil(1 * sigma_bins))  # signal window half-width, bins\n",
        (f"{T_FW}::test_signal_is_the_counts_within_two_pulse_sigmas",),
    ),
    Bug(
        "fw-threshold-sqrt2",
        "ToF firmware: the detection threshold x sqrt(2)",
        "pipescan/tof/firmware.py",
        "    thr = fw.threshold_sigma * np.sqrt(\n",
        "    thr = fw.threshold_sigma * math.sqrt(2) * np.sqrt(\n",
        (f"{T_FW}::test_detection_threshold_is_five_filtered_noise_sigmas",),
    ),
    Bug(
        "fw-merged-reference-window",
        "ToF firmware: the merged-target reference window wrong",
        "pipescan/tof/firmware.py",
        "    ref_width = _pulse_width_in_window(sb, Wm)  # one pulse, same window\n",
        "    ref_width = _pulse_width_in_window(sb, W)  # one pulse, same window\n",
        (f"{T_FW}::test_merged_target_near_the_width_threshold",),
    ),
    Bug(
        "fw-wrap-threshold-0.99",
        "ToF firmware: the wrap threshold 0.99 instead of 0.5",
        "pipescan/tof/firmware.py",
        "(amix > 0.5 * tot)",
        "(amix > 0.99 * tot)",
        (f"{T_FW}::test_wrap_around_when_most_of_the_peak_is_aliased",),
    ),
    # ---------------------------------------------------------------- camera sensor
    Bug(
        "sensor-analog-gain-dropped",
        "Camera sensor: the analog gain dropped from DN (webcam_lowlight runs at x4)",
        "pipescan/camera/sensor.py",
        "    level = config.total_gain_dn_per_e * electrons + config.black_level_dn\n",
        "    level = config.gain_dn_per_e * electrons + config.black_level_dn\n",
        ("tests/test_sensor.py::test_webcam_dn_follows_the_hand_emva_chain_with_analog_gain_4",),
    ),
    Bug(
        "laser-intensity-minus-1.5pc",
        "Camera: a -1.5 % laser intensity error (the flux test allows 2 %; the docs claim 1e-4)",
        "pipescan/camera/lasers.py",
        "        return self.powers_W(n) / self.solid_angle_sr\n",
        "        return 0.985 * self.powers_W(n) / self.solid_angle_sr\n",
        ("tests/test_mutants_lasers.py::test_laser_intensity_by_hand",),
    ),
    # ---------------------------------------------------------------- scene
    Bug(
        "scene-crack-orientation-swapped",
        "Scene: crack orientation swapped (axial <-> circumferential)",
        "pipescan/scene/spec.py",
        'o = 0.0 if o == "axial" else 90.0',
        'o = 90.0 if o == "axial" else 0.0',
        ("tests/test_scene_features.py::test_axial_crack_footprint_is_40_mm_along_the_axis_and_2_mm_across",),
    ),
    Bug(
        "raycast-crack-box-swapped",
        "Scene: the ray caster's crack box with length and width swapped",
        "pipescan/raycast.py",
        "(np.abs(rel @ e1) <= half[0] + pad) & (np.abs(rel @ e2) <= half[1] + pad)",
        "(np.abs(rel @ e1) <= half[1] + pad) & (np.abs(rel @ e2) <= half[0] + pad)",
        ("tests/test_mutants_raycast.py::test_in_any_box_by_hand",),
    ),
    Bug(
        "scene-ovality-angle-sign",
        "Scene: the ovality angle's sign",
        "pipescan/scene/mesh.py",
        '            d = theta[None, :] - q["angle"]\n',
        '            d = theta[None, :] + q["angle"]\n',
        ("tests/test_mutants_mesh.py::test_radius_profile_ovality_by_hand",),
    ),
    Bug(
        "scene-dent-width-doubled",
        "Scene: the dent width doubled",
        "pipescan/scene/mesh.py",
        '            hw = q["width"] / 2\n',
        '            hw = q["width"]\n',
        ("tests/test_mutants_mesh.py::test_radius_profile_dent_by_hand",),
    ),
    Bug(
        "scene-box-axes-swapped",
        "Scene: box obstacle axes swapped",
        "pipescan/scene/mesh.py",
        "        return box.transform(_frame_matrix(centre, f.t, -tang, radial))\n",
        "        return box.transform(_frame_matrix(centre, -tang, f.t, radial))\n",
        ("tests/test_mutants_mesh.py::test_box_obstacle_by_hand",),
    ),
    Bug(
        "scene-sphere-8-facets",
        "Scene: a sphere obstacle with 8 facets whatever the tolerance",
        "pipescan/scene/mesh.py",
        "        return m3.Manifold.sphere(size[0] / 2, n).translate(tuple(centre))\n",
        "        return m3.Manifold.sphere(size[0] / 2, 8).translate(tuple(centre))\n",
        ("tests/test_mutants_mesh.py::test_sphere_obstacle_by_hand",),
    ),
    # ---------------------------------------------------------------- ring detector
    Bug(
        "ring-offset-rejection-removed",
        "ring: the offset rejection removed",
        "pipescan/detect/ring.py",
        "        found[fi[~(off <= cfg.max_offset_px)]] = False\n",
        "",
        (f"{T_RP}::test_dots_off_their_laser_line_are_rejected",),
    ),
    Bug(
        "ring-contrast-filter-removed",
        "ring: the contrast filter removed",
        "pipescan/detect/ring.py",
        "            found &= con >= mrc * _median(con[found])\n",
        "            pass\n",
        (f"{T_RP}::test_glow_where_the_dots_are_hidden_is_not_a_dot",),
    ),
    Bug(
        "ring-gap-check-removed",
        "ring: the gap check removed",
        "pipescan/detect/ring.py",
        "        ok = (gap <= cfg.gap_max_mm * 1e-3) & (t > 0) & (s > 0) & np.isfinite(t)\n",
        "        ok = (t > 0) & (s > 0) & np.isfinite(t)\n",
        (f"{T_RP}::test_wall_points_lie_on_the_laser_rays_and_the_gap_is_checked",),
    ),
    Bug(
        "ring-gauss-newton-removed",
        "ring: the Gauss-Newton refinement removed",
        "pipescan/detect/ring.py",
        "    for _ in range(iters):\n        d = P - np.array([[cx], [cy]])\n",
        "    for _ in range(0):\n        d = P - np.array([[cx], [cy]])\n",
        ("tests/test_mutants_ring.py::test_kasa_is_biased_on_an_arc_and_gauss_newton_removes_it",),
    ),
    Bug(
        "ring-centroid-weights-raw",
        "ring: the threshold-subtracted centroid weights (raw values above threshold instead)",
        "pipescan/detect/ring.py",
        "        wt = v_sl[n_ring:] - T.take(ew, mode=\"wrap\")\n",
        "        wt = np.where(v_sl[n_ring:] > T.take(ew, mode=\"wrap\"), v_sl[n_ring:], 0.0)\n",
        (f"{T_RP}::test_clean_isolated_dots_are_centred_on_their_truth",),
    ),
    Bug(
        "ring-wall-point-camera-ray",
        "ring: the wall point on the laser ray (taken on the camera ray instead)",
        "pipescan/detect/ring.py",
        "    return s, t, P2, np.linalg.norm(P2 - P1, axis=1)\n",
        "    return s, t, P1, np.linalg.norm(P2 - P1, axis=1)\n",
        (f"{T_RP}::test_wall_points_lie_on_the_laser_rays_and_the_gap_is_checked",),
    ),
    Bug(
        "ring-dent-depth-zero",
        "ring: dent_depth_mm (never computed: always 0)",
        "pipescan/detect/ring.py",
        '            "dent_depth_mm": float(max(0.0, r_ref - rad.min())),\n',
        '            "dent_depth_mm": 0.0,\n',
        (f"{T_RP}::test_dent_depth_is_the_deepest_inward_deviation",),
    ),
    # ---------------------------------------------------------------- claims without a test (the ones that are code)
    Bug(
        "claim-scalar-fallback-warning",
        "Claims without a test: the scalar fallback warning (demoted to a debug message)",
        "pipescan/backend.py",
        "            log.warning(\n                \"pipescan: falling back",
        "            log.debug(\n                \"pipescan: falling back",
        ("tests/test_backend.py::test_scalar_fallback_warns_how_to_get_a_faster_variant",),
    ),
    Bug(
        "claim-feature-start-end",
        "Claims without a test: feature start and end for kinds other than tee and elbow (a coupling's end at its start)",
        "pipescan/scene/layout.py",
        'feats.append(FeatureGT("coupling", seg.index, s, s + L,',
        'feats.append(FeatureGT("coupling", seg.index, s, s,',
        ("tests/test_scene_features.py::test_feature_start_and_end_of_every_kind",),
    ),
    Bug(
        "claim-crosstalk-totals",
        "Claims without a test: crosstalk totals (docs: 2e-7; test was 2e-4): the crosstalk light 1e-5 too bright",
        "pipescan/tof/returns.py",
        "                    scene, ctx, si, bsdf, rx_j, rxa_j, thr, has\n",
        "                    scene, ctx, si, bsdf, rx_j, rxa_j, thr * 1.00001, has\n",
        ("tests/test_tof_crosstalk.py::test_crosstalk_power_matches_radar_equation",),
    ),
    Bug(
        "camera-film-box",
        "Camera: the film's filter back to a box (the lens PSF no longer splatted: sub-pixel dots locked to pixel centres)",
        "pipescan/camera/optics.py",
        '    return {"type": "gaussian", "stddev": float(np.sqrt(cam.psf_sigma_px**2 + 1.0 / 12.0))}\n',
        '    return {"type": "box"}\n',
        ("tests/test_camera_direct.py::test_direct_centroids_match_projected_hits",),
    ),
    Bug(
        "ring-bayer-fit-dropped",
        "ring: the Bayer spot fit computed and not used (centroids pulled toward the red sites)",
        "pipescan/detect/ring.py",
        "            uv[fi] = fit + (x0, y0)\n",
        "            uv[fi] = uv[fi] + 0 * fit\n",
        ("tests/test_ring_dots.py::test_ring_fits_the_dots_of_a_bayer_frame",),
    ),
    Bug(
        "claim-dot-centroid-0.05px",
        "Claims without a test: dot centroids (docs: < 0.05 px; test was < 0.1 px): every centroid 0.05 px off in u",
        "pipescan/detect/ring.py",
        "        uv[fi, 0] = ux\n",
        "        uv[fi, 0] = ux + 0.05\n",
        (f"{T_RP}::test_clean_isolated_dots_are_centred_on_their_truth",),
    ),
    Bug(
        "footprint-lambert-cosine-dropped",
        "ToF footprint model: the wall's Lambertian cosine left out of the return weights",
        "pipescan/detect/footprint.py",
        "        W = self.w * cos_o * np.where(cos_rx >= self.cos_fov, cos_rx, 0.0) / L2**2\n",
        "        W = self.w * np.where(cos_rx >= self.cos_fov, cos_rx, 0.0) / L2**2\n",
        ("tests/test_footprint.py::test_model_equals_the_simulators_noise_free_reading",),
    ),
    Bug(
        "footprint-centred-only",
        "beam-residual: the footprint bias of a centred robot only (the fitted pose's never applied)",
        "pipescan/detect/beam_residual.py",
        "        db = fp.bias_m(pose[\"point_m\"], pose[\"direction\"], pose[\"radius_m\"]) - f[\"footprint_bias_m\"]\n",
        "        db = 0.0 * f[\"footprint_bias_m\"]\n",
        ("tests/test_footprint.py::test_the_detector_fits_the_tilt_through_the_footprint",),
    ),
    Bug(
        "dots-tail-masks-dot",
        "ring: a neighbour's tail may mask a dot (one pass of neighbour_tails)",
        "pipescan/detect/dots.py",
        "    for _ in range(2):\n        new = np.zeros(R.shape, bool)\n",
        "    for _ in range(1):\n        new = np.zeros(R.shape, bool)\n",
        ("tests/test_ring_dots.py::test_a_tail_masks_nothing",),
    ),
    Bug(
        "dots-continuity-median-only",
        "ring: the continuity reference is the running median only (no robust line where it misses every candidate)",
        "pipescan/detect/dots.py",
        "        if len(lost):\n",
        "        if False and len(lost):\n",
        ("tests/test_robustness_matrix.py::test_matrix_rendered_polished_two_cones_auto_exposure",),
    ),
    Bug(
        "dots-any-candidate-masks",
        "ring: any candidate of a neighbour's band may mask (not only its own dot)",
        "pipescan/detect/dots.py",
        "        valid &= ~neighbour_tails(R, ex, geo.phi_order, cones, tol_px, masters=masters)\n",
        "        valid &= ~neighbour_tails(R, ex, geo.phi_order, cones, tol_px)\n",
        ("tests/test_robustness_matrix.py::test_matrix_rendered_polished_two_cones_saturated_dots",),
    ),
    Bug(
        "auto-exposure-meters-brightest",
        "auto exposure: the meter reads the brightest pixel whatever auto_exposure_clip_frac says",
        "pipescan/camera/sensor.py",
        "    elif spots and clip_frac > 0:\n",
        "    elif spots and clip_frac > 1:\n",
        ("tests/test_auto_exposure.py::test_dot_metering_lets_a_few_glints_clip_and_exposes_the_rest",),
    ),
    Bug(
        "lone-beam-noise-is-a-feature",
        "sectors: a lone valid beam just past far_mm / near_mm is a feature again",
        "pipescan/detect/sectors.py",
        "                and r[\"max_dev_mm\"] < cfg.lone_beam_factor * (cfg.far_mm if r[\"kind\"] == \"far\" else cfg.near_mm)):\n",
        "                and r[\"max_dev_mm\"] < 0 * cfg.lone_beam_factor * (cfg.far_mm if r[\"kind\"] == \"far\" else cfg.near_mm)):\n",
        ("tests/test_two_cone_head.py::test_a_lone_noisy_beam_is_not_a_feature",),
    ),
    # ---------------------------------------------------------------- session of 2026-12-24
    Bug(
        "deblend-no-sharing",
        "ring deblend: a window pixel's weight not shared with the neighbour's spot model (the plain, pulled centroid)",
        "pipescan/detect/dots.py",
        "        w = wc * gs / np.maximum(gs + gn, 1e-300)\n",
        "        w = wc * gs / np.maximum(gs + 0 * gn, 1e-300)\n",
        ("tests/test_deblend.py::test_shared_centroids_recover_two_overlapping_spots",
         "tests/test_deblend.py::test_crowded_two_cone_frame_ranges_against_truth"),
    ),
    Bug(
        "deblend-same-cone",
        "ring deblend: neighbours on the same cone's circle shared too (their pull is across the band)",
        "pipescan/detect/dots.py",
        "        near &= c[:, None] != c[None, :]\n",
        "        near &= c[:, None] == c[:, None]\n",
        ("tests/test_deblend.py::test_only_crowded_dots_of_other_cones_move",),
    ),
    Bug(
        "centring-pitch-sign",
        "centring truth: the robot's pitch read with the wrong sign (nose up for nose down)",
        "pipescan/trajectory.py",
        "    pitch = math.asin(max(-1.0, min(1.0, -float(x @ f.u))))\n",
        "    pitch = math.asin(max(-1.0, min(1.0, float(x @ f.u))))\n",
        ("tests/test_centring.py::test_pose_in_pipe_signs_against_the_geometry",
         "tests/test_centring.py::test_evaluate_reports_centring_on_an_off_centre_tilted_run"),
    ),
    Bug(
        "jig-nominal-median",
        "beam-residual jig calibration: the nominal diameter from the frames' (undithered) median, not the jig's bore",
        "pipescan/detect/beam_residual.py",
        "            self.config = dataclasses.replace(self.config, nominal_diameter_mm=float(reference_diameter_mm))\n",
        "            pass\n",
        ("tests/test_detect_beam_residual.py::test_jig_bore_is_the_nominal",),
    ),
    Bug(
        "footprint-wall-ignored",
        "beam-residual footprint model: the wall's BRDF ignored (Lambertian weights whatever footprint_wall says)",
        "pipescan/detect/footprint.py",
        "            cos_o = self.wall.fcos(inward, -self.dirs, v)\n",
        "            cos_o = np.clip(np.einsum(\"ijk,ijk->ij\", inward, v), 0.0, None)\n",
        ("tests/test_robustness_matrix.py::test_matrix_rendered_polished_tof_glossy_footprint",),
    ),
    Bug(
        "glow-cache-cosine-weight",
        "glow cache: the cosine sampling's pdf (cos / pi) left out of the cache's weight",
        "pipescan/camera/glow_cache.py",
        "        beta = ratio * (math.pi / P)  # cosine sampling: pdf cos / pi\n",
        "        beta = ratio * (1.0 / P)  # cosine sampling: pdf cos / pi\n",
        ("tests/test_glow_cache.py::test_cache_keeps_the_mean",),
    ),
    Bug(
        "glow-cache-other-surface",
        "glow cache: a cache point on another surface (behind, turned) interpolated into a pixel",
        "pipescan/camera/glow_cache.py",
        "            w = np.where(ok, w, 0.0)\n",
        "            w = np.where(valid & self.valid[k], w, 0.0)\n",
        ("tests/test_glow_cache.py::test_lookup_refuses_a_cache_point_on_another_surface",),
    ),
    Bug(
        "glow-cache-diffuse-twice",
        "glow cache: the first vertex's path samples every lobe, so its diffuse glow counts twice",
        "pipescan/camera/direct.py",
        "            ctx = None if cache is None else cache.ctx_other\n",
        "            ctx = None\n",
        ("tests/test_glow_cache.py::test_cache_keeps_the_mean",),
    ),
    Bug(
        "glow-cache-no-radius",
        "glow cache: no validity radius (far-wall cache points a metre apart interpolated into one pixel)",
        "pipescan/camera/glow_cache.py",
        "                ok &= dist <= MAX_DIST_HARMONIC * self.harmonic[k]\n",
        "                ok &= dist >= 0.0\n",
        ("tests/test_glow_cache.py::test_cache_keeps_the_far_wall",),
    ),
    Bug(
        "ghost-mis-weight",
        "ghost spots: the ghost's path counted at full weight as well as the camera's (no MIS weight)",
        "pipescan/camera/direct.py",
        "                c *= _mis(p_ghost, p_cam, p_light)\n",
        "                c *= 1.0\n",
        ("tests/test_ghost_spots.py::test_ghosts_keep_the_mean",),
    ),
    Bug(
        "light-weight-camera",
        "light paths: the camera path's gather weighted against the ghost only, as if no light path made its paths",
        "pipescan/camera/direct.py",
        "                c *= _mis(p_cam, p_ghost, p_light)\n",
        "                c *= _mis(p_cam, p_ghost)\n",
        ("tests/test_light_paths.py::test_light_paths_keep_the_mean",),
    ),
    Bug(
        "light-weight-ghost",
        "light paths: the ghost spots weighted against the camera only, as if no light path made their paths",
        "pipescan/camera/direct.py",
        "                c *= _mis(p_ghost, p_cam, p_light)\n",
        "                c *= _mis(p_ghost, p_cam)\n",
        ("tests/test_light_paths.py::test_light_paths_keep_the_mean",),
    ),
    Bug(
        "light-weight-splat",
        "light paths: each splat at full weight (no MIS weight against the camera's strategies)",
        "pipescan/camera/light_paths.py",
        "            w3 = 1.0 / (1.0 + p1 + p2)\n",
        "            w3 = 1.0 + 0.0 * (p1 + p2)\n",
        ("tests/test_light_paths.py::test_light_paths_keep_the_mean",),
    ),
    Bug(
        "light-camera-density",
        "light paths: the pinhole's direction density without its 1 / cos^3 (the film's area taken as the solid angle)",
        "pipescan/camera/direct.py",
        "        return dr.select(inside, 1.0 / (4.0 * tx * ty * dr.maximum(c, 1e-12) ** 3), 0.0)\n",
        "        return dr.select(inside, 1.0 / (4.0 * tx * ty) + 0.0 * c, 0.0)\n",
        ("tests/test_light_paths.py::test_camera_density_is_the_films",),
    ),
    Bug(
        "converge-variance-of-one-pass",
        "converged renders: the noise of the mean taken as one pass's (the sample variance not divided by n)",
        "pipescan/camera/converge.py",
        "        ratios = noise_ratios(mean_r, stack.var(axis=0, ddof=1) / n, renderer, sens, regions)\n",
        "        ratios = noise_ratios(mean_r, stack.var(axis=0, ddof=1), renderer, sens, regions)\n",
        ("tests/test_converge.py::test_the_mean_of_the_passes_and_its_noise_estimate",),
    ),
    Bug(
        "converge-biased-variance",
        "converged renders: the biased sample variance (ddof 0: two passes look half as noisy)",
        "pipescan/camera/converge.py",
        "        ratios = noise_ratios(mean_r, stack.var(axis=0, ddof=1) / n, renderer, sens, regions)\n",
        "        ratios = noise_ratios(mean_r, stack.var(axis=0, ddof=0) / n, renderer, sens, regions)\n",
        ("tests/test_converge.py::test_the_mean_of_the_passes_and_its_noise_estimate",),
    ),
    Bug(
        "converge-dots-only",
        "converged renders: the stop looks at the dots alone (the background, slower on polished steel, is left noisy)",
        "pipescan/camera/converge.py",
        "        if ratios[\"dots\"][\"ratio\"] <= target and ratios[\"background\"][\"ratio\"] <= target:\n            break\n",
        "        if ratios[\"dots\"][\"ratio\"] <= target:\n            break\n",
        ("tests/test_render_noise.py::test_default_run_is_3x_below_the_sensor",),
    ),
    Bug(
        "converge-same-seed",
        "converged renders: every pass with the frame's own seed (identical passes: zero variance, stops at two)",
        "pipescan/camera/converge.py",
        "    return int(seed) if i == 0 else child_int(int(seed), \"pass\", int(i))\n",
        "    return int(seed) if i >= 0 else child_int(int(seed), \"pass\", int(i))\n",
        ("tests/test_converge.py::test_pass_seeds_are_the_frame_seed_then_distinct",
         "tests/test_render_noise.py::test_default_run_is_3x_below_the_sensor"),
    ),
]

NOT_APPLICABLE: list[NotApplicable] = [
    NotApplicable(
        "claims-without-a-test",
        "Claims without a test, the rest: 'frames where the camera left the pipe read unknown'",
        "an observation on rendered elbow frames (docs/detectors.md), not a code path of its own to "
        "plant a bug in; the other claims are planted above",
    ),
    NotApplicable(
        "vacuous-assertions",
        "Vacuous assertions (mi.load_dict(...) is not None, contact sheet wider than tall, ...)",
        "weak tests, not code bugs: nothing to plant in pipescan/",
    ),
]


def by_id() -> dict[str, Bug]:
    ids = [b.id for b in CATALOGUE]
    assert len(ids) == len(set(ids)), "duplicate ids"
    return {b.id: b for b in CATALOGUE}


def _git(*args, cwd=ROOT, check=True) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=check, capture_output=True, text=True).stdout.strip()


def code_key(bug: Bug, commit: str) -> str:
    """What a result depends on: the pipescan/ tree, the named test files and conftest."""
    files = sorted({n.split("::")[0] for n in bug.tests} | {"tests/conftest.py", "tests/helpers.py"})
    return " ".join(_git("rev-parse", f"{commit}:{f}", check=False) for f in ["pipescan", *files])


def make_worktree(wt: Path) -> str:
    head = _git("rev-parse", "HEAD")
    if wt.exists():
        _git("worktree", "remove", "--force", str(wt), check=False)
        if wt.exists():
            subprocess.run(["rm", "-rf", str(wt)], check=True)
        _git("worktree", "prune")
    _git("worktree", "add", "--detach", str(wt), head)
    return head


def reset(wt: Path) -> None:
    _git("checkout", "--", ".", cwd=wt)


def apply(bug: Bug, wt: Path) -> bool:
    p = wt / bug.file
    src = p.read_text()
    if src.count(bug.old) != 1:
        return False
    p.write_text(src.replace(bug.old, bug.new))
    return True


def run_tests(nodes, wt: Path, timeout: float) -> tuple[str, float, str]:
    """('pass' | 'fail' | 'timeout', seconds, tail of the output)."""
    env = dict(os.environ, PYTHONPATH=str(wt), PYTHONDONTWRITEBYTECODE="1")
    cmd = ["nice", "-n", "10", sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *nodes]
    t0 = time.time()
    try:
        r = subprocess.run(cmd, cwd=wt, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.time() - t0, ""
    lines = (r.stdout + r.stderr).strip().splitlines()
    summary = lines[-1] if lines else ""
    failed = [ln for ln in lines if ln.startswith(("FAILED ", "ERROR "))]
    detail = "\n".join(failed[:3] + [summary])
    if r.returncode == 0:
        return "pass", time.time() - t0, detail
    # a test that failed an assertion catches the bug; an error (import, collection, fixture)
    # means the planted edit broke something else, which is no catch
    return ("fail" if " failed" in summary else "error"), time.time() - t0, detail


def run(ids, wt: Path, timeout: float) -> list[dict]:
    bugs = by_id()
    sel = [bugs[i] for i in ids] if ids else list(CATALOGUE)
    head = make_worktree(wt)
    print(f"worktree {wt} at {head[:10]}", flush=True)
    rows = []
    try:
        for b in sel:
            reset(wt)
            row = {"id": b.id, "issue": b.issue, "file": b.file, "tests": list(b.tests),
                   "code": code_key(b, head), "commit": head}
            base, tb, tail = run_tests(b.tests, wt, timeout)
            row["baseline_s"] = round(tb, 1)
            if base != "pass":
                row.update(result="timeout" if base == "timeout" else "invalid", detail="on HEAD: " + tail)
            elif not apply(b, wt):
                row.update(result="broken", detail="old snippet not found exactly once")
            else:
                res, ts, tail = run_tests(b.tests, wt, timeout)
                row["bug_s"] = round(ts, 1)
                row.update(result={"fail": "caught", "pass": "MISSED", "timeout": "timeout", "error": "error"}[res],
                           detail=tail)
            print(f"{row['result']:8s} {b.id}  ({row.get('baseline_s')} s + {row.get('bug_s', 0)} s)", flush=True)
            rows.append(row)
    finally:
        reset(wt)
    write_report(rows, head)
    return rows


def _first_failure(r) -> str:
    """The first FAILED line's test and message, short, for the table."""
    if r["result"] != "caught":
        return ""
    ln = next((x for x in r.get("detail", "").splitlines() if x.startswith("FAILED ")), "")
    ln = ln[len("FAILED "):].split("::", 1)[-1]
    ln = ln if len(ln) <= 110 else ln[:107] + "..."
    return ln.replace("|", "\\|").replace("`", "'")


def write_report(rows, head) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    prev = {}
    pj = OUT / "report.json"
    if pj.exists():  # keep the entries not rerun this time
        try:
            old = json.loads(pj.read_text())
            cat = by_id()
            # keep a row from an earlier commit while the code and tests it ran on are unchanged
            prev = {r["id"]: r for r in old["rows"]
                    if r["id"] in cat and r.get("code") == code_key(cat[r["id"]], head)}
        except Exception:
            prev = {}
    prev.update({r["id"]: r for r in rows})
    order = [b.id for b in CATALOGUE]
    allrows = [prev[i] for i in order if i in prev]
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    pj.write_text(json.dumps({"commit": head, "date": now, "rows": allrows}, indent=1))
    counts = {}
    for r in allrows:
        counts[r["result"]] = counts.get(r["result"], 0) + 1
    lines = [
        "# Planted-bug check",
        "",
        f"Commit `{head[:10]}`, {now}. Command: `.venv/bin/python tools/planted_bugs.py run`.",
        "",
        "Counts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f"; not applicable {len(NOT_APPLICABLE)}.",
        "",
        "| id | bug (issue 9) | file | test(s) that must catch it | result | how it failed | commit |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in allrows:
        t = "<br>".join(f"`{x}`" for x in r["tests"])
        lines.append(f"| {r['id']} | {r['issue']} | `{r['file']}` | {t} | {r['result']} | {_first_failure(r)} | `{r.get('commit', head)[:10]}` |")
    for n in NOT_APPLICABLE:
        lines.append(f"| {n.id} | {n.issue} | - | - | not applicable: {n.reason} | | |")
    (OUT / "report.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT / 'report.md'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mode", nargs="?", default="run", choices=["run", "list", "report"],
                    help="run: plant and test; list: the catalogue; report: rewrite report.md from report.json")
    ap.add_argument("--list", action="store_true", help="print the catalogue")
    ap.add_argument("--only", default="", help="comma-separated ids")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per test run")
    ap.add_argument("--worktree", default="/tmp/planted-wt")
    a = ap.parse_args(argv)
    if a.list or a.mode == "list":
        for b in CATALOGUE:
            print(f"{b.id:34s} {b.file:28s} {' '.join(b.tests)}")
            print(f"{'':34s} {b.issue}")
        for n in NOT_APPLICABLE:
            print(f"{n.id:34s} not applicable: {n.reason}")
        return 0
    if a.mode == "report":
        d = json.loads((OUT / "report.json").read_text())
        write_report(d["rows"], d["commit"])
        return 0
    ids = [i for i in a.only.split(",") if i]
    unknown = set(ids) - set(by_id())
    if unknown:
        ap.error(f"unknown ids: {sorted(unknown)}")
    rows = run(ids, Path(a.worktree), a.timeout)
    return 1 if any(r["result"] != "caught" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
