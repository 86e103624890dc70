# libFuzzer harnesses (issue 8). Included by the top Makefile, whose
# variables it uses: BUILD, LIB_SRC, PKGS, CAPTURES, DEPS_STAMP. Needs clang
# with libFuzzer (Debian: clang, libclang-rt-14-dev; tools/deps.sh installs
# them when root). Captures are replayed from memory (transport_open_info
# .data): no temp file, no process or thread per input.
#   make fuzz [FUZZ_SECONDS=60] [FUZZ_NAMES=...]  run each harness, print
#        execs, execs/s, cov/ft and crashes, merge new inputs into
#        tests/fuzz/corpus/NAME (tests/fuzz/fuzz.sh)
#   make fuzz-check   each harness over its regressions and committed corpus,
#        then 2000 fixed-seed inputs (for `make check`)
# A crash's input lands in $(BUILD)/fuzz/artifacts/NAME: fix the driver and
# keep the input in tests/fuzz/regressions/NAME/.
# The library is compiled again here with clang and the fuzzer flags, into
# $(BUILD)/fuzz/obj: libhmd.a is gcc's, without coverage instrumentation.
# The fragment is included before `all`, so it keeps the default goal as it
# found it (see the end).

FUZZ_SAVED_GOAL := $(.DEFAULT_GOAL)

FUZZ_SECONDS ?= 60
FUZZ_RUNS    ?= 2000
FUZZ_CC      ?= clang
FUZZ_DIR     := $(BUILD)/fuzz
FUZZ_DEPS_STAMP := build/.deps-fuzz-ok
FUZZ_NAMES   ?= fuzz_imu_report fuzz_config fuzz_pcap fuzz_rec fuzz_api fuzz_transport
FUZZ_BINS    := $(FUZZ_NAMES:%=$(FUZZ_DIR)/%)
FUZZ_SAN     := -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined \
                -fno-omit-frame-pointer
FUZZ_CFLAGS  = -std=c11 -D_GNU_SOURCE -O1 -g -Wall -Wextra -Werror -Wno-missing-field-initializers \
               $(FUZZ_SAN) -Iinclude -Idriver -Itools/lib -Itests/fuzz \
               $(shell pkg-config --cflags $(PKGS) 2>/dev/null) -MMD -MP
FUZZ_LIBS    = $(shell pkg-config --libs $(PKGS) 2>/dev/null) -lm -lpthread
FUZZ_LIB_OBJ := $(LIB_SRC:%.c=$(FUZZ_DIR)/obj/%.o)

.PHONY: fuzz fuzz-build fuzz-check fuzz-corpus fuzz-seeds

$(FUZZ_DEPS_STAMP): tools/deps.sh
	@sh tools/deps.sh $@ clang libclang-rt-14-dev

$(FUZZ_DIR)/obj/%.o: %.c | $(FUZZ_DEPS_STAMP) $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) -c $< -o $@

$(FUZZ_DIR)/%: $(FUZZ_DIR)/obj/tests/fuzz/%.o $(FUZZ_LIB_OBJ)
	$(FUZZ_CC) -fsanitize=fuzzer,address,undefined -o $@ $^ $(FUZZ_LIBS)

# The transport harness serves the synthetic Vive's config.
$(FUZZ_DIR)/fuzz_transport: $(FUZZ_DIR)/obj/tools/lib/synth_config.o

fuzz-build: $(FUZZ_BINS)

fuzz-corpus: $(BUILD)/hmd-synth
	@sh tests/fuzz/make-corpus.sh $(BUILD) $(CAPTURES)

# tests/fuzz/fuzz.sh does the runs. `make fuzz` seeds from synthetic
# captures only (FUZZ_DIR/seeds), so what it merges into tests/fuzz/corpus
# holds no bytes of the real captures; FUZZ_REAL_SEEDS=1 adds them and then
# merges nothing.
fuzz-seeds: $(BUILD)/hmd-synth
	@sh tests/fuzz/make-corpus.sh $(BUILD) "$(if $(FUZZ_REAL_SEEDS),$(CAPTURES))" $(FUZZ_DIR)/seeds

fuzz: fuzz-build fuzz-seeds
	@sh tests/fuzz/fuzz.sh run $(FUZZ_SECONDS) $(FUZZ_DIR) $(FUZZ_DIR)/seeds \
	  $(if $(FUZZ_REAL_SEEDS),nomerge,merge) $(FUZZ_NAMES)

# Regressions and the committed corpus first (each input once), then
# FUZZ_RUNS inputs mutated with a fixed seed.
fuzz-check: fuzz-build fuzz-corpus
	@sh tests/fuzz/fuzz.sh check $(FUZZ_RUNS) $(FUZZ_DIR) $(FUZZ_DIR)/corpus $(FUZZ_NAMES)

# In `make check`, once (the plain build; the asan pass would redo it).
EXTRA_CHECK += $(if $(SAN),,fuzz-check)

-include $(shell find $(FUZZ_DIR)/obj -name '*.d' 2>/dev/null)
.DEFAULT_GOAL := $(FUZZ_SAVED_GOAL)
