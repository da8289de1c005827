# The two commands of the README: `make demo` and `make test`. Each does all set-up on a fresh
# Debian 12 machine: dependencies (scripts/install-deps.sh), configure, build, then run.
BUILD_DIR  ?= build
BUILD_TYPE ?= Release
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=

.PHONY: all deps configure build test replay-asan demo bench fuzz sanitize install clean format

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) $(CMAKE_ARGS) >/dev/null

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

# The tests, then every fuzz corpus replayed under ASan + UBSan (replay-asan below).
test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)
	@$(MAKE) --no-print-directory replay-asan

# The replay programs of the fuzz harnesses (tests/fuzz: fuzz_replay_<harness>) and the readers
# they drive (semantics, env and two policy sources; no LibTorch, no tests) built with gcc, ASan +
# UBSan, in their own folder, and ctest's fuzz.replay.* run there: every input of
# tests/fuzz/corpus/<harness> (seeds and every input that ever crashed) through the sanitizers, in
# every `make test`. -O0 -g1 (line tables only): the build is what costs, the replay takes a
# second. Measured on the shared 2-core machine (load 3-4): 4 s to configure, 131 s to build from
# scratch (43 objects; -O1 -g took 364 s at load 5), 1.1 s to replay the 7 corpora; after that, a few
# seconds per `make test`.
REPLAY_DIR ?= build-replay-asan
HARNESSES  := graph_json event_line worksheet_csv env_config map_set train_config checkpoint_state
replay-asan: deps
	@cmake -S . -B $(REPLAY_DIR) -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-g1" \
	  -DFMEA_SANITIZE=ON -DFMEA_BUILD_POLICY=OFF -DFMEA_BUILD_BENCH=OFF -DFMEA_BUILD_PYTHON=OFF >/dev/null
	@cmake --build $(REPLAY_DIR) -j $(JOBS) --target $(addprefix fuzz_replay_,$(HARNESSES))
	@cd $(REPLAY_DIR) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitize/lsan.supp:print_suppressions=0 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest -R '^fuzz\.replay\.' --output-on-failure -j $(JOBS)

demo: build
	@$(BUILD_DIR)/cli/fmeanet demo --out demo-out

bench: build
	@for b in $(BUILD_DIR)/bench/*_bench; do echo "== $$b"; $$b --benchmark_repetitions=5 --benchmark_report_aggregates_only=true; done

# libFuzzer (clang-15, ASan + UBSan) over each reader for FUZZ_SECONDS each, starting from the
# corpus in tests/fuzz/corpus/<harness>; new inputs go to $(FUZZ_DIR)/corpus, crashes to
# $(FUZZ_DIR)/crash-*. Copy a crash into tests/fuzz/corpus/<harness>/ once fixed: `make test`
# replays that folder. FUZZ_RUNS stops each harness after that many executions instead
# (FUZZ_SECONDS=0 FUZZ_RUNS=10000000: the 10 M runs of docs/RESULTS.md); FUZZERS picks harnesses.
FUZZ_SECONDS ?= 60
FUZZ_RUNS    ?= -1
FUZZ_DIR     ?= build-fuzz
FUZZERS      ?= $(HARNESSES)
fuzz:
	@bash scripts/install-deps.sh --fuzz
	@CC=clang-15 CXX=clang++-15 cmake -S . -B $(FUZZ_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DFMEA_FUZZ=ON -DFMEA_BUILD_TESTS=OFF -DFMEA_BUILD_BENCH=OFF -DFMEA_BUILD_POLICY=OFF >/dev/null
	@cmake --build $(FUZZ_DIR) -j $(JOBS) --target $(addprefix fuzz_,$(FUZZERS))
	@for h in $(FUZZERS); do \
	  mkdir -p $(FUZZ_DIR)/corpus/$$h; echo "== fuzz_$$h for $(FUZZ_SECONDS) s (0: no limit), $(FUZZ_RUNS) runs (-1: no limit)"; \
	  $(FUZZ_DIR)/tests/fuzz/fuzz_$$h -max_total_time=$(FUZZ_SECONDS) -runs=$(FUZZ_RUNS) -print_final_stats=1 \
	    -artifact_prefix=$(FUZZ_DIR)/crash-$$h- $(FUZZ_DIR)/corpus/$$h tests/fuzz/corpus/$$h \
	    || exit 1; \
	done

# The layers without LibTorch (semantics, solvers, env, the fmeanet front end) built with ASan +
# UBSan (Debug) in their own folder, and their tests run; any sanitizer report fails its test.
# Leaks inside system libraries are suppressed by tests/sanitize/lsan.supp (each one explained);
# the Python module is left out (it would need libasan preloaded into the interpreter).
SANITIZE_DIR ?= build-sanitize
sanitize: deps
	@cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=Debug -DFMEA_SANITIZE=ON \
	  -DFMEA_BUILD_POLICY=OFF -DFMEA_BUILD_BENCH=OFF -DFMEA_BUILD_PYTHON=OFF >/dev/null
	@cmake --build $(SANITIZE_DIR) -j $(JOBS)
	@cd $(SANITIZE_DIR) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitize/lsan.supp:print_suppressions=0 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest --output-on-failure -j $(JOBS)

install: build
	@cmake --install $(BUILD_DIR) --prefix $(or $(PREFIX),/usr/local)

format:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	@rm -rf $(BUILD_DIR)
