# libhmd: one entry point. Targets: all, run, check, bench, install, clean.
# Out of tree in $(BUILD); `make check` also builds $(BUILD)/asan.

BUILD    ?= build
CAPTURES ?= ../shared/captures
PREFIX   ?= /usr/local
DESTDIR  ?=
SAN      ?=
CC       ?= cc

# The version is written once, in include/hmd/hmd.h; the SONAME and the .pc follow it.
hmd_version_part = $(shell sed -n 's/^\#define HMD_VERSION_$(1) \([0-9][0-9]*\)$$/\1/p' include/hmd/hmd.h)
VERSION_MAJOR := $(call hmd_version_part,MAJOR)
VERSION       := $(VERSION_MAJOR).$(call hmd_version_part,MINOR).$(call hmd_version_part,PATCH)
ifneq ($(words $(subst ., ,$(VERSION))),3)
$(error include/hmd/hmd.h: cannot read HMD_VERSION_MAJOR/MINOR/PATCH (got '$(VERSION)'))
endif

# Debian packages the build needs (tools/deps.sh installs them when root).
DEBS := gcc make pkg-config zlib1g-dev libpcap-dev libhidapi-dev libusb-1.0-0-dev \
        libjson-c-dev libcmocka-dev
PKGS := libpcap hidapi-hidraw libusb-1.0 zlib json-c
DEPS_STAMP := build/.deps-ok

WARN     := -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wno-missing-field-initializers
comma    := ,
TSAN     ?=
SANFLAGS := $(if $(SAN),-fsanitize=address$(comma)undefined -fno-sanitize-recover=all -fno-omit-frame-pointer) \
            $(if $(TSAN),-fsanitize=thread -fno-omit-frame-pointer)
OPT      := $(if $(SAN)$(TSAN),-O1,-O2)
PKG_CFLAGS = $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   = $(shell pkg-config --libs $(PKGS) 2>/dev/null)
CFLAGS_ALL = -std=c11 -D_GNU_SOURCE $(OPT) -g $(WARN) $(SANFLAGS) -fPIC -fvisibility=hidden \
             -Iinclude -Idriver -Itools/lib $(PKG_CFLAGS) $(CFLAGS) -MMD -MP
LDFLAGS_ALL = $(SANFLAGS) $(LDFLAGS)
LIBS_ALL    = $(PKG_LIBS) -lm -lpthread

LIB_SRC   := $(sort $(shell find driver -name '*.c'))
TOOLLIB_SRC := $(sort $(wildcard tools/lib/*.c))
TOOL_SRC  := $(sort $(wildcard tools/hmd-*.c))
TEST_SRC  := $(sort $(wildcard tests/test_*.c))

LIB_OBJ   := $(LIB_SRC:%.c=$(BUILD)/obj/%.o)
TOOLLIB_OBJ := $(TOOLLIB_SRC:%.c=$(BUILD)/obj/%.o)
TOOLS     := $(TOOL_SRC:tools/%.c=$(BUILD)/%)
TESTS     := $(TEST_SRC:tests/%.c=$(BUILD)/tests/%)

SONAME    := libhmd.so.$(VERSION_MAJOR)
SHLIB     := $(BUILD)/libhmd.so.$(VERSION)
STLIB     := $(BUILD)/libhmd.a
TOOLLIB   := $(BUILD)/libhmdtools.a

.PHONY: all deps run check test tsan-test bench soak valgrind install clean
.SECONDARY:

# Areas that need more than the rules below (their own libraries, shaders,
# fuzzers) bring a fragment; each may append to these.
EXTRA_ALL   :=
EXTRA_TESTS :=
EXTRA_CHECK :=
EXTRA_INSTALL :=
include $(sort $(wildcard layer/*/*.mk tests/*/*.mk))
.DEFAULT_GOAL := all

all: $(SHLIB) $(STLIB) $(TOOLS) $(EXTRA_ALL)

deps: $(DEPS_STAMP)
$(DEPS_STAMP): tools/deps.sh
	@sh tools/deps.sh $@ $(DEBS)

$(BUILD)/obj/%.o: %.c | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) -c $< -o $@

$(SHLIB): $(LIB_OBJ)
	$(CC) -shared -Wl,-soname,$(SONAME) -Wl,--no-undefined $(LDFLAGS_ALL) -o $@ $^ $(LIBS_ALL)
	ln -sf $(notdir $@) $(BUILD)/$(SONAME)
	ln -sf $(SONAME) $(BUILD)/libhmd.so

$(STLIB): $(LIB_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(TOOLLIB): $(TOOLLIB_OBJ) | $(DEPS_STAMP)
	@mkdir -p $(dir $@)
	@rm -f $@
	ar rcs $@ $^

# Tools and tests link the static library: no LD_LIBRARY_PATH games.
$(BUILD)/hmd-%: $(BUILD)/obj/tools/hmd-%.o $(TOOLLIB) $(STLIB)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(LIBS_ALL)

$(BUILD)/tests/%: $(BUILD)/obj/tests/%.o $(TOOLLIB) $(STLIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(LIBS_ALL) -lcmocka

# pkg-config file, written at install time so it names the install PREFIX.
define HMD_PC
prefix=$(PREFIX)
exec_prefix=$${prefix}
libdir=$${prefix}/lib
includedir=$${prefix}/include

Name: hmd
Description: libhmd, an open VR headset runtime
Version: $(VERSION)
Requires.private: $(PKGS)
Libs: -L$${libdir} -lhmd
Libs.private: -lm -lpthread
Cflags: -I$${includedir}
endef
export HMD_PC

# The main job: synthesise the default capture, replay it through the stack.
run: all
	$(BUILD)/hmd-synth --seed 1 --profile look-around --seconds 10 --light -o $(BUILD)/default.pcap
	$(BUILD)/hmd-replay $(BUILD)/default.pcap
	$(BUILD)/hmd-composite $(BUILD)/default.pcap -o $(BUILD)/panel.png

test: $(TESTS) $(EXTRA_TESTS) $(TOOLS) $(EXTRA_ALL) $(EXTRA_CHECK)
	@sh tests/tools-check.sh $(BUILD)
	$(if $(SAN),,@sh tests/install-check.sh $(BUILD))
	@sh tests/run.sh $(BUILD) $(CAPTURES) $(TESTS) $(EXTRA_TESTS)

check:
	$(MAKE) --no-print-directory test
	$(MAKE) --no-print-directory test BUILD=$(BUILD)/asan SAN=1
	$(MAKE) --no-print-directory tsan-test BUILD=$(BUILD)/tsan TSAN=1

# The thread rules under ThreadSanitizer: the tests that run threads.
TSAN_TESTS := $(BUILD)/tests/test_threads $(BUILD)/tests/test_api_handles $(EXTRA_TSAN_TESTS)
tsan-test: $(TSAN_TESTS)
	@TSAN_OPTIONS=halt_on_error=1 sh tests/run.sh $(BUILD) $(CAPTURES) $(TSAN_TESTS)

# BROAD trials for the bench (tools/broad_to_rec.py converts more of them).
BROAD_DIR ?= $(CAPTURES)/broad
# Measurements, CSV and charts in $(BUILD)/bench (not in check). gnuplot
# draws the charts; VQF (PyPI, bench only) is the orientation reference.
bench: all
	@sh tools/deps.sh build/.deps-bench-ok gnuplot-nox
	@python3 -c "import vqf" 2>/dev/null || pip install -q vqf 2>/dev/null || \
	  echo "make bench: VQF not installable (pip install vqf): its reference column is skipped"
	$(BUILD)/hmd-bench all --out $(BUILD)/bench --captures $(CAPTURES) --broad $(BROAD_DIR) --build $(BUILD)
	for area in predict broad timing optics compositor lighthouse tracking6; do gnuplot -e "dir='$(BUILD)/bench'" tools/charts/$$area.gp || exit 1; done
	sh tools/bench-replay.sh $(BUILD) $(CAPTURES)

# valgrind memcheck on hmd-replay over each capture (not in check: slow).
valgrind: all
	@sh tools/deps.sh build/.deps-valgrind-ok valgrind
	sh tests/valgrind.sh $(BUILD) $(CAPTURES)
	sh tests/openxr/valgrind_xr.sh $(BUILD)

# An hour of synthesised capture through the whole driver (not in check).
SOAK_SECONDS ?= 3600
soak: all
	$(BUILD)/hmd-soak --seconds $(SOAK_SECONDS) --dir $(BUILD)

install: all $(EXTRA_INSTALL)
	install -d $(DESTDIR)$(PREFIX)/lib $(DESTDIR)$(PREFIX)/include/hmd \
	  $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/lib/udev/rules.d
	install -m 644 $(STLIB) $(DESTDIR)$(PREFIX)/lib/
	install -m 755 $(SHLIB) $(DESTDIR)$(PREFIX)/lib/
	ln -sf $(notdir $(SHLIB)) $(DESTDIR)$(PREFIX)/lib/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(PREFIX)/lib/libhmd.so
	install -m 644 include/hmd/*.h $(DESTDIR)$(PREFIX)/include/hmd/
	printf '%s\n' "$$HMD_PC" > $(DESTDIR)$(PREFIX)/lib/pkgconfig/hmd.pc
	install -m 755 $(TOOLS) $(DESTDIR)$(PREFIX)/bin/
	install -m 644 tools/70-hmd.rules $(DESTDIR)$(PREFIX)/lib/udev/rules.d/

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
