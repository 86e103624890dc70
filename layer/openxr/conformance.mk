# make conformance CTS=DIR: the Khronos OpenXR CTS, built outside the tree, against
# $(BUILD)/openxr_hmd.json in four configurations (layer/openxr/conformance.sh says
# which and how to build the CTS). Not part of make check: the CTS is not in the tree.
# CTS_CONFIGS picks some (vulkan2 vulkan2-HT vulkan vulkan-HT); CTS_COMPOSITOR is the
# runtime's HMD_XR_COMPOSITOR for the runs (empty: the runtime's default pass).
CTS ?=
CTS_CONFIGS ?=
CTS_COMPOSITOR ?= copy

.PHONY: conformance
# (Included before openxr.mk, hence the plain paths: prerequisites expand at once.)
conformance: $(BUILD)/libhmd_openxr.so $(BUILD)/openxr_hmd.json
	@CTS_COMPOSITOR='$(CTS_COMPOSITOR)' sh layer/openxr/conformance.sh $(BUILD) '$(CTS)' $(CTS_CONFIGS)
