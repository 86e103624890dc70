/* Result codes as text, and the library version. */
#include "hmd/hmd.h"

const char *hmd_result_string(hmd_result result)
{
    switch (result) {
    case HMD_SUCCESS: return "HMD_SUCCESS";
    case HMD_TIMEOUT: return "HMD_TIMEOUT";
    case HMD_END_OF_STREAM: return "HMD_END_OF_STREAM";
    case HMD_ERROR_INVALID_ARGUMENT: return "HMD_ERROR_INVALID_ARGUMENT";
    case HMD_ERROR_INVALID_HANDLE: return "HMD_ERROR_INVALID_HANDLE";
    case HMD_ERROR_OUT_OF_MEMORY: return "HMD_ERROR_OUT_OF_MEMORY";
    case HMD_ERROR_IO: return "HMD_ERROR_IO";
    case HMD_ERROR_FILE_FORMAT: return "HMD_ERROR_FILE_FORMAT";
    case HMD_ERROR_UNSUPPORTED_LINK_TYPE: return "HMD_ERROR_UNSUPPORTED_LINK_TYPE";
    case HMD_ERROR_TRUNCATED: return "HMD_ERROR_TRUNCATED";
    case HMD_ERROR_RECORD_TOO_LONG: return "HMD_ERROR_RECORD_TOO_LONG";
    case HMD_ERROR_BAD_REPORT: return "HMD_ERROR_BAD_REPORT";
    case HMD_ERROR_NO_HEADSET: return "HMD_ERROR_NO_HEADSET";
    case HMD_ERROR_DEVICE_LOST: return "HMD_ERROR_DEVICE_LOST";
    case HMD_ERROR_CONFIG_INCOMPLETE: return "HMD_ERROR_CONFIG_INCOMPLETE";
    case HMD_ERROR_CONFIG_CORRUPT: return "HMD_ERROR_CONFIG_CORRUPT";
    case HMD_ERROR_CONFIG_INVALID: return "HMD_ERROR_CONFIG_INVALID";
    case HMD_ERROR_SIZE_INSUFFICIENT: return "HMD_ERROR_SIZE_INSUFFICIENT";
    case HMD_ERROR_UNSUPPORTED: return "HMD_ERROR_UNSUPPORTED";
    case HMD_ERROR_BAD_LINE: return "HMD_ERROR_BAD_LINE";
    }
    return "HMD_ERROR_UNKNOWN_RESULT";
}

uint32_t hmd_version(void)
{
    return HMD_VERSION;
}
