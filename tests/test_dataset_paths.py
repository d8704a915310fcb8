"""The data search path: PIPESCAN_DATA folders first, in order, then the checkout, then package data."""

import yaml

from pipescan import paths


def test_pipescan_data_is_an_ordered_search_path(tmp_path, monkeypatch):
    a, b = tmp_path / "a", tmp_path / "b"
    for root, length in ((a, 300), (b, 700)):
        (root / "scenes").mkdir(parents=True)
        for name in ("mine", "straight"):
            spec = {"name": name, "material": "machined_steel", "segments": [{"kind": "straight", "length_mm": length}]}
            (root / "scenes" / f"{name}.yaml").write_text(yaml.safe_dump(spec))
    (b / "scenes" / "only_b.yaml").write_text((b / "scenes" / "mine.yaml").read_text().replace("mine", "only_b"))
    monkeypatch.setenv("PIPESCAN_DATA", f"{a}:{b}")
    assert paths.data_roots()[:2] == [a, b]
    assert paths.find_scene("mine") == a / "scenes" / "mine.yaml"   # first root wins
    assert paths.find_scene("straight") == a / "scenes" / "straight.yaml"  # shadows the shipped one
    assert paths.find_scene("only_b") == b / "scenes" / "only_b.yaml"
    assert paths.find_scene("study_course").name == "study_course.yaml"  # still found after the user folders
    assert paths.find_scene("../etc/passwd") is None
    assert {"mine", "only_b", "study_course"} <= set(paths.scene_names())
    assert paths.materials_dir().name == "materials" and (paths.materials_dir() / "machined_steel.yaml").is_file()
    from pipescan.render import prepare

    setup = prepare({"network": "only_b", "chord_tol_mm": 0.5, "tof": {"preset": "ideal"}, "ring_head": {"count": 4},
                     "trajectory": {"start_m": 0.1, "spacing_m": 0.1, "max_frames": 1}})
    assert setup.network.length == 0.7
