# libFuzzer harnesses (issue 8). Included by the top Makefile, whose
# variables it uses: BUILD, LIB_SRC, PKGS, CAPTURES, DEPS_STAMP. Needs clang
# with libFuzzer (Debian: clang, libclang-rt-14-dev; tools/deps.sh installs
# them when root). Crashing inputs land in $(BUILD)/fuzz/artifacts/NAME; fix
# the driver and keep the input in tests/fuzz/regressions/NAME/.
#   make fuzz [FUZZ_SECONDS=60]  run each harness for FUZZ_SECONDS, seeded
#                                from build/fuzz/corpus (tests/fuzz/make-corpus.sh)
#   make fuzz-check              each harness over its regression inputs, then
#                                2000 fixed-seed inputs (for `make check`)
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
FUZZ_NAMES   := fuzz_imu_report fuzz_config fuzz_pcap fuzz_rec fuzz_api fuzz_transport
FUZZ_BINS    := $(FUZZ_NAMES:%=$(FUZZ_DIR)/%)
FUZZ_SAN     := -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined \
                -fno-omit-frame-pointer
FUZZ_CFLAGS  = -std=c11 -D_GNU_SOURCE -O1 -g -Wall -Wextra -Wno-missing-field-initializers \
               $(FUZZ_SAN) -Iinclude -Idriver -Itools/lib -Itests/fuzz \
               $(shell pkg-config --cflags $(PKGS) 2>/dev/null) -MMD -MP
FUZZ_LIBS    = $(shell pkg-config --libs $(PKGS) 2>/dev/null) -lm -lpthread
FUZZ_LIB_OBJ := $(LIB_SRC:%.c=$(FUZZ_DIR)/obj/%.o)
# Options both targets use: the final stats (execs count), and an RSS cap and
# a per-input timeout, so a blow-up or a hang is a finding like a crash.
FUZZ_OPTS    := -print_final_stats=1 -rss_limit_mb=2048 -timeout=25

.PHONY: fuzz fuzz-build fuzz-check fuzz-corpus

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

# Each harness runs on a copy of its seed corpus (new inputs land in
# $(FUZZ_DIR)/work/NAME, the seeds stay as make-corpus.sh wrote them).
fuzz: fuzz-build fuzz-corpus
	@for n in $(FUZZ_NAMES); do \
	  mkdir -p $(FUZZ_DIR)/work/$$n $(FUZZ_DIR)/artifacts/$$n; \
	  regdir=; [ -d tests/fuzz/regressions/$$n ] && regdir=tests/fuzz/regressions/$$n; \
	  echo "== $$n: $(FUZZ_SECONDS) s"; \
	  $(FUZZ_DIR)/$$n $(FUZZ_OPTS) -max_total_time=$(FUZZ_SECONDS) \
	    -artifact_prefix=$(FUZZ_DIR)/artifacts/$$n/ \
	    $(FUZZ_DIR)/work/$$n $(FUZZ_DIR)/corpus/$$n $$regdir \
	    > $(FUZZ_DIR)/$$n.log 2>&1; rc=$$?; \
	  execs=$$(sed -n 's/^stat::number_of_executed_units: *//p' $(FUZZ_DIR)/$$n.log | tail -1); \
	  secs=$$(sed -n 's/^stat::average_exec_per_sec: *//p' $(FUZZ_DIR)/$$n.log | tail -1); \
	  printf '%-16s %10s execs  %8s execs/s  rc %s\n' $$n "$${execs:-?}" "$${secs:-?}" $$rc \
	    | tee -a $(FUZZ_DIR)/summary.txt; \
	  if [ $$rc -ne 0 ]; then tail -40 $(FUZZ_DIR)/$$n.log; \
	    echo "$$n: crash; input in $(FUZZ_DIR)/artifacts/$$n/ (copy it to tests/fuzz/regressions/$$n/)"; \
	    fail=1; fi; \
	done; exit $${fail:-0}

# Regressions first (each file once), then FUZZ_RUNS inputs mutated from the
# seed corpus with a fixed seed (new inputs go to a scratch folder that is
# emptied first, so every run starts from the same place).
fuzz-check: fuzz-build fuzz-corpus
	@for n in $(FUZZ_NAMES); do \
	  mkdir -p $(FUZZ_DIR)/artifacts/$$n; \
	  rm -rf $(FUZZ_DIR)/check/$$n; mkdir -p $(FUZZ_DIR)/check/$$n; \
	  regs=$$(find tests/fuzz/regressions/$$n -type f ! -name '.*' 2>/dev/null | sort); \
	  if [ -n "$$regs" ]; then \
	    $(FUZZ_DIR)/$$n -artifact_prefix=$(FUZZ_DIR)/artifacts/$$n/ $$regs \
	      > $(FUZZ_DIR)/$$n.check.log 2>&1 || { tail -40 $(FUZZ_DIR)/$$n.check.log; \
	      echo "fuzz-check: $$n fails on a regression input"; exit 1; }; \
	  fi; \
	  $(FUZZ_DIR)/$$n $(FUZZ_OPTS) -runs=$(FUZZ_RUNS) -seed=1 \
	    -artifact_prefix=$(FUZZ_DIR)/artifacts/$$n/ $(FUZZ_DIR)/check/$$n $(FUZZ_DIR)/corpus/$$n \
	    >> $(FUZZ_DIR)/$$n.check.log 2>&1 || { tail -40 $(FUZZ_DIR)/$$n.check.log; \
	    echo "fuzz-check: $$n crashed (input in $(FUZZ_DIR)/artifacts/$$n/)"; exit 1; }; \
	  echo "fuzz-check: $$n ok ($$(echo "$$regs" | grep -c .) regressions, $(FUZZ_RUNS) runs)"; \
	done

# In `make check`, once (the plain build; the asan pass would redo it).
EXTRA_CHECK += $(if $(SAN),,fuzz-check)

-include $(shell find $(FUZZ_DIR)/obj -name '*.d' 2>/dev/null)
.DEFAULT_GOAL := $(FUZZ_SAVED_GOAL)
