"""Variant selection and the LLVM fix."""

import os
import subprocess
import sys

import pytest


def run(code, **env):
    e = {k: v for k, v in os.environ.items() if k not in ("PIPESCAN_VARIANT", "DRJIT_LIBLLVM_PATH")}
    e.update(env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=300)


def test_auto_selects_llvm_with_pip_llvm_and_reports_it():
    r = run("from pipescan.backend import select_variant; i = select_variant(); print(i.variant, i.llvm_path)")
    assert r.returncode == 0, r.stderr
    variant, path = r.stdout.split()
    assert variant in ("cuda_ad_rgb", "llvm_ad_rgb")
    if variant == "llvm_ad_rgb":
        assert "libLLVM" in path and os.path.isfile(path)


def test_env_override_and_spectral_mode():
    r = run("from pipescan.backend import select_variant; print(select_variant(None, 'spectral').variant)", PIPESCAN_VARIANT="scalar")
    assert r.stdout.strip() == "scalar_spectral", r.stderr
    r = run("from pipescan.backend import select_variant; print(select_variant('llvm_ad_mono').variant)")
    assert r.stdout.strip() == "llvm_ad_mono", r.stderr


def test_importing_pipescan_points_drjit_at_the_pip_llvm_first():
    """Whatever imports mitsuba next (a config naming ``backend.variant``, a user's script): the
    system LLVM aborts Dr.Jit here ("LLVM ERROR: Cannot select ... fmaximum"), so importing pipescan
    sets the path before drjit is loaded (it did only in select_variant, too late for those)."""
    r = run("import os, pipescan, drjit as dr; print(os.environ.get('DRJIT_LIBLLVM_PATH')); "
            "print(dr.has_backend(dr.JitBackend.LLVM))")
    assert r.returncode == 0, r.stderr
    path, llvm = r.stdout.split()
    assert llvm in ("True", "1") and "libLLVM" in path and os.path.isfile(path)


@pytest.mark.slow
def test_a_render_config_naming_the_variant_runs(tmp_path):
    """``backend.variant`` in a config made prepare() import mitsuba before the LLVM path was set:
    the run aborted with exit 134 on the system LLVM (found 2026-12-17)."""
    import yaml

    cfg = {"network": "straight", "chord_tol_mm": 0.5, "seed": 1, "trajectory": {"start_m": 0.3, "spacing_m": 0.1, "max_frames": 2},
           "ring_head": {"count": 16}, "tof": {"preset": "vl53l4cd"}, "backend": {"variant": "llvm"}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    e = {k: v for k, v in os.environ.items() if k not in ("PIPESCAN_VARIANT", "DRJIT_LIBLLVM_PATH")}
    r = subprocess.run([sys.executable, "-m", "pipescan.render", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o"), "--quiet"],
                       capture_output=True, text=True, env=e, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "o" / "frames" / "tof_00001.npz").is_file()


def test_bad_variant_is_a_clear_error():
    from pipescan.backend import _parse_request

    with pytest.raises(ValueError, match="backend.variant"):
        _parse_request("opengl", "rgb")


def test_report_mentions_variant_and_llvm(variant):
    from pipescan.backend import report

    text = report()
    assert variant.variant in text and "LLVM" in text


def test_scalar_fallback_warns_how_to_get_a_faster_variant():
    # Neither CUDA nor LLVM works: the scalar variant is chosen, with a warning naming the fixes.
    code = (
        "import logging, pipescan.backend as b\n"
        "logging.basicConfig(level=logging.WARNING, format='%(levelname)s %(message)s')\n"
        "b._cuda_works = lambda mi: False\n"
        "b._llvm_works = lambda mi: False\n"
        "i = b.select_variant()\n"
        "print(i.variant, i.backend, i.llvm_path)\n"
    )
    r = run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["scalar_rgb", "scalar", "None"]
    warn = [line for line in r.stderr.splitlines() if line.startswith("WARNING")]
    assert len(warn) == 1, r.stderr
    assert "scalar" in warn[0] and "karellen-llvm-core" in warn[0] and "DRJIT_LIBLLVM_PATH" in warn[0]
    # and an automatic choice that finds LLVM does not warn
    r = run(code.replace("b._llvm_works = lambda mi: False\n", ""))
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[0] in ("llvm_ad_rgb", "cuda_ad_rgb") and "WARNING" not in r.stderr
