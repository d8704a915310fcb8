# The study's course with a 1.8 m longer first straight, so that a camera up to 1.5 m behind the
# ring is inside the pipe from the first frame (a rigid boom behind an open entrance sees nothing).
# Units: lengths in millimetres (_mm), angles in degrees (_deg).
name: study_course_lead_in
bore_mm: 100
wall_mm: 4
material: mill_scale_steel
segments:
  - {kind: straight, length_mm: 3000}
  - {kind: tee, branch: right, run: open, follow: run, length_mm: 200, stub_length_mm: 250}
  - {kind: straight, length_mm: 800}
  - {kind: tee, branch: left, run: open, follow: run, length_mm: 200, stub_length_mm: 250}
  - {kind: straight, length_mm: 600}
  - {kind: elbow, angle_deg: 90, bend_radius_mm: 150, turn: right}
  - {kind: straight, length_mm: 400}
