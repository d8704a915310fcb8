"""Networks that run into themselves, sensors placed outside the pipe, and smooth ground-truth normals (issue 10)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from cli_helpers import render_main
from helpers import net
from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead
from pipescan.scene.collide import find_collisions
from pipescan.scene.layout import layout
from pipescan.scene.spec import parse_spec

ELBOW90 = {"kind": "elbow", "angle_deg": 90, "bend_radius_mm": 150, "turn": "left"}
SQUARE_LOOP = [{"kind": "straight", "length_mm": 500}, ELBOW90] * 4


def _spec(segs, **top):
    return parse_spec({"name": "t", "material": "m", "segments": segs, **top}, known_materials={"m"})


def test_square_loop_is_refused_naming_the_segments():
    with pytest.raises(ConfigError, match=r"segments\[0\] \(straight\) and segments\[7\] \(elbow\).*does not run into itself"):
        net(*SQUARE_LOOP)


def test_crossing_chain_is_refused_and_names_both_segments():
    # Three left turns bring the pipe back across its first straight.
    segs = [{"kind": "straight", "length_mm": 1000}, ELBOW90, {"kind": "straight", "length_mm": 300}, ELBOW90,
            {"kind": "straight", "length_mm": 300}, ELBOW90, {"kind": "straight", "length_mm": 600}]
    found = find_collisions(layout(_spec(segs)))
    assert found and {found[0][0], found[0][1]} == {0, 6}


def test_tee_stub_into_later_pipe_is_refused():
    segs = [{"kind": "straight", "length_mm": 500},
            {"kind": "tee", "branch": "up", "follow": "up", "stub_length_mm": 600},  # the run stub goes on forward
            {"kind": "straight", "length_mm": 100},
            {"kind": "elbow", "angle_deg": 180, "bend_radius_mm": 200, "turn": "down"},  # back down ...
            {"kind": "straight", "length_mm": 200}]
    segs_ok = segs[:3]
    assert not find_collisions(layout(_spec(segs_ok)))
    found = find_collisions(layout(_spec(segs + [ELBOW90 | {"turn": "down"}, {"kind": "straight", "length_mm": 600}])))
    assert found


@pytest.mark.parametrize("segs", [
    [{"kind": "straight", "length_mm": 300}, {"kind": "elbow", "angle_deg": 180, "bend_radius_mm": 55, "turn": "left"},
     {"kind": "straight", "length_mm": 300}],  # a hairpin whose legs nearly touch
    [{"kind": "straight", "length_mm": 300}, ELBOW90, {"kind": "straight", "length_mm": 1}, ELBOW90,
     {"kind": "straight", "length_mm": 300}],  # a U of two elbows
    [{"kind": "straight", "length_mm": 200}, {"kind": "tee", "branch": ["left", "right", "up"], "stub_length_mm": 0},
     {"kind": "straight", "length_mm": 10}, {"kind": "coupling", "length_mm": 20, "bore_mm": 120},
     {"kind": "reducer", "length_mm": 30, "to_bore_mm": 60}, {"kind": "elbow", "angle_deg": 120, "bend_radius_mm": 70, "turn": "up"}],
])
def test_tight_but_valid_networks_are_accepted(segs):
    assert find_collisions(layout(_spec(segs))) == []


def test_shipped_scenes_are_accepted():
    from pathlib import Path

    from pipescan.scene import load_network

    for p in sorted((Path(__file__).resolve().parents[1] / "scenes").glob("*.yaml")):
        load_network(p.stem)  # no ConfigError


def test_scene_cli_refuses_the_loop_with_exit_2(tmp_path):
    """The real entry point (``python -m pipescan.scene``, a subprocess): exit 2, stderr, nothing written."""
    spec = tmp_path / "loop.yaml"
    spec.write_text(yaml.safe_dump({"name": "loop", "segments": SQUARE_LOOP}))
    r = subprocess.run([sys.executable, "-m", "pipescan.scene", str(spec), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert "segments[0]" in r.stderr and "segments[7]" in r.stderr
    assert not (tmp_path / "out").exists()


# --- placement: sensors outside the pipe -------------------------------------------------------

CFG = {
    "network": "straight",
    "chord_tol_mm": 0.2,
    "trajectory": {"start_m": 0.3, "spacing_m": 0.2, "max_frames": 1},
    "ring_head": {"count": 16, "radius_m": 0.015, "tilt_deg": 30},
    "tof": {"preset": "ideal"},
}


def render_here(tmp_path, capsys, cfg, *sets):
    """``python -m pipescan.render`` in this process (``pipescan.render.main``; test_render_cli runs
    the real entry point in a subprocess): (exit code, stdout, stderr)."""
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(cfg))
    argv = [p, "--out", tmp_path / "out", "--quiet"]
    for s in sets:
        argv += ["--set", s]
    return render_main(argv, capsys)


@pytest.mark.parametrize("sets,field", [
    (["trajectory.offset_m=[0.2, 0]"], "offset_m"),
    (["ring_head.radius_m=0.2"], "radius_m"),
    (["trajectory.offset_m=[0.0, 0.04]"], "radius_m"),  # 40 mm off the axis + 15 mm ring > 50 mm bore radius
])
def test_emitters_outside_the_bore_exit_2_and_write_nothing(tmp_path, capsys, sets, field):
    rc, _, err = render_here(tmp_path, capsys, CFG, *sets)
    assert rc == 2, err
    assert field in err and "bore" in err
    assert not (tmp_path / "out").exists()


def test_loop_network_exits_2_and_writes_nothing(tmp_path, capsys):
    spec = tmp_path / "loop.yaml"
    spec.write_text(yaml.safe_dump({"name": "loop", "segments": SQUARE_LOOP}))
    rc, _, err = render_here(tmp_path, capsys, CFG | {"network": str(spec)})
    assert rc == 2, err
    assert "segments[0]" in err and "run into itself" in err
    assert not (tmp_path / "out").exists()


def test_camera_behind_the_open_entrance_is_flagged(tmp_path, capsys):
    cfg = {k: v for k, v in CFG.items() if k != "tof"} | {
        "trajectory": {"start_m": 0.25, "spacing_m": 0.05, "max_frames": 2},
        "camera": {"width": 32, "height": 24, "fov_x_deg": 90, "distance_behind_ring_m": 0.5},
        "render": {"spp": 1, "max_depth": 2},
    }
    rc, _, err = render_here(tmp_path, capsys, cfg)
    assert rc == 0, err
    flags = [json.loads((tmp_path / "out" / "frames" / f"frame_{k:05d}.json").read_text())["camera"]["camera_outside_pipe"] for k in range(2)]
    assert flags == [True, True]  # the camera is 0.25 and 0.20 m behind the entrance


def test_inside_bore_exact():
    n = net({"kind": "straight", "length_mm": 400}, {"kind": "elbow", "angle_deg": 90, "bend_radius_mm": 150, "turn": "up"},
            {"kind": "reducer", "length_mm": 100, "to_bore_mm": 60}, {"kind": "closed_end"}, start={"heading_deg": 30, "pitch_deg": 10})
    f = n.frame_at(0.2)
    pts = [f.o, f.o + 0.0499 * f.l, f.o + 0.0501 * f.l, n.frame_at(0).o - 0.01 * f.t]
    fe = n.frame_at(n.length - 0.01)  # 10 mm before the closed end, in the 60 mm bore
    pts += [fe.o + 0.0318 * fe.u, fe.o + 0.0322 * fe.u, fe.o + 0.02 * fe.t]  # cone radius there: 32 mm
    assert list(n.inside_bore(np.array(pts))) == [True, True, False, False, True, False, False]


# --- smooth normals for ground truth -----------------------------------------------------------


@pytest.mark.parametrize("tol_mm", [0.01, 1.0])
def test_ring_beams_meet_a_straight_wall_at_the_analytic_incidence(variant, tol_mm):
    """A ring tilted 30° from the axis meets a straight wall at exactly 60°, whatever the facets."""
    n = net({"kind": "straight", "length_mm": 400}, start={"heading_deg": 17, "pitch_deg": 10}, chord_tol_mm=tol_mm)
    ring = RingHead.from_dict({"count": 127, "radius_m": 0.015, "tilt_deg": 30})
    f = n.frame_at(0.2)
    o = f.o + ring.origins() @ f.R.T
    r = n.raycaster.cast(o, ring.directions() @ f.R.T)
    assert np.all(r["smooth_normal"]) and set(r["hit_kind"]) == {"wall"}
    assert np.max(np.abs(r["incidence_deg"] - 60.0)) < 1e-3
    # The facets alone are off by up to half a chord angle: the smooth normal is what fixes it.
    assert np.max(np.abs(r["incidence_facet_deg"] - 60.0)) > 1e-3


def test_smooth_normals_on_elbow_and_reducer(variant):
    n = net({"kind": "straight", "length_mm": 200}, {"kind": "elbow", "angle_deg": 90, "bend_radius_mm": 150, "turn": "right"},
            {"kind": "reducer", "length_mm": 100, "to_bore_mm": 60}, {"kind": "straight", "length_mm": 200}, chord_tol_mm=0.5)
    rng = np.random.default_rng(4)
    # On the elbow: rays from the centreline point radially, so they meet the torus along its normal.
    a, b = n.layout.seg_ranges[1]
    for s in rng.uniform(a + 0.01, b - 0.01, 5):
        f = n.frame_at(s)
        th = rng.uniform(0, 2 * np.pi, 50)
        d = np.cos(th)[:, None] * (-f.l) + np.sin(th)[:, None] * f.u
        r = n.raycaster.cast(np.repeat(f.o[None], 50, 0), d)
        assert np.all(r["smooth_normal"]) and np.max(r["incidence_deg"]) < 1e-3
    # In the cone: a radial ray meets a wall inclined at the cone's half-angle.
    a, b = n.layout.seg_ranges[2]
    half = np.degrees(np.arctan((0.05 - 0.03) / 0.1))
    f = n.frame_at(0.5 * (a + b))
    th = rng.uniform(0, 2 * np.pi, 50)
    d = np.cos(th)[:, None] * (-f.l) + np.sin(th)[:, None] * f.u
    r = n.raycaster.cast(np.repeat(f.o[None], 50, 0), d)
    assert np.max(np.abs(r["incidence_deg"] - half)) < 1e-3


def test_elbow_bending_inside_a_neighbouring_coupling_is_refused():
    """Found by the property test: a 127° elbow of bend radius 11.6 mm after a 32 mm coupling (outer
    radius 17 mm) swings its open end back into the coupling's wall."""
    with pytest.raises(ConfigError, match=r"segments\[1\] \(elbow\) and segments\[0\] \(coupling\).*bend_radius_mm"):
        net({"kind": "coupling", "bore_mm": 32, "length_mm": 5},
            {"kind": "elbow", "angle_deg": 127, "turn": "right", "bend_radius_mm": 11.6}, bore_mm=20, wall_mm=1)
    net({"kind": "coupling", "bore_mm": 32, "length_mm": 5},
        {"kind": "elbow", "angle_deg": 127, "turn": "right", "bend_radius_mm": 17.5}, bore_mm=20, wall_mm=1)


def test_an_elbow_shorter_than_a_neighbouring_couplings_sleeve_is_refused():
    """Found by the property test: a 1 deg elbow (0.6 mm long) beside a coupling with a 7 mm wall,
    whose sleeve reaches across the whole turn, left faces inside the bore. Refused, naming both."""
    from pipescan.errors import ConfigError
    from pipescan.scene.network import Network

    def spec(angle):
        return {"name": "s", "bore_mm": 20, "wall_mm": 7, "material": "mill_scale_steel",
                "segments": [{"kind": "straight", "length_mm": 5}, {"kind": "straight", "length_mm": 5},
                             {"kind": "elbow", "angle_deg": angle, "turn": "left", "bend_radius_mm": 34.0},
                             {"kind": "coupling", "bore_mm": 22, "length_mm": 5}]}

    with pytest.raises(ConfigError, match=r"segments\[2\] \(elbow\) and segments\[3\] \(coupling\)"):
        Network.from_dict(spec(1))
    Network.from_dict(spec(15))  # 8.9 mm along the centreline: longer than the sleeve
