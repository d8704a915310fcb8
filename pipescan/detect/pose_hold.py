"""Hold the robot's pose in the pipe from straight frames through features.

One frame cannot always tell a feature from a decentred robot: a tee opening on one side and a
robot moved away from that side both put the wall farther on that side, and the single-frame rule
then prefers a bend (a centred robot is its prior; ``docs/detectors.md``, "pose fit"). The robot's
pose in the pipe, though, changes slowly: it is held by its wheels, and changes at a reducer or a
joint, not between two frames a few millimetres apart. So a sequence is judged like this:

1. each frame is first judged on its own (the pose fitted to that frame);
2. a frame that reads ``straight`` with a fitted pose becomes the *held* pose (its axis in the
   robot frame, :func:`pipescan.detect.sectors.held_axis`) and is kept as it is;
3. a frame that reads a tee or a bend (``AMBIGUOUS``: what a decentred robot is confused with),
   within ``hold_m`` of path after the last held pose, is judged again against the held pipe (its
   axis, and its bore where fewer than 90 % of the beams agree with a refitted one:
   :func:`pipescan.detect.sectors.fit_pipe_pose`), and that judgement is the result.
   Its ``details`` record ``pose_held_from_s_m`` and the single-frame label (``free_label``).
   Other labels (a diameter change, a crack, an obstacle, unknown) stand as judged: an offset does
   not imitate them, and a reducer changes the bore the held pipe assumes.

Averaging (``average_m`` > 0, off by default). A straight frame's pose is then the mean of the
poses fitted on the straight frames within ``average_m`` of path behind it, up to and including
it (a run of straight frames since the last feature: a feature clears the run, since the pose may
change there). The robot's pose changes slowly, while each frame's fit carries the sensor's noise:
a VL53L4CD ring on a two-cone head measures the tilt to about 0.2-0.3 degrees a frame, and the
mean of k frames to that over sqrt(k). The frame's own fit stays in ``details['pose_frame']``, and
``details['pose_averaged']`` gives the frames and the path the mean spans; the held pose is the mean.

Only detectors whose ``detect`` takes ``axis`` (``ring``, ``beam-residual``) hold a pose; a
detector made of such parts (``fusion``: its ``parts()``) holds each part's pose on its own and
combines the held detections; the others pass through unchanged. ``hold_m`` bounds how stale a pose may be: 1 m of path by default,
longer than a tee or a 90 degree elbow of the study's sizes (about 0.3 m with the ring's look-ahead)
and short enough that a pose from before a reducer or a long feature run is not used far beyond it.
"""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np

from .sectors import held_axis, robot_pose_from_axis

HOLD_M = 1.0
AMBIGUOUS = ("t_junction", "bend_left", "bend_right", "bend_up", "bend_down")


def holds_pose(detector) -> bool:
    """Whether ``detector.detect`` accepts a held ``axis``."""
    try:
        return "axis" in inspect.signature(detector.detect).parameters
    except (TypeError, ValueError):
        return False


class PoseHold:
    """Judge frames in path order, holding the pose of the last straight frame through features.

    >>> hold = PoseHold(detector)               # doctest: +SKIP
    >>> dets = [hold.detect(f, s) for f, s in zip(frames, s_m)]   # doctest: +SKIP
    """

    def __init__(self, detector, hold_m: float = HOLD_M, average_m: float = 0.0):
        from ..errors import ConfigError

        if not hold_m >= 0:
            raise ConfigError("PoseHold", "hold_m", hold_m, "a path length >= 0 in metres")
        if not (isinstance(average_m, (int, float)) and 0 <= average_m <= hold_m):
            raise ConfigError("PoseHold", "average_m", average_m, f"a path length in metres, 0 (off) to hold_m ({hold_m:g})")
        self.detector, self.hold_m, self.average_m = detector, float(hold_m), float(average_m)
        self.enabled = holds_pose(detector)
        # a detector of parts (fusion) holds each part's pose: its camera and ToF axes are its own
        self.parts = None
        if not self.enabled and callable(getattr(detector, "parts", None)):
            self.parts = {k: PoseHold(d, hold_m, average_m) for k, d in detector.parts().items()}
            self.enabled = any(p.enabled for p in self.parts.values())
        self.reset()

    def reset(self) -> None:
        """Forget the held pose (a new run)."""
        self.axis, self.axis_s_m = None, None
        self.run = []  # (s_m, axis) of the straight frames since the last feature
        for p in (self.parts or {}).values():
            p.reset()

    def detect(self, frame, s_m: float | None = None):
        if self.parts is not None:
            return self.detector.detect(frame, part_detect=lambda key, f: self.parts[key].detect(f, s_m))
        det = self.detector.detect(frame)
        if not self.enabled:
            return det
        if det.label == "straight":
            axis = held_axis(det) or _axis_from_offset(det)
            if axis is not None:
                if self.average_m > 0:
                    det, axis = self._averaged(det, axis, s_m)
                self.axis, self.axis_s_m = axis, s_m
            return det
        self.run = []
        if det.label not in AMBIGUOUS or self.axis is None or not self._fresh(s_m):
            return det
        held = self.detector.detect(frame, axis=self.axis)
        details = dict(held.details or {}, pose_held_from_s_m=self.axis_s_m, free_label=det.label)
        return dataclasses.replace(held, details=details)

    def _averaged(self, det, axis, s_m):
        """The detection with its pose replaced by the mean over the straight run within
        ``average_m`` behind it, and that mean axis."""
        if s_m is None or (self.run and not s_m >= self.run[-1][0]):
            self.run = []  # no path position, or a new pass: nothing to average with
        self.run = [(s, a) for s, a in self.run if s_m is not None and s_m - s <= self.average_m + 1e-9]  # (float steps)
        self.run.append((s_m, axis))
        # the axis as (cy, cz) where it crosses the ring plane and its slopes (ay, az) along x
        P = []
        for _, (q, a, r) in self.run:
            a = np.asarray(a, float) / a[0]
            q = np.asarray(q, float) - a * q[0]
            P.append((q[1], q[2], a[1], a[2], np.nan if r is None else r))
        cy, cz, ay, az, r = np.mean(P, axis=0)
        q, a = np.array([0.0, cy, cz]), np.array([1.0, ay, az]) / np.sqrt(1.0 + ay * ay + az * az)
        off, tilt = robot_pose_from_axis(q, a)
        details = dict(det.details or {}, pose_frame={"offset_mm": det.axis_offset_mm, "tilt_deg": det.axis_tilt_deg},
                       pose_averaged={"frames": len(self.run), "over_m": (s_m - self.run[0][0]) if s_m is not None else 0.0})
        det = dataclasses.replace(det, axis_offset_mm=(1e3 * off[0], 1e3 * off[1]), details=details,
                                  axis_tilt_deg=None if det.axis_tilt_deg is None else tuple(float(np.rad2deg(v)) for v in tilt))
        return det, (q, a, None if not np.isfinite(r) else float(r))

    def _fresh(self, s_m) -> bool:
        # the held pose is of this run's path behind the frame, at most hold_m back
        if s_m is None or self.axis_s_m is None:
            return True
        return 0.0 <= s_m - self.axis_s_m <= self.hold_m


def _axis_from_offset(det):
    """An untilted axis and its bore from a straight detection's offset alone (``beam-residual``'s
    vectorised straight test fits no cylinder): the axis lies at minus the ring centre's offset."""
    off = det.axis_offset_mm
    if off is None or det.axis_tilt_deg is not None:
        return None
    r = None if det.diameter_mm is None else det.diameter_mm / 2e3
    return np.array([0.0, -off[0] * 1e-3, -off[1] * 1e-3]), np.array([1.0, 0.0, 0.0]), r
