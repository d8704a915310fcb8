"""make replication in small: the page, its table with every claim row, its plots; bad overrides exit 2;
and the sweep's evaluation cache follows the detector code (a changed detector re-evaluates)."""

import re
import time

import pytest
import yaml

from pipescan import replication as RP
from pipescan import sweep as S

# the study's claims the page must carry (issue 15), by a phrase of each row
STUDY_CLAIMS = ("Hough radius of the ring jitters", "97 of 127 dots", "camera 0.5 m behind the ring",
                "Algorithm 1 (127 dots): straight and T detected, bend not always, cracks NA",
                "30 LIDARs work as well as 127", "detects T-junctions and bends 2.5 m ahead",
                "LIDAR ring detects cracks", "repeats 9 times in 10")
BEYOND = ("sensor presets", "wall material", "robot off centre", "every feature, both directions")

# a reduced version: 160 x 120 px, a frame every 0.35 m, one seed, one value per axis where the rows
# allow it (points shared between sweeps render once), short minimum-count searches
TINY = {
    "set": {"camera.width": 160, "camera.height": 120, "trajectory.spacing_m": 0.35, "chord_tol_mm": 1.0},
    "sweeps": {
        "course": {"seeds": [1]},
        "presets": {"seeds": [1], "axes": {"sensor.preset": ["ideal"], "tof.preset": ["vrep-proximity"]}},
        "camera_distance": {"seeds": [1], "axes": {"camera.distance_behind_ring_m": [1.5], "camera.fov_x_deg": [11.7]}},
        "dots": {"count": {"min": 126}},
        "beams": {"count": {"min": 126}},
        "beam_counts": {"seeds": [1], "axes": {"ring_head.keep": [127]}},
        "tilt": {"seeds": [1], "axes": {"ring_head.tilt_deg": [30]}},
        "materials": {"seeds": [1], "axes": {"network": ["study_replication_network.yaml"]}},
        "offcentre": {"seeds": [1], "axes": {"trajectory.offset_m": [[0.0, 0.0]]}},
        "all_features": {"seeds": [1], "set": {"trajectory.spacing_m": 0.4, "trajectory.max_frames": 5}},
    },
}


def table_rows(text: str, heading: str) -> list:
    part = text.split(heading, 1)[1].split("\n## ", 1)[0]
    return [l for l in part.splitlines() if re.match(r"^\| \d+ \|", l)]


@pytest.mark.slow
def test_reduced_replication_writes_the_page_with_every_claim(tmp_path):
    ov = tmp_path / "tiny.yaml"
    ov.write_text(yaml.safe_dump(TINY))
    t0 = time.perf_counter()
    rc = RP.main(["--overrides", str(ov), "--out", str(tmp_path / "docs"), "--work", str(tmp_path / "work"),
                  "--cache", str(tmp_path / "cache"), "--workers", "1", "--quiet"])
    elapsed = time.perf_counter() - t0
    assert rc == 0
    page = (tmp_path / "docs" / "replication.md").read_text()
    assert "This is a CUSTOM run" in page and "from commit `" in page  # labelled, and names its commit
    study = table_rows(page, "## The study's claims")
    beyond = table_rows(page, "## Beyond the study")
    assert len(study) == len(STUDY_CLAIMS)
    for phrase in STUDY_CLAIMS:
        assert sum(phrase in r for r in study) == 1, phrase
    for phrase in BEYOND:
        assert any(phrase in r for r in beyond), phrase
    for r in study + beyond:
        cells = [c.strip() for c in r.strip("|").split(" | ")]
        assert len(cells) == 6, r
        assert cells[4] in ("**agree**", "**disagree**"), r
        assert cells[3] and cells[5], r
        if cells[4] == "**disagree**":  # a reason backed by a plot on the page
            figs = re.findall(r"replication/([\w]+\.png)", cells[5])
            assert figs or "hough_radius" in cells[5], r
            for f in figs:
                assert (tmp_path / "docs" / "replication" / f).is_file(), f
                assert f"(replication/{f})" in page, f
    pngs = list((tmp_path / "docs" / "replication").glob("*.png"))
    assert len(pngs) >= 6 and all(p.stat().st_size < 200_000 for p in pngs)
    # every sweep left its tidy table, from which the rows were made
    for name in RP.SWEEPS:
        assert (tmp_path / "work" / name / "table.parquet").is_file(), name
    assert "Modelling choices" in page and "Beam tilt" in page and "Calibration" in page and "Scoring rule" in page
    print(f"reduced replication: {elapsed:.0f} s")


@pytest.mark.parametrize("doc, field", [
    ({"sweeps": {"nonsense": {}}}, "sweeps.nonsense"),
    ({"sweeps": {"course": {"axes": {"camera.width": [1]}}}}, "sweeps.course.axes.camera.width"),
    ({"sweeps": {"course": {"seeds": []}}}, "sweeps.course.seeds"),
    ({"sweeps": {"camera_distance": {"axes": {"camera.fov_x_deg": [10]}}}}, "sweeps.camera_distance.axes"),
    ({"sweeps": {"course": {"count": {"min": 3}}}}, "sweeps.course.count"),
    ({"frobnicate": 1}, "frobnicate"),
    ({"set": {"camera.fov_x_deg": 400, "chord_tol_mm": 0.5}}, "fov_x_deg"),
])
def test_bad_overrides_exit_2_before_rendering(tmp_path, capsys, doc, field):
    ov = tmp_path / "bad.yaml"
    ov.write_text(yaml.safe_dump(doc))
    rc = RP.main(["--overrides", str(ov), "--out", str(tmp_path / "docs"), "--work", str(tmp_path / "work"),
                  "--cache", str(tmp_path / "cache"), "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and field in err, err
    assert not (tmp_path / "docs" / "replication.md").exists()
    assert not (tmp_path / "cache" / "datasets").exists()  # nothing rendered


def test_quick_overrides_file_is_valid():
    sw = RP.load_sweeps(RP.read_overrides(RP.QUICK))
    assert set(sw) == set(RP.SWEEPS)
    assert sw["course"].base["camera"]["width"] == 320
    assert sw["tilt"].base.get("camera") is None  # a global camera override does not add a camera to a ToF-only run


def test_evaluation_cache_follows_the_detector_code(monkeypatch):
    """Found for issue 15: the evaluation cache was keyed by the render and the detector names only, so a
    changed detector kept serving the old results (the replication page would not regenerate)."""
    task = {"hash": "0" * 64, "detectors": ["ring"], "evaluate": {"calibrate_on": None, "max_calibration_frames": 3}}
    k1 = S.evaluation_key(task)
    assert k1 == S.evaluation_key(dict(task))
    monkeypatch.setitem(S._CODE_SHA, "evaluation", "another detector version")
    assert S.evaluation_key(task) != k1


def test_validation_index_follows_the_network_file(tmp_path, monkeypatch):
    """Found for issue 15: the sweep's validation index was keyed by the config alone, so an edited network
    spec (same path) was served the render hash of its old contents and its old, cached render."""
    spec = tmp_path / "net.yaml"
    doc = {"name": "net", "bore_mm": 100, "segments": [{"kind": "straight", "length_mm": 400}]}
    spec.write_text(yaml.safe_dump(doc))
    sw = S.Sweep(base={"network": str(spec), "chord_tol_mm": 1.0, "seed": 1,
                       "trajectory": {"start_m": 0.05, "spacing_m": 0.1, "max_frames": 2},
                       "ring_head": {"count": 8}, "tof": {"preset": "ideal"}}, source="test")
    cache = tmp_path / "cache"
    monkeypatch.setattr(S, "_VALID", {})
    cfg, h1 = S.validate_point(sw, 0, {}, 1, cache)
    S.remember_valid(cache, cfg, h1)
    monkeypatch.setattr(S, "_VALID", {})
    assert S.validate_point(sw, 0, {}, 1, cache)[1] == h1  # the index serves an unchanged spec
    doc["segments"][0]["length_mm"] = 500
    spec.write_text(yaml.safe_dump(doc))
    monkeypatch.setattr(S, "_VALID", {})
    assert S.validate_point(sw, 0, {}, 1, cache)[1] != h1


def test_pool_runs_one_task_here_and_keeps_one_process_pool_between_calls(monkeypatch):
    """The replication's back end: a single task runs in this process (a one-worker backend); calls of
    several tasks share one process pool (one LocalBackend of the given size) until close()."""
    made = []

    class Fake:
        def __init__(self, workers):
            self.workers, self.calls, self.closed = workers, 0, False
            made.append(self)

        def map(self, tasks, progress=None):
            self.calls += 1
            for i, t in enumerate(tasks):
                yield i, t * 10

        def close(self):
            self.closed = True

    monkeypatch.setattr(S, "LocalBackend", Fake)
    pool = RP._Pool(3)
    assert list(pool.map([1])) == [(0, 10)] and [m.workers for m in made] == [1]
    assert list(pool.map([1, 2])) == [(0, 10), (1, 20)] and list(pool.map([3, 4, 5])) == [(0, 30), (1, 40), (2, 50)]
    assert [m.workers for m in made] == [1, 3] and made[1].calls == 2 and not made[1].closed
    pool.close()
    assert made[1].closed
    assert list(pool.map([6, 7])) == [(0, 60), (1, 70)] and [m.workers for m in made] == [1, 3, 3]
    one = RP._Pool(1)
    assert list(one.map([8, 9])) == [(0, 80), (1, 90)] and made[-1].workers == 1


def test_the_pages_own_outputs_are_not_local_changes(tmp_path):
    """A second run in one checkout rewrites docs/replication.md and its plots: the page must still
    name a clean commit, while a change to anything else is still reported."""
    import subprocess

    from pipescan.replication import tree_modified

    def git(*a):
        subprocess.run(["git", "-C", str(tmp_path), *a], check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "docs" / "replication").mkdir(parents=True)
    (tmp_path / "docs" / "replication.md").write_text("page\n")
    (tmp_path / "docs" / "replication" / "a.png").write_text("plot\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qm", "init")
    own = (tmp_path / "docs" / "replication.md", tmp_path / "docs" / "replication")
    assert tree_modified(tmp_path, own) is False
    (tmp_path / "docs" / "replication.md").write_text("page, run again\n")
    (tmp_path / "docs" / "replication" / "a.png").write_text("plot, run again\n")
    assert tree_modified(tmp_path, own) is False
    assert tree_modified(tmp_path) is True  # the whole tree does see them
    (tmp_path / "code.py").write_text("x = 2\n")
    assert tree_modified(tmp_path, own) is True
    assert tree_modified(tmp_path / "not_a_repo_child_of_nothing", own) is None
