/* Every entry point of the runtime, named hxr_ + the OpenXR name without xr. */
#ifndef HMD_XR_ENTRY_H
#define HMD_XR_ENTRY_H

#include "xr_internal.h"

#define XE(ret, name, args) ret hxr_##name args;
/* core 1.0 */
XE(XrResult, GetInstanceProcAddr, (XrInstance, const char *, PFN_xrVoidFunction *))
XE(XrResult, EnumerateApiLayerProperties, (uint32_t, uint32_t *, XrApiLayerProperties *))
XE(XrResult, EnumerateInstanceExtensionProperties, (const char *, uint32_t, uint32_t *, XrExtensionProperties *))
XE(XrResult, CreateInstance, (const XrInstanceCreateInfo *, XrInstance *))
XE(XrResult, DestroyInstance, (XrInstance))
XE(XrResult, GetInstanceProperties, (XrInstance, XrInstanceProperties *))
XE(XrResult, PollEvent, (XrInstance, XrEventDataBuffer *))
XE(XrResult, ResultToString, (XrInstance, XrResult, char[XR_MAX_RESULT_STRING_SIZE]))
XE(XrResult, StructureTypeToString, (XrInstance, XrStructureType, char[XR_MAX_STRUCTURE_NAME_SIZE]))
XE(XrResult, GetSystem, (XrInstance, const XrSystemGetInfo *, XrSystemId *))
XE(XrResult, GetSystemProperties, (XrInstance, XrSystemId, XrSystemProperties *))
XE(XrResult, EnumerateEnvironmentBlendModes, (XrInstance, XrSystemId, XrViewConfigurationType, uint32_t, uint32_t *, XrEnvironmentBlendMode *))
XE(XrResult, CreateSession, (XrInstance, const XrSessionCreateInfo *, XrSession *))
XE(XrResult, DestroySession, (XrSession))
XE(XrResult, EnumerateReferenceSpaces, (XrSession, uint32_t, uint32_t *, XrReferenceSpaceType *))
XE(XrResult, CreateReferenceSpace, (XrSession, const XrReferenceSpaceCreateInfo *, XrSpace *))
XE(XrResult, GetReferenceSpaceBoundsRect, (XrSession, XrReferenceSpaceType, XrExtent2Df *))
XE(XrResult, CreateActionSpace, (XrSession, const XrActionSpaceCreateInfo *, XrSpace *))
XE(XrResult, LocateSpace, (XrSpace, XrSpace, XrTime, XrSpaceLocation *))
XE(XrResult, DestroySpace, (XrSpace))
XE(XrResult, EnumerateViewConfigurations, (XrInstance, XrSystemId, uint32_t, uint32_t *, XrViewConfigurationType *))
XE(XrResult, GetViewConfigurationProperties, (XrInstance, XrSystemId, XrViewConfigurationType, XrViewConfigurationProperties *))
XE(XrResult, EnumerateViewConfigurationViews, (XrInstance, XrSystemId, XrViewConfigurationType, uint32_t, uint32_t *, XrViewConfigurationView *))
XE(XrResult, EnumerateSwapchainFormats, (XrSession, uint32_t, uint32_t *, int64_t *))
XE(XrResult, CreateSwapchain, (XrSession, const XrSwapchainCreateInfo *, XrSwapchain *))
XE(XrResult, DestroySwapchain, (XrSwapchain))
XE(XrResult, EnumerateSwapchainImages, (XrSwapchain, uint32_t, uint32_t *, XrSwapchainImageBaseHeader *))
XE(XrResult, AcquireSwapchainImage, (XrSwapchain, const XrSwapchainImageAcquireInfo *, uint32_t *))
XE(XrResult, WaitSwapchainImage, (XrSwapchain, const XrSwapchainImageWaitInfo *))
XE(XrResult, ReleaseSwapchainImage, (XrSwapchain, const XrSwapchainImageReleaseInfo *))
XE(XrResult, BeginSession, (XrSession, const XrSessionBeginInfo *))
XE(XrResult, EndSession, (XrSession))
XE(XrResult, RequestExitSession, (XrSession))
XE(XrResult, WaitFrame, (XrSession, const XrFrameWaitInfo *, XrFrameState *))
XE(XrResult, BeginFrame, (XrSession, const XrFrameBeginInfo *))
XE(XrResult, EndFrame, (XrSession, const XrFrameEndInfo *))
XE(XrResult, LocateViews, (XrSession, const XrViewLocateInfo *, XrViewState *, uint32_t, uint32_t *, XrView *))
XE(XrResult, StringToPath, (XrInstance, const char *, XrPath *))
XE(XrResult, PathToString, (XrInstance, XrPath, uint32_t, uint32_t *, char *))
XE(XrResult, CreateActionSet, (XrInstance, const XrActionSetCreateInfo *, XrActionSet *))
XE(XrResult, DestroyActionSet, (XrActionSet))
XE(XrResult, CreateAction, (XrActionSet, const XrActionCreateInfo *, XrAction *))
XE(XrResult, DestroyAction, (XrAction))
XE(XrResult, SuggestInteractionProfileBindings, (XrInstance, const XrInteractionProfileSuggestedBinding *))
XE(XrResult, AttachSessionActionSets, (XrSession, const XrSessionActionSetsAttachInfo *))
XE(XrResult, GetCurrentInteractionProfile, (XrSession, XrPath, XrInteractionProfileState *))
XE(XrResult, GetActionStateBoolean, (XrSession, const XrActionStateGetInfo *, XrActionStateBoolean *))
XE(XrResult, GetActionStateFloat, (XrSession, const XrActionStateGetInfo *, XrActionStateFloat *))
XE(XrResult, GetActionStateVector2f, (XrSession, const XrActionStateGetInfo *, XrActionStateVector2f *))
XE(XrResult, GetActionStatePose, (XrSession, const XrActionStateGetInfo *, XrActionStatePose *))
XE(XrResult, SyncActions, (XrSession, const XrActionsSyncInfo *))
XE(XrResult, EnumerateBoundSourcesForAction, (XrSession, const XrBoundSourcesForActionEnumerateInfo *, uint32_t, uint32_t *, XrPath *))
XE(XrResult, GetInputSourceLocalizedName, (XrSession, const XrInputSourceLocalizedNameGetInfo *, uint32_t, uint32_t *, char *))
XE(XrResult, ApplyHapticFeedback, (XrSession, const XrHapticActionInfo *, const XrHapticBaseHeader *))
XE(XrResult, StopHapticFeedback, (XrSession, const XrHapticActionInfo *))
/* XR_KHR_vulkan_enable */
XE(XrResult, GetVulkanInstanceExtensionsKHR, (XrInstance, XrSystemId, uint32_t, uint32_t *, char *))
XE(XrResult, GetVulkanDeviceExtensionsKHR, (XrInstance, XrSystemId, uint32_t, uint32_t *, char *))
XE(XrResult, GetVulkanGraphicsDeviceKHR, (XrInstance, XrSystemId, VkInstance, VkPhysicalDevice *))
XE(XrResult, GetVulkanGraphicsRequirementsKHR, (XrInstance, XrSystemId, XrGraphicsRequirementsVulkanKHR *))
/* XR_KHR_vulkan_enable2 */
XE(XrResult, CreateVulkanInstanceKHR, (XrInstance, const XrVulkanInstanceCreateInfoKHR *, VkInstance *, VkResult *))
XE(XrResult, CreateVulkanDeviceKHR, (XrInstance, const XrVulkanDeviceCreateInfoKHR *, VkDevice *, VkResult *))
XE(XrResult, GetVulkanGraphicsDevice2KHR, (XrInstance, const XrVulkanGraphicsDeviceGetInfoKHR *, VkPhysicalDevice *))
/* XR_KHR_visibility_mask */
XE(XrResult, GetVisibilityMaskKHR, (XrSession, XrViewConfigurationType, uint32_t, XrVisibilityMaskTypeKHR, XrVisibilityMaskKHR *))
/* XR_KHR_convert_timespec_time */
XE(XrResult, ConvertTimespecTimeToTimeKHR, (XrInstance, const struct timespec *, XrTime *))
XE(XrResult, ConvertTimeToTimespecTimeKHR, (XrInstance, XrTime, struct timespec *))
/* OpenXR 1.1's xrLocateSpaces, resolved on every instance: the CTS 1.1.41
 * expects xrGetInstanceProcAddr to return it (its function table has no
 * version for it). The system headers are 1.0's, so the structures are
 * spelled here as the 1.1 registry has them. */
#define XR_TYPE_SPACES_LOCATE_INFO_1_1 ((XrStructureType)1000471000)
#define XR_TYPE_SPACE_LOCATIONS_1_1 ((XrStructureType)1000471001)
#define XR_TYPE_SPACE_VELOCITIES_1_1 ((XrStructureType)1000471002)
typedef struct xr_spaces_locate_info {
    XrStructureType type;
    const void *next;
    XrSpace baseSpace;
    XrTime time;
    uint32_t spaceCount;
    const XrSpace *spaces;
} xr_spaces_locate_info;
typedef struct xr_space_location_data {
    XrSpaceLocationFlags locationFlags;
    XrPosef pose;
} xr_space_location_data;
typedef struct xr_space_locations {
    XrStructureType type;
    void *next;
    uint32_t locationCount;
    xr_space_location_data *locations;
} xr_space_locations;
typedef struct xr_space_velocity_data {
    XrSpaceVelocityFlags velocityFlags;
    XrVector3f linearVelocity;
    XrVector3f angularVelocity;
} xr_space_velocity_data;
typedef struct xr_space_velocities {
    XrStructureType type;
    void *next;
    uint32_t velocityCount;
    xr_space_velocity_data *velocities;
} xr_space_velocities;
XE(XrResult, LocateSpaces, (XrSession, const xr_spaces_locate_info *, xr_space_locations *))
#undef XE

/* Shared checks. */
xr_instance *xr_instance_get(XrInstance h);
xr_session *xr_session_get(XrSession h);
/* XR_ERROR_SYSTEM_INVALID unless id is this runtime's system and xrGetSystem succeeded. */
XrResult xr_system_check(xr_instance *inst, XrSystemId id);
/* Nonzero when the instance has `requires`: "XR_VERSION_1_1" (its API
 * version is 1.1 or later) or an extension it enabled. ctx is the
 * xr_instance (the shape xr_profile_binding_ok takes). */
int xr_instance_has(const char *requires, void *inst);
/* Path table. */
const char *xr_path_string(const xr_instance *inst, XrPath p);
/* Destroys everything a session owns (spaces, swapchains) and the session. */
void xr_session_free(xr_session *s);
void xr_action_sets_free(xr_instance *inst);
/* Two-call idiom for a string. */
XrResult xr_two_call_string(const char *s, uint32_t cap, uint32_t *count, char *buf);

#endif
