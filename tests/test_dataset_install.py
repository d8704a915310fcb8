"""A non-editable install (``pip install .``) renders from any folder: scenes and materials are
package data."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_pip_install_renders_the_quickstart_from_another_folder(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(".venv", ".git", "out", "build", "dist", "*.egg-info",
                                                             "__pycache__", ".pytest_cache", "runs"))
    target = tmp_path / "site"
    # --no-deps: the dependencies are this venv's; the package itself comes only from the target.
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(src)],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0 and "Could not find a version that satisfies" in r.stderr:
        pytest.skip("no package index for the build backend")
    assert r.returncode == 0, r.stderr[-3000:]
    shutil.rmtree(src)  # nothing may come from the source tree
    assert (target / "pipescan" / "data" / "scenes" / "study_course.yaml").is_file()
    assert (target / "pipescan" / "data" / "materials" / "polished_steel.yaml").is_file()
    work = tmp_path / "elsewhere"
    work.mkdir()
    shutil.copy(REPO / "examples" / "quickstart.yaml", work / "quickstart.yaml")
    env = {k: v for k, v in os.environ.items() if k != "PIPESCAN_DATA"} | {"PYTHONPATH": str(target)}
    r = subprocess.run([sys.executable, "-c", "import pipescan, sys; print(pipescan.__file__)"], cwd=work, env=env,
                       capture_output=True, text=True)
    assert r.stdout.strip().startswith(str(target)), r.stdout
    r = subprocess.run([sys.executable, "-m", "pipescan.render", "quickstart.yaml", "--out", "run", "--quiet",
                        "--set", "trajectory.max_frames=2"], cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    m = json.loads((work / "run" / "manifest.json").read_text())
    assert m["status"] == "complete" and m["resolved"]["network"]["source"].startswith(str(target))
