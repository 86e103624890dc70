# layer/compositor: the Vulkan lens-distortion pass (issue 6). Included by the
# top Makefile; builds $(BUILD)/libhmd_compositor.a, $(BUILD)/hmd-composite,
# $(BUILD)/shaders/*.spv and $(BUILD)/tests/test_compositor.
#
# Shaders: shaders/*.vert|frag|comp -> glslangValidator -V -> $(BUILD)/shaders/
# NAME.spv (kept for inspection) and NAME.h (--vn: a uint32_t array), which
# compositor_shaders.c includes: the SPIR-V is embedded, nothing to install.

COMP_DEBS   := mesa-vulkan-drivers libvulkan-dev glslang-tools vulkan-validationlayers libpng-dev
COMP_STAMP  := build/.deps-vk-ok
COMP_DIR    := layer/compositor
COMP_SHADER_SRC := $(sort $(wildcard shaders/*.vert shaders/*.frag shaders/*.comp))
COMP_SHADER_INC := $(wildcard shaders/*.glsl)
COMP_SPV    := $(COMP_SHADER_SRC:shaders/%=$(BUILD)/shaders/%.spv)
COMP_SPV_H  := $(COMP_SHADER_SRC:shaders/%=$(BUILD)/shaders/%.h)
COMP_GEN    := $(COMP_SPV_H) $(BUILD)/shaders/lsan_supp.inc $(BUILD)/shaders/tsan_supp.inc
COMP_SRC    := $(sort $(filter-out $(COMP_DIR)/hmd-composite.c,$(wildcard $(COMP_DIR)/*.c)))
COMP_OBJ    := $(COMP_SRC:%.c=$(BUILD)/obj/%.o)
COMP_TOOL_OBJ := $(BUILD)/obj/$(COMP_DIR)/hmd-composite.o
COMP_TEST_OBJ := $(BUILD)/obj/tests/compositor/test_compositor.o
COMP_LIB    := $(BUILD)/libhmd_compositor.a
COMP_TOOL   := $(BUILD)/hmd-composite
COMP_TEST   := $(BUILD)/tests/test_compositor
COMP_CFLAGS  = -I$(COMP_DIR) -I$(BUILD)/shaders $(shell pkg-config --cflags vulkan libpng 2>/dev/null)
COMP_LIBS    = $(or $(shell pkg-config --libs vulkan libpng 2>/dev/null),-lvulkan -lpng16)

$(COMP_STAMP): tools/deps.sh
	@sh tools/deps.sh $@ $(COMP_DEBS)

$(COMP_SPV): $(BUILD)/shaders/%.spv: shaders/% $(COMP_SHADER_INC) | $(COMP_STAMP)
	@mkdir -p $(dir $@)
	glslangValidator -V -Ishaders -o $@ $< >/dev/null

$(COMP_SPV_H): $(BUILD)/shaders/%.h: shaders/% $(COMP_SHADER_INC) | $(COMP_STAMP)
	@mkdir -p $(dir $@)
	glslangValidator -V -Ishaders --vn spv_$(subst .,_,$*) -o $@ $< >/dev/null

# The LSan and TSan suppressions as C string literals (comments and blank lines dropped).
$(BUILD)/shaders/%_supp.inc: tests/compositor/%.supp
	@mkdir -p $(dir $@)
	sed -e '/^#/d' -e '/^[[:space:]]*$$/d' -e 's/\\/\\\\/g' -e 's/"/\\"/g' \
	    -e 's/^/"/' -e 's/$$/\\n"/' $< > $@.tmp && echo '""' >> $@.tmp && mv $@.tmp $@

# Static pattern rules: explicit, so they win over the top Makefile's
# $(BUILD)/obj/%.o (these objects need the Vulkan flags and generated headers).
$(COMP_OBJ) $(COMP_TOOL_OBJ): $(BUILD)/obj/$(COMP_DIR)/%.o: $(COMP_DIR)/%.c $(COMP_GEN) | $(DEPS_STAMP) $(COMP_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(COMP_CFLAGS) -c $< -o $@

$(COMP_TEST_OBJ): $(BUILD)/obj/tests/compositor/%.o: tests/compositor/%.c $(COMP_GEN) | $(DEPS_STAMP) $(COMP_STAMP)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS_ALL) $(COMP_CFLAGS) -c $< -o $@

$(COMP_LIB): $(COMP_OBJ)
	@rm -f $@
	ar rcs $@ $^

$(COMP_TOOL): $(COMP_TOOL_OBJ) $(COMP_LIB) $(TOOLLIB) $(STLIB)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(COMP_LIBS) $(LIBS_ALL)

$(COMP_TEST): $(COMP_TEST_OBJ) $(COMP_LIB) $(TOOLLIB) $(STLIB)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) -o $@ $^ $(COMP_LIBS) $(LIBS_ALL) -lcmocka

# The compositor's bench alone (make bench runs it as `hmd-bench all`'s
# compositor area and draws the same chart).
.PHONY: bench-compositor
bench-compositor: $(COMP_TOOL) $(BUILD)/hmd-bench
	@mkdir -p $(BUILD)/bench
	$(BUILD)/hmd-bench compositor --out $(BUILD)/bench --build $(BUILD)
	@if command -v gnuplot >/dev/null 2>&1; then \
	    gnuplot -e "dir='$(BUILD)/bench'" tools/charts/compositor.gp && \
	    echo "bench compositor: chart $(BUILD)/bench/compositor.png"; \
	else echo "bench compositor: gnuplot not installed, no chart"; fi

.PHONY: install-compositor
install-compositor: $(COMP_TOOL)
	install -d $(DESTDIR)$(PREFIX)/bin
	install -m 755 $(COMP_TOOL) $(DESTDIR)$(PREFIX)/bin/

EXTRA_ALL     += $(COMP_LIB) $(COMP_TOOL) $(COMP_SPV)
EXTRA_TESTS   += $(COMP_TEST)
EXTRA_INSTALL += install-compositor
