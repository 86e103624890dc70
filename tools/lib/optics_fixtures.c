#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/api_internal.h"
#include "optics_fixtures.h"
#include "synth_config.h"

/* Written for these tests; the lens, intrinsics and panel numbers are the
 * ones a real Index (model "Utah MP") reports. It has no
 * physical_aspect_x_over_y, as the real one: the aspect is 1440/1600. */
static const char index_json[] =
    "{\"model_number\": \"Utah MP\", \"device_serial_number\": \"LHR-TEST0001\",\n"
    " \"imu\": {\"acc_bias\": [0.0, 0.0, 0.0], \"acc_scale\": [1, 1, 1],\n"
    "         \"gyro_bias\": [0.0, 0.0, 0.0]},\n"
    " \"device\": {\"eye_target_width_in_pixels\": 1440, \"eye_target_height_in_pixels\": 1600},\n"
    " \"tracking_to_eye_transform\": [\n"
    "  {\"distortion\": {\"type\": \"DISTORT_DPOLY3_SCALED\", \"center_x\": 0.019311916222366835,\n"
    "     \"center_y\": 0.005838991740773736, \"coeffs\": [-0.24370908631411378,\n"
    "     -0.010465282273274605, -0.03521613815393531, -0.0014555185086226217]},\n"
    "   \"distortion_red\": {\"type\": \"DISTORT_DPOLY3_SCALED\", \"center_x\": 0.01977487455570023,\n"
    "     \"center_y\": 0.005838991740773736, \"coeffs\": [-0.23963468882902642,\n"
    "     -0.009633100769785847, -0.03379477711426653, -0.005681618678303426]},\n"
    "   \"distortion_blue\": {\"type\": \"DISTORT_DPOLY3_SCALED\", \"center_x\": 0.018848999555700154,\n"
    "     \"center_y\": 0.005838991740773736, \"coeffs\": [-0.2564823388281118,\n"
    "     -0.001556820496611721, -0.043699880230519836, 0.005790706184572354]},\n"
    "   \"grow_for_undistort\": 0.600000024, \"undistort_r2_cutoff\": 1.34044445,\n"
    "   \"intrinsics\": [[1.26294756, 0, -0.0193119161], [0, 1.13531947, 0.0052550924], [0, 0, -1]],\n"
    "   \"eye_to_head\": [[0.99619472, 0, 0.0871557444], [0, 1, 0], [-0.0871557444, 0, 0.99619472]]},\n"
    "  {\"distortion\": {\"type\": \"DISTORT_DPOLY3_SCALED\", \"center_x\": -0.014630118756975069,\n"
    "     \"center_y\": 0.0016637793850211185, \"coeffs\": [-0.2495234783056601,\n"
    "     0.0019923786303071944, -0.04269971175681923, -0.001989246061096751]},\n"
    "   \"distortion_red\": {\"type\": \"DISTORT_DPOLY3_SCALED\", \"center_x\": -0.01416716042364167,\n"
    "     \"center_y\": 0.0016637793850211185, \"coeffs\": [-0.24460808830406697,\n"
    "     0.001182874915400889, -0.04046272448648585, -0.006079538669014416]},\n"
    "   \"distortion_blue\": {\"type\": \"DISTORT_DPOLY3_SCALED\", \"center_x\": -0.015093035423641746,\n"
    "     \"center_y\": 0.0016637793850211185, \"coeffs\": [-0.2607140006303712,\n"
    "     0.008452209129914628, -0.05032588959114849, 0.005511500547748189]},\n"
    "   \"grow_for_undistort\": 0.600000024, \"undistort_r2_cutoff\": 1.33870757,\n"
    "   \"intrinsics\": [[1.26294982, 0, 0.0146301184], [0, 1.13564074, 0.00149740139], [0, 0, -1]],\n"
    "   \"eye_to_head\": [[0.99619472, 0, -0.0871557444], [0, 1, 0], [0.0871557444, 0, 0.99619472]]}\n"
    " ]}\n";

const char *optics_fixture_index_json(void)
{
    return index_json;
}

hmd_result optics_fixture_index_hand(vive_device_desc *out, char *err, size_t err_cap)
{
    return vive_config_parse(index_json, strlen(index_json), out, err, err_cap);
}

hmd_result optics_fixture_vive_synth(vive_device_desc *out, char *err, size_t err_cap)
{
    char *json = synth_config_json(1);
    if (!json)
        return vive_fail(HMD_ERROR_OUT_OF_MEMORY, err, err_cap, "synth_config_json: out of memory");
    hmd_result r = vive_config_parse(json, strlen(json), out, err, err_cap);
    free(json);
    return r;
}

const char *optics_fixture_capture_path(char *buf, size_t cap, const char *name)
{
    const char *d = getenv("HMD_CAPTURES");
    snprintf(buf, cap, "%s/%s", d && d[0] ? d : "../shared/captures", name);
    return buf;
}

hmd_result optics_fixture_from_capture(const char *path, vive_device_desc *out, char *err,
                                       size_t err_cap)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return vive_fail(HMD_ERROR_IO, err, err_cap, "%s: not found", path);
    fclose(f);
    hmd_context *ctx = NULL;
    hmd_result r = hmd_context_create(NULL, &ctx);
    if (r != HMD_SUCCESS)
        return vive_fail(r, err, err_cap, "hmd_context_create: %s", hmd_result_string(r));
    hmd_device_open_info oi = {.size = sizeof oi, .source = HMD_SOURCE_REPLAY, .path = path};
    hmd_device *dev = NULL;
    r = hmd_device_open(ctx, &oi, &dev);
    if (r != HMD_SUCCESS) {
        vive_fail(r, err, err_cap, "%s", hmd_context_last_error(ctx));
        hmd_context_destroy(ctx);
        return r;
    }
    /* Until the public API exposes the lens description, the opened device's
     * own copy is the one the optics would see. */
    *out = api_device_get(dev)->desc;
    hmd_device_close(dev);
    hmd_context_destroy(ctx);
    return HMD_SUCCESS;
}
