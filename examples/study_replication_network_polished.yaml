# The network of study_replication_network.yaml with a polished steel bore (make replication's materials rows).
name: study_replication_network_polished
bore_mm: 100
wall_mm: 4
material: polished_steel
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
