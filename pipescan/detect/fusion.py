"""``fusion``: camera (laser dots) + ToF ring, the study's own recommendation (section 5.3: the
laser dots verify what the LIDARs report; System 1 measured the diameter, System 2 the bends).

Each sensor's detection votes for its label with ``weight[sensor][label] * confidence``
(``presets/detect/fusion.yaml``); ``unknown`` does not vote. The label with the largest vote wins
if it reaches ``min_score``. Agreement combines confidences as ``1 - (1 - c1)(1 - c2)``;
disagreement gives the winner's share of the votes. The diameter comes from the camera where it
has one (it triangulates many points), the distance ahead from the ToF ring where it has one, the
side and angle from the sensor with the larger vote for the winning label; a ``t_junction``'s
sides are the union of the sensors that said so. ``details['agree']`` is the verification flag.

Through a sequence, :class:`~pipescan.detect.pose_hold.PoseHold` holds each sensor's own pose
(``parts()``): the camera's and the ToF ring's fitted axes are of different points of the head and
need not agree, so each sub-detector is held on its own and the held detections are fused.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from .base import Detection, Detector


@dataclass(frozen=True)
class FusionConfig:
    camera: str
    lidar: str
    weights: dict
    min_score: float


def fuse(cam: Detection | None, lid: Detection | None, cfg: FusionConfig) -> Detection:
    """Combine a camera and a ToF :class:`Detection` (either may be None)."""
    votes, by = {}, {}
    for key, d in (("camera", cam), ("lidar", lid)):
        if d is None or d.label == "unknown":
            continue
        w = cfg.weights[key].get(d.label.split("_")[0] if d.label.startswith("bend_") else d.label, 1.0)
        v = w * d.confidence
        votes[d.label] = votes.get(d.label, 0.0) + v
        if v > by.get(d.label, (None, -1.0))[1]:
            by[d.label] = (d, v)
    details = {"method": "fusion", "camera": cam.label if cam else None, "lidar": lid.label if lid else None}
    diameter = next((d.diameter_mm for d in (cam, lid) if d is not None and d.diameter_mm is not None), None)
    if not votes:
        return Detection("unknown", 0.0, diameter_mm=diameter, details={**details, "agree": False, "reason": "no sensor voted"})
    label, score = max(votes.items(), key=lambda kv: kv[1])
    total = sum(votes.values())
    agree = cam is not None and lid is not None and cam.label == lid.label
    details.update(agree=agree, votes=votes)
    if score < cfg.min_score:
        return Detection("unknown", 0.0, diameter_mm=diameter, details={**details, "reason": f"best vote {score:.2f} < min_score"})
    if agree:
        conf = 1.0 - (1.0 - cam.confidence) * (1.0 - lid.confidence)
    else:
        conf = by[label][0].confidence * score / total
    src = by[label][0]
    sides = src.sides
    if label == "t_junction":
        s = set()
        for d in (cam, lid):
            if d is not None and d.label == "t_junction":
                s |= set(d.sides)
        sides = tuple(x for x in ("left", "right", "up", "down") if x in s)
    distance = next((d.distance_m for d in (lid, cam) if d is not None and d.label == label and d.distance_m is not None), None)
    return Detection(label, min(1.0, conf), diameter_mm=diameter, distance_m=distance, side=src.side, angle_deg=src.angle_deg, sides=sides, details=details)


class FusionDetector(Detector):
    """``detect((camera_frame, range_frame))`` runs both detectors and fuses their results."""

    name = "fusion"
    Config = FusionConfig

    def __init__(self, camera_params: dict | None = None, lidar_params: dict | None = None, **params):
        super().__init__(**params)
        from . import make_detector

        self.camera = make_detector(self.config.camera, **(camera_params or {}))
        self.lidar = make_detector(self.config.lidar, **(lidar_params or {}))
        for k in ("camera", "lidar"):
            if k not in self.config.weights:
                raise ConfigError("detector 'fusion'", f"weights.{k}", "<missing>", "a label -> weight mapping")

    @staticmethod
    def _split(frames):
        from ..frames import CameraFrame, RangeFrame

        if isinstance(frames, dict):
            return frames.get("camera"), frames.get("lidar")
        cam = next((f for f in frames if isinstance(f, CameraFrame)), None)
        lid = next((f for f in frames if isinstance(f, RangeFrame)), None)
        if cam is None and lid is None:
            raise ConfigError("fusion", "frames", type(frames).__name__, "(CameraFrame, RangeFrame) or {'camera': ..., 'lidar': ...}")
        return cam, lid

    def calibrate(self, frames) -> None:
        pairs = [self._split(f) for f in frames]
        cams = [c for c, _ in pairs if c is not None]
        lids = [l for _, l in pairs if l is not None]
        if cams:
            self.camera.calibrate(cams)
        if lids:
            self.lidar.calibrate(lids)

    def parts(self) -> dict:
        """The sub-detectors by sensor (``camera``, ``lidar``): what a pose hold holds one by one."""
        return {"camera": self.camera, "lidar": self.lidar}

    def detect(self, frames, part_detect=None) -> Detection:
        """Fuse the two sensors' detections. ``part_detect(sensor, frame)``, optional, detects one
        sensor's frame instead of its sub-detector (a pose hold passes its held detectors)."""
        cam, lid = self._split(frames)
        run = part_detect or (lambda key, f: self.parts()[key].detect(f))
        dc = run("camera", cam) if cam is not None else None
        dl = run("lidar", lid) if lid is not None else None
        det = fuse(dc, dl, self.config)
        held = {k: d.details["pose_held_from_s_m"] for k, d in (("camera", dc), ("lidar", dl))
                if d is not None and "pose_held_from_s_m" in (d.details or {})}
        if held:  # which sensor was judged against its held pose, and from where
            det.details.update(pose_held_from_s_m=min(held.values()), pose_held_by=sorted(held))
        self.say(f"fusion: camera={details_label(dc)} lidar={details_label(dl)} -> {det.label}")
        return det


def details_label(d):
    return None if d is None else d.label


from . import register

register("fusion")(FusionDetector)
