# pipescan: two commands on a fresh machine with Python 3.11 and make.
#   make demo   set up .venv, render the quickstart (the study's course) and write its accuracy report
#   make test   set up .venv and run the test suite
PYTHON ?= python3.11
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo study test test-thorough setup bench accuracy stress clean mutation replication

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "pipescan needs Python 3.11: install it or run make PYTHON=/path/to/python3.11"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	$(PY) -m pipescan.backend
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(PY) -m pipescan.scene study_course --out out/demo/scene --chord-tol-mm 0.1
	$(PY) -m pipescan.render examples/quickstart.yaml --out out/demo/quickstart --overwrite
	$(PY) -m pipescan.contact out/demo/quickstart --out out/demo/contact_sheet.png --max-frames 6
	$(PY) -m pipescan.evaluate out/demo/quickstart --out out/demo/report
	@echo "demo: see out/demo/report/report.md (accuracy report), out/demo/contact_sheet.png (frames), out/demo/scene/study_course.png (network)"

# the longer example: 28 frames of the study's course at 640 x 480, evaluated (about 1 min here)
study: $(STAMP)
	$(PY) -m pipescan.render examples/study_course.yaml --out out/study/render --overwrite
	$(PY) -m pipescan.evaluate out/study/render --out out/study/report

# the suite on up to 4 cores (pytest-xdist; tests of one xdist_group stay on one worker); the 15
# slowest tests are listed at the end, so a CI log shows where its minutes went
TEST_JOBS ?= $(shell $(PYTHON) -c 'import os; print(max(1, min(4, len(os.sched_getaffinity(0)))))' 2>/dev/null || echo 2)
test: $(STAMP)
	$(PY) -m pytest -q -rsx -n $(TEST_JOBS) --dist loadgroup --durations=15

# the long randomized and stress tests (more hypothesis examples, 200 stress runs): by hand
test-thorough: $(STAMP)
	PIPESCAN_THOROUGH=1 $(PY) -m pytest -q

# docs/replication.md and docs/replication/*.png: the study's claims against pipescan's sweeps
# (examples/study_replication_*.yaml; by hand, not in CI: up to an hour on 2 cores; renders are
# cached in $$PIPESCAN_CACHE). make replication QUICK=1: the quick run (minutes), labelled as such.
replication: $(STAMP)
	$(PY) -m pipescan.replication $(if $(QUICK),--quick,)

# simulate_many under stress, 100 times in new processes (by hand; about 30 min on 2 cores)
stress: $(STAMP)
	@for i in $$(seq 1 100); do PIPESCAN_STRESS_RUNS=200 $(PY) -m pytest -q -p no:cacheprovider tests/test_tof_pipelined_stress.py >/dev/null 2>&1 \
	  || { echo "stress run $$i failed"; exit 1; }; echo "stress run $$i passed"; done

# mutation testing of the physics core with cosmic-ray (by hand, not in CI; see docs/testing.md).
# Mutates a private git worktree of HEAD, one mutant at a time at nice 10; writes out/mutation/report.md.
#   make mutation MUTATION_ARGS="--modules firmware,beam --max-mutants 0"
MUTATION_ARGS ?= --max-mutants 60
mutation: $(STAMP)
	$(PY) -m pip install --quiet -e ".[mutation]"
	$(PY) tools/mutation.py run $(MUTATION_ARGS)
	$(PY) tools/mutation.py report

# every table in docs/ names the script (and flags) that made it; these are they (by hand, ~20 min)
bench: $(STAMP)
	$(PY) benchmarks/bench_scene.py --tol-mm 0.1
	$(PY) benchmarks/bench_camera.py
	$(PY) benchmarks/bench_raycast.py
	$(PY) benchmarks/bench_tof.py --frames 512 --batch 64
	$(PY) benchmarks/bench_tof_breakdown.py --frames 512 --batch 64
	$(PY) benchmarks/bench_detect.py

# accuracy figures in docs/ that come from renders and simulations, not timings (by hand, ~10 min)
accuracy: $(STAMP)
	$(PY) benchmarks/accuracy_tof_crosstalk.py --frames 64 --bounces 2
	$(PY) benchmarks/accuracy_ring_geometries.py --spp 2

clean:
	rm -rf out .pytest_cache
