# Every target creates its own virtual environment in .venv and installs what it needs.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-quick lint verify generate check-generated warm clean bench scaling fidelity gallery docs ablation

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

## demo: the main job: derive and check the model, then run C1 and compare it with the authors
demo: verify fidelity

## verify: rebuild the derivation from scratch and compare every printed equation
verify: $(STAMP)
	$(BIN)/python -m derivation.verify --errata generated/ERRATA.md

## generate: derivation -> CasADi -> C, into generated/
generate: $(STAMP)
	$(BIN)/python -m derivation.generate --out generated

## check-generated: regenerate, with the verification's ERRATA.md (kept in .cache/fresh-generated for the tests), and fail if generated/ differs
FRESH := .cache/fresh-generated
check-generated: $(STAMP)
	$(BIN)/python -m derivation.generate --check generated --keep $(FRESH)

## warm: compile the generated model's C groups into the cache ahead of their first use (CI runs it beside
## check-generated, whose SymPy leaves the second core idle; otherwise the first tests to call a group compile it)
warm: $(STAMP)
	$(BIN)/python -c "from tethered_uav.model.generated import compile_all; compile_all()"

## test: the whole test suite on both cores (pytest-xdist; the tests that share the verify checks on one),
## reusing the regeneration of check-generated while the derivation is unchanged; the closed loops compiled
## and the stepped plants' periods at -O0 (C1's loop in 0.9 s of gcc instead of 2.2 s at -O3, the same runs to 1e-11:
## tests/test_closed_loop_compiled.py compares them)
test: $(STAMP)
	TETHERED_UAV_FRESH=$(FRESH) TETHERED_UAV_ROLLOUT_OPT=-O0 $(BIN)/python -m pytest -q -n 2 --dist loadgroup

## test-quick: the inner loop, without the tests marked slow
test-quick: $(STAMP)
	TETHERED_UAV_ROLLOUT_OPT=-O0 $(BIN)/python -m pytest -q -n 2 -m "not slow"

## lint: ruff (pyproject.toml's [tool.ruff])
lint: $(STAMP)
	$(BIN)/ruff check .

## fidelity: C1 and C2 (sensor noise on, seed 0) with the three presets (and the paper's with its erratum's gains),
## C1 beside the reference, into FIDELITY.md (a run that stops is a result: its reason is listed)
FID := out/fidelity
# the authors' logged noise (the same in their C1 and C2 runs)
REPLAY := ../shared/reference/C1_sensor_errors.csv.gz
# their C1 run's state, from which the replay's GPS errors are recovered (sensors.replay_gps; the GPS too is the same in C2)
STATE := ../shared/reference/C1.csv
fidelity: $(STAMP)
	$(BIN)/tethered-uav run C1 --out out/C1 --figures
	for s in C1 C2; do for p in tuned authors paper; do \
		$(BIN)/tethered-uav run $$s --preset $$p --out $(FID)/$$s/$$p --quiet || test $$? = 3 || exit 1; done; \
		$(BIN)/tethered-uav run $$s --preset paper --set controller.gains=paper_corrected \
			--out $(FID)/$$s/paper_corrected --quiet || test $$? = 3 || exit 1; \
		$(BIN)/tethered-uav run $$s --preset authors --set sensors.replay=$(REPLAY) \
			--out $(FID)/$$s/authors_replay --quiet || test $$? = 3 || exit 1; \
		$(BIN)/tethered-uav run $$s --preset authors --set sensors.replay=$(REPLAY) --set sensors.replay_gps=$(STATE) \
			--out $(FID)/$$s/authors_replay_gps --quiet || test $$? = 3 || exit 1; done
	$(BIN)/tethered-uav compare C1 --reference ../shared/reference/C1.csv --run $(FID)/C1/tuned --run $(FID)/C1/authors \
		--run $(FID)/C1/authors_replay --run $(FID)/C1/authors_replay_gps --run $(FID)/C1/paper \
		--run $(FID)/C1/paper_corrected --write FIDELITY.md
	$(BIN)/tethered-uav compare C2 --run $(FID)/C2/tuned --run $(FID)/C2/authors --run $(FID)/C2/authors_replay \
		--run $(FID)/C2/authors_replay_gps --run $(FID)/C2/paper --run $(FID)/C2/paper_corrected --write FIDELITY.md --append

## ablation: the authors preset on C1 with each group of its mechanisms turned off, into docs/authors_ablation.md
ablation: $(STAMP)
	$(BIN)/python -m tethered_uav.scenarios.ablation --reference ../shared/reference/C1.csv --write docs/authors_ablation.md

## gallery: the figures of the README (C1, C2 and the Section 4.4 sweep) from real runs, into docs/
gallery: $(STAMP)
	$(BIN)/tethered-uav run C2 --out out/C2 --figures
	$(BIN)/tethered-uav figures out/C2 --animate --clip 50 70 --speedup 4 --fps 5
	$(BIN)/tethered-uav sweep --out out/sweep
	$(BIN)/tethered-uav compare C1 --reference ../shared/reference/C1.csv --run out/C1 > /dev/null
	cp out/C1/C1_states.png out/C1/C1_buoy.png out/C1/C1_compare.png out/C2/C2_states.png out/C2/C2.gif \
		out/sweep/trajectories.png docs/

## bench: the benchmarks of issues 3, 7, 18 and 28 in one run (C1 compiled / stepped / lambdify + solve_ivp, per-call cost,
## Monte Carlo, generate and first-use compile, NMPC, the peers PyDy / JAX / numba), written to BENCHMARKS.md
BENCH_STAMP := $(VENV)/.installed-bench
$(BENCH_STAMP): $(STAMP) pyproject.toml
	$(BIN)/pip install -q -e '.[dev,bench]'
	touch $(BENCH_STAMP)

bench: $(BENCH_STAMP)
	$(BIN)/python -m benchmarks.run --write BENCHMARKS.md

## scaling: issue 28's figure, wall time per simulated second against batch size (1 to 4096), ours and numba
scaling: $(BENCH_STAMP)
	$(BIN)/python -m benchmarks.scaling --out docs/scaling.png

## docs: the documentation site into docs/_build/html (Sphinx + MyST-NB; the tutorials run, each in a fresh kernel;
## warnings are errors). Open docs/_build/html/index.html
DOCS_STAMP := $(VENV)/.installed-docs
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/pip install -q -e '.[dev,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(BIN)/sphinx-build -W --keep-going -b html docs docs/_build/html

clean:
	rm -rf $(VENV) .cache docs/_build
