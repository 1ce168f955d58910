# The two set-up commands of the README are `make demo` and `make test`; each
# installs what it needs (scripts/setup.sh), configures, builds and runs.
JOBS        ?= 2
BUILD       ?= build
ASAN_BUILD  ?= build-asan
FUZZ_BUILD  ?= build-fuzz
FUZZ_TIME   ?= 60
# The sanitizer build: assertions on, light optimisation and line tables only
# (enough for the sanitizers' stack traces), as it is the slowest to compile.
ASAN_FLAGS  ?= -O1 -g1
CTEST_FLAGS ?= --output-on-failure -j $(JOBS)
# ccache (CMakeLists.txt) keys objects on the compiler's command line: with the
# paths inside this clone made relative, and the build folder left out of the
# sanitizer build's debug-info key, a fresh clone anywhere reuses the objects
# an earlier clone compiled from the same sources.
export CCACHE_BASEDIR ?= $(CURDIR)
export CCACHE_NOHASHDIR ?= 1

.PHONY: all setup configure build python blender-addon asan test test-release test-asan demo bench fuzz format format-check clean

all: build

setup:
	@bash scripts/setup.sh

configure: setup
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# The Python module alone, into $(BUILD)/python/ (docs/python.md).
python: configure
	@cmake --build $(BUILD) -j $(JOBS) --target python

# The Blender add-on alone, as $(BUILD)/bulgekit_blender.zip (docs/blender.md).
blender-addon: configure
	@cmake --build $(BUILD) -j $(JOBS) --target blender-addon

asan: setup
	@CC=clang CXX=clang++ cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=$(ASAN_FLAGS)" -DBULGEKIT_SANITIZE=ON -DBULGEKIT_BENCH=OFF >/dev/null
	@cmake --build $(ASAN_BUILD) -j $(JOBS)

test-release: build
	cd $(BUILD) && ctest $(CTEST_FLAGS)

test-asan: asan
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 LSAN_OPTIONS=suppressions=$(CURDIR)/tests/lsan.supp:print_suppressions=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest $(CTEST_FLAGS)

# Every test, in the Release build and again under AddressSanitizer and UBSan.
test: test-release test-asan

# The main job. The README's pictures are the ones this run draws.
demo: build
	./$(BUILD)/bin/bulge demo bulge-demo
	@mkdir -p docs/images
	@cp bulge-demo/out/biceps_plot.png bulge-demo/out/arm_compare.png docs/images/

bench: build
	./$(BUILD)/bin/bulge_bench

fuzz: setup
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBULGEKIT_FUZZ=ON -DBULGEKIT_TESTS=OFF -DBULGEKIT_BENCH=OFF >/dev/null
	@cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzzers
	bash fuzz/run.sh $(FUZZ_BUILD)/bin $(FUZZ_TIME)

format:
	clang-format -i $$(git ls-files '*.h' '*.cpp')

format-check:
	clang-format --dry-run --Werror $$(git ls-files '*.h' '*.cpp')

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD)
