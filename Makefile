# speclink: two entry points, `make demo` and `make test`. Each installs missing Debian
# packages (scripts/setup.sh), configures once (Release, Ninja) and builds incrementally.
BUILD_DIR ?= build
ASAN_DIR  ?= build-asan
FUZZ_DIR  ?= build-fuzz
JOBS      ?= $(shell nproc)
FUZZ_SECONDS ?= 60
FUZZ_RUNS ?=
DEMO_DIR  ?= $(BUILD_DIR)/demo

.PHONY: all setup build demo test sanitize fuzz bench format format-check clean

all: build

setup:
	@bash scripts/setup.sh

build: setup
	@[ -f $(BUILD_DIR)/build.ninja ] || cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release
	@cmake --build $(BUILD_DIR) -j $(JOBS)

demo: build
	@mkdir -p $(DEMO_DIR)
	$(BUILD_DIR)/bin/speclink info data/stanford-bunny/scans/bun000.ply \
	  data/stanford-bunny/scans/bun.conf data/pcl/table_scene_mug_stereo_textured.pcd
	@$(BUILD_DIR)/bin/speclink info --json data/stanford-bunny/scans/bun000.ply \
	  data/stanford-bunny/scans/bun.conf data/pcl/table_scene_mug_stereo_textured.pcd \
	  > $(DEMO_DIR)/info.json
	$(BUILD_DIR)/bin/speclink normals data/stanford-bunny/scans/bun.conf \
	  -o $(DEMO_DIR)/bunny-normals.ply --force
	$(BUILD_DIR)/bin/speclink accuracy -o $(DEMO_DIR)/accuracy --force \
	  --surfaces sphere,torus,saddle --noise 0,0.6 --density uniform --k 8,16,32,64,auto --n 10000
	$(BUILD_DIR)/bin/speclink connect --scene data/scenes/glass-sphere.json --from 0.2,0.1,0 \
	  --json $(DEMO_DIR)/connect-glass-sphere.json --obj $(DEMO_DIR)/connect-glass-sphere.obj --force
	$(BUILD_DIR)/bin/speclink render --scene data/scenes/glass-ball-caustic.json --samples 16 \
	  --width 320 --height 240 \
	  --out $(DEMO_DIR)/glass-ball-caustic.exr --force
	$(BUILD_DIR)/bin/speclink render --scene data/scenes/mirror-ring.json --samples 16 --bounces 1 \
	  --width 320 --height 240 --exposure 0.5 --out $(DEMO_DIR)/mirror-ring.exr --force
	@echo "demo: outputs in $(DEMO_DIR)/: info.json (file summaries), bunny-normals.ply"
	@echo "      (merged bunny scans with normals and curvature), accuracy/accuracy.{csv,md,png},"
	@echo "      connect-glass-sphere.{json,obj} (light paths through the glass ball, as polylines),"
	@echo "      glass-ball-caustic.{exr,png} and mirror-ring.{exr,png} (renders with caustics)"

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The same suite under AddressSanitizer + UndefinedBehaviorSanitizer (no benchmarks), less the
# tests labelled statistical and all_scenes (tests/CMakeLists.txt: minutes of sampling under the
# sanitizers, for no code the other tests do not run); make test runs them.
sanitize: setup
	@[ -f $(ASAN_DIR)/build.ninja ] || cmake -S . -B $(ASAN_DIR) -G Ninja \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPECLINK_SANITIZE=ON -DSPECLINK_BUILD_BENCH=OFF
	@cmake --build $(ASAN_DIR) -j $(JOBS)
	cd $(ASAN_DIR) && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp \
	  ctest --output-on-failure -j $(JOBS) -LE 'statistical|all_scenes'

# libFuzzer targets for the PLY, PCD and OBJ readers and the scene loader, run briefly over
# the broken-file corpus.
fuzz: setup
	@[ -f $(FUZZ_DIR)/build.ninja ] || CC=clang CXX=clang++ cmake -S . -B $(FUZZ_DIR) -G Ninja \
	  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPECLINK_FUZZ=ON -DSPECLINK_BUILD_TESTS=OFF \
	  -DSPECLINK_BUILD_BENCH=OFF
	@cmake --build $(FUZZ_DIR) -j $(JOBS) --target speclink_fuzzers
	FUZZ_RUNS=$(FUZZ_RUNS) bash scripts/run_fuzzers.sh $(FUZZ_DIR) $(FUZZ_SECONDS)

bench: build
	@cmake --build $(BUILD_DIR) -j $(JOBS) --target benchmarks
	bash scripts/run_benchmarks.sh $(BUILD_DIR)

format:
	clang-format -i $$(git ls-files '*.h' '*.cpp')

format-check:
	clang-format --dry-run --Werror $$(git ls-files '*.h' '*.cpp')

clean:
	rm -rf $(BUILD_DIR) $(ASAN_DIR) $(FUZZ_DIR)
