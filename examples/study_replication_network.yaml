# Network for docs/replication.md (make replication): the study's course (straight, T right,
# straight, T left, straight, right bend) with a 3 m lead-in, so that a camera up to 1.5 m behind
# the ring is in the pipe from the first frame, and a circumferential crack in the straight
# between the tees (the study's cracks were gaps between segments, 5.2), 8 mm wide and centred where
# the beams of a frame on the 0.05 m grid from s = 2.3 m meet the wall (s + 0.0606 m): a discrete
# frame sees a narrow slit only if its beams land on it. Units: mm, degrees.
name: study_replication_network
bore_mm: 100
wall_mm: 4
material: mill_scale_steel
segments:
  - {kind: straight, length_mm: 3000}
  - {kind: tee, branch: right, run: open, follow: run, length_mm: 200, stub_length_mm: 250}
  - kind: straight
    length_mm: 800
    features:
      - {kind: crack, at_mm: 360.6, angle_deg: 0, length_mm: 40, width_mm: 8, orientation: circumferential}
  - {kind: tee, branch: left, run: open, follow: run, length_mm: 200, stub_length_mm: 250}
  - {kind: straight, length_mm: 600}
  - {kind: elbow, angle_deg: 90, bend_radius_mm: 150, turn: right}
  - {kind: straight, length_mm: 400}
