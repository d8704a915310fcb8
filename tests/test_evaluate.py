"""End to end: render tiny datasets, evaluate detectors, compare reports; and the failure cases."""

import json

import numpy as np
import pytest

from pipescan.evaluate import main as evaluate_main
from pipescan.render import prepare, run
from pipescan.report import main as report_main

pytestmark = pytest.mark.slow

BASE = {
    "network": "tee_right",
    "chord_tol_mm": 0.5,
    "seed": 2,
    # straight frames to calibrate on, then the right tee (its mouth starts at 0.85 m)
    "trajectory": {"start_m": 0.45, "spacing_m": 0.05, "max_frames": 10},
    "ring_head": {"count": 48, "radius_m": 0.015, "tilt_deg": 30},
    "tof": {"preset": "vrep-proximity"},
}
CAMERA = {"camera": {"width": 160, "height": 120, "fov_x_deg": 90, "distance_behind_ring_m": 0.15},
          "render": {"spp": 1, "max_depth": 4}, "sensor": {"preset": "ideal"}}


@pytest.fixture(scope="module")
def datasets(tmp_path_factory, variant):
    root = tmp_path_factory.mktemp("eval")
    run(prepare(dict(BASE, **CAMERA)), root / "both", progress=False)
    run(prepare(dict(BASE)), root / "tof_only", progress=False)
    return root


def test_evaluate_two_detectors_and_compare(datasets, tmp_path):
    rep_a, rep_b = tmp_path / "a", tmp_path / "b"
    assert evaluate_main([str(datasets / "both"), "--detector", "beam-residual", "--detector", "study-quadrant",
                          "--out", str(rep_a)]) == 0
    assert evaluate_main([str(datasets / "both"), "--detector", "beam-residual", "--detector", "ring",
                          "--calibrate-on", "0:3", "--out", str(rep_b)]) == 0
    r = json.loads((rep_a / "report.json").read_text())
    br = r["detectors"]["beam-residual"]
    assert br["system"] == "tof" and br["calibration"]["frames"] >= 1
    assert br["scored_frames"] + len(br["not_scored_frames"]) + len(br["no_data_frames"]) == 10
    conf = np.array(br["confusion"]["matrix"])
    assert conf.sum() == br["scored_frames"]
    assert br["accuracy"] == pytest.approx(np.trace(conf) / conf.sum())
    # the study's sensor on the tee: the rays reach the branch mouth, and the detector says so
    tee = next(d for d in br["detection_distance_m"] if d["kind"] == "tee")
    assert tee["reached"] and tee["geometric_limit_m"] is not None
    assert "t_junction" in br["per_kind"] and br["per_kind"]["t_junction"]["frames"] >= 1
    for k in ("false_alarms_per_m", "diameter_error_mm", "events", "frames_per_s", "no_data_frames"):
        assert k in br
    for fn in ("report.md", "timeline.png", "confusion_beam-residual.png"):
        assert (rep_a / fn).is_file()
    # the report says how the camera frames were made: a fixed spp is a preview, its noise unchecked
    assert r["render_quality"] == {"mode": "fixed", "frames": 10, "spp": [1], "estimator": ["ptracer"]}
    assert "a preview: its Monte Carlo noise was not checked" in (rep_a / "report.md").read_text()
    rb = json.loads((rep_b / "report.json").read_text())
    assert rb["detectors"]["ring"]["calibration"]["on"] == "frames 0:3"
    assert rb["detectors"]["ring"]["calibration"]["frames"] == 3
    out = tmp_path / "cmp"
    assert report_main(["compare", str(rep_a), str(rep_b), "--out", str(out)]) == 0
    page = (out / "compare.md").read_text()
    assert "B - A" in page and "| T-junction |" in page and (out / "compare_metrics.png").is_file()


def test_dataset_without_camera_gives_no_data_for_camera_detectors(datasets, tmp_path):
    out = tmp_path / "r"
    assert evaluate_main([str(datasets / "tof_only"), "--detector", "ring", "--detector", "beam-residual", "--out", str(out)]) == 0
    r = json.loads((out / "report.json").read_text())
    assert r["detectors"]["ring"]["status"] == "no data" and len(r["detectors"]["ring"]["no_data_frames"]) == 10
    assert r["detectors"]["beam-residual"]["accuracy"] is not None


def test_failing_calibration_is_reported_and_the_others_run(datasets, tmp_path, monkeypatch):
    from pipescan.detect import study_quadrant

    def broken(self, frames):
        raise RuntimeError("no straight frames")

    monkeypatch.setattr(study_quadrant.StudyQuadrantDetector, "calibrate", broken)
    out = tmp_path / "r"
    assert evaluate_main([str(datasets / "both"), "--detector", "study-quadrant", "--detector", "beam-residual",
                          "--out", str(out)]) == 0
    r = json.loads((out / "report.json").read_text())
    assert "calibration failed" in r["detectors"]["study-quadrant"]["error"]
    assert r["detectors"]["beam-residual"]["accuracy"] is not None


def test_bad_inputs_exit_2_and_leave_no_report(datasets, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        [str(empty)],
        [str(tmp_path / "missing")],
        [str(datasets / "both"), "--detector", "no-such-detector"],
        [str(datasets / "both"), "--calibrate-on", "5:5"],
        [str(datasets / "both"), "--calibrate-on", "x"],
    ]
    for k, args in enumerate(cases):
        out = tmp_path / f"rep{k}"
        assert evaluate_main(args + ["--out", str(out)]) == 2, args
        assert not out.exists(), args
        assert "error:" in capsys.readouterr().err
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".rep")]  # no temp folder left
    assert report_main(["compare", str(tmp_path / "nothing"), "--out", str(tmp_path / "c")]) == 2


def test_renderer_records_what_each_sensor_could_see(datasets):
    """The render records each dot's and beam's reached feature; it equals a fresh ray cast."""
    from pipescan.evaluate import DatasetView
    from pipescan.visibility import trajectory_reach

    view = DatasetView(datasets / "both")
    poses = [view.pose(f) for f in view.frames]
    for system, beam in (("camera", None), ("tof", view.tof_beam)):
        fresh = trajectory_reach(view.network, view.ring, poses, system, beam)
        rec = [(f.camera if system == "camera" else f.tof).meta["reach"] for f in view.frames]
        assert [r["beam_feature"] for r in rec] == [r["beam_feature"] for r in fresh]
        assert any(r["features"] for r in rec)  # the tee is reached in the last frames
        tee = next(i for i, ft in enumerate(view.network.features) if ft.kind == "tee")
        seen = [k for k, r in enumerate(rec) if tee in r["features"]]
        assert seen and seen == list(range(seen[0], seen[-1] + 1))  # one stretch of frames, as the robot passes


def test_incomplete_and_mixed_datasets_are_refused(datasets, tmp_path, capsys):
    import shutil

    from pipescan.manifest import read_manifest, write_manifest

    inc = tmp_path / "incomplete"
    shutil.copytree(datasets / "both", inc)
    (inc / "frames" / "frame_00009.json").unlink()  # as a killed render leaves it
    m = read_manifest(inc)
    m.update(status="running", frames_done=9)
    write_manifest(inc, m)
    assert evaluate_main([str(inc), "--detector", "beam-residual", "--out", str(tmp_path / "r1")]) == 2
    assert "resume it first" in capsys.readouterr().err and not (tmp_path / "r1").exists()
    assert evaluate_main([str(inc), "--detector", "beam-residual", "--allow-incomplete", "--out", str(tmp_path / "r2")]) == 0
    assert json.loads((tmp_path / "r2" / "report.json").read_text())["detectors"]["beam-residual"]["frames"] == 9
    mixed = tmp_path / "mixed"
    shutil.copytree(datasets / "both", mixed)
    f = mixed / "frames" / "frame_00003.json"
    meta = json.loads(f.read_text())
    meta["config_sha256"] = "0" * 64  # a frame of another run
    f.write_text(json.dumps(meta))
    assert evaluate_main([str(mixed), "--detector", "beam-residual", "--out", str(tmp_path / "r3")]) == 2
    assert "one run" in capsys.readouterr().err and not (tmp_path / "r3").exists()


def test_several_datasets_report_repeatability(datasets, tmp_path):
    """Datasets of one config (here the same one twice) give the fraction of runs that reproduce
    the most common event sequence."""
    out = tmp_path / "rep"
    assert evaluate_main([str(datasets / "both"), str(datasets / "both"), "--detector", "beam-residual", "--out", str(out)]) == 0
    r = json.loads((out / "report.json").read_text())
    rep = r["repeatability"]["beam-residual"]
    assert rep["runs"] == 2 and rep["fraction"] == 1.0 and rep["sequence"] == r["detectors"]["beam-residual"]["events"]["sequence"]
    assert "Repeatability" in (out / "report.md").read_text()
