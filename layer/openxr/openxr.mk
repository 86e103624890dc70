# layer/openxr: the OpenXR 1.0 runtime (issue 7). Included by the top Makefile.
# Builds $(BUILD)/libhmd_openxr.so (exports only xrNegotiateLoaderRuntimeInterface,
# libhmd, the compositor and the synth linked in statically), the manifest
# $(BUILD)/openxr_hmd.json (library_path relative to it) and the unit test;
# `make check` runs tests/openxr/hello_xr.sh (skipped under SAN=1: the
# runtime would need the ASan runtime preloaded into hello_xr).

XR_DEBS    := libopenxr-dev libopenxr-loader1 libopenxr-utils openxr-layer-corevalidation \
              libvulkan-dev mesa-vulkan-drivers
XR_STAMP   := build/.deps-xr-ok
XR_DIR     := layer/openxr
XR_SRC     := $(sort $(wildcard $(XR_DIR)/*.c))
XR_OBJ     := $(XR_SRC:%.c=$(BUILD)/obj/%.o)
XR_SO      := $(BUILD)/libhmd_openxr.so
XR_JSON    := $(BUILD)/openxr_hmd.json
XR_TEST    := $(BUILD)/tests/test_openxr_unit
XR_TEST_OBJ := $(BUILD)/obj/tests/openxr/test_openxr_unit.o
XR_CFLAGS   = -I$(XR_DIR) -I$(COMP_DIR) $(shell pkg-config --cflags openxr vulkan 2>/dev/null)
XR_LIBS     = $(COMP_LIBS) $(or $(shell pkg-config --libs vulkan 2>/dev/null),-lvulkan)

$(XR_STAMP): tools/deps.sh
	@sh tools/deps.sh $@ $(XR_DEBS)

$(XR_OBJ) $(XR_TEST_OBJ): $(BUILD)/obj/%.o: %.c | $(DEPS_STAMP) $(COMP_STAMP) $(XR_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(XR_CFLAGS) -c $< -o $@

$(XR_SO): $(XR_OBJ) $(COMP_LIB) $(TOOLLIB) $(STLIB) $(XR_DIR)/openxr.map
	$(CC) -shared -Wl,--no-undefined -Wl,--version-script=$(XR_DIR)/openxr.map -Wl,-Bsymbolic \
	  $(LDFLAGS_ALL) -o $@ $(XR_OBJ) $(COMP_LIB) $(TOOLLIB) $(STLIB) $(XR_LIBS) $(LIBS_ALL)

# Uninstalled manifest: a relative library_path is taken relative to the manifest.
$(XR_JSON): $(XR_DIR)/openxr.mk
	@mkdir -p $(dir $@)
	printf '{\n    "file_format_version": "1.0.0",\n    "runtime": {\n        "name": "libhmd",\n        "library_path": "./libhmd_openxr.so"\n    }\n}\n' > $@

$(XR_TEST): $(XR_TEST_OBJ) $(XR_OBJ) $(COMP_LIB) $(TOOLLIB) $(STLIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) -o $@ $(XR_TEST_OBJ) $(XR_OBJ) $(COMP_LIB) $(TOOLLIB) $(STLIB) $(XR_LIBS) $(LIBS_ALL) -lcmocka

.PHONY: check-openxr install-openxr
check-openxr: $(XR_SO) $(XR_JSON) $(BUILD)/hmd-synth
	$(if $(SAN),@echo "openxr: hello_xr check skipped under SAN=1 (the runtime .so would need libasan preloaded into hello_xr)",@sh tests/openxr/hello_xr.sh $(BUILD))

install-openxr: $(XR_SO)
	install -d $(DESTDIR)$(PREFIX)/lib $(DESTDIR)$(PREFIX)/share/openxr/1
	install -m 755 $(XR_SO) $(DESTDIR)$(PREFIX)/lib/
	printf '{\n    "file_format_version": "1.0.0",\n    "runtime": {\n        "name": "libhmd",\n        "library_path": "$(PREFIX)/lib/libhmd_openxr.so"\n    }\n}\n' \
	  > $(DESTDIR)$(PREFIX)/share/openxr/1/openxr_hmd.json

EXTRA_ALL     += $(XR_SO) $(XR_JSON)
EXTRA_TESTS   += $(XR_TEST)
# The frame loop beside the compositor thread (test_pipelined_frames) under TSan too.
EXTRA_TSAN_TESTS += $(XR_TEST)
EXTRA_CHECK   += check-openxr
EXTRA_INSTALL += install-openxr

# make bench: hello_xr for a fixed number of frames (layer/openxr/bench_openxr.sh).
.PHONY: bench-openxr
bench-openxr: $(XR_SO) $(XR_JSON)
	sh $(XR_DIR)/bench_openxr.sh $(BUILD)
