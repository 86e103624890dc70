#include "replay_summary.h"

#include <math.h>
#include <string.h>

#define TICKS_PER_MS 48000.0

void replay_summary_init(replay_summary *s)
{
    memset(s, 0, sizeof *s);
    s->dt_min_ms = INFINITY;
}

void replay_summary_add(replay_summary *s, const hmd_imu_sample *x)
{
    if (s->samples == 0) {
        s->first_ticks = x->ticks;
        s->first_host_ns = x->host_ns;
    } else {
        double dt_ms = ((double)x->ticks - (double)s->last_ticks) / TICKS_PER_MS;
        s->dt_count++;
        s->dt_sum_ms += dt_ms;
        if (dt_ms < s->dt_min_ms)
            s->dt_min_ms = dt_ms;
        if (dt_ms > s->dt_max_ms)
            s->dt_max_ms = dt_ms;
        if (dt_ms > 1.5)
            s->time_gaps++;
        long bin = lround(dt_ms * 1000.0);
        if (bin >= 0 && bin < REPLAY_DT_BINS)
            s->dt_hist[bin]++;
        else
            s->dt_over++;
    }
    s->last_ticks = x->ticks;
    s->last_host_ns = x->host_ns;
    double n2 = 0;
    for (int i = 0; i < 3; i++) {
        s->acc_sum[i] += x->acc_m_s2[i];
        n2 += x->acc_m_s2[i] * x->acc_m_s2[i];
    }
    s->acc_norm_sum += sqrt(n2);
    s->samples++;
}

double replay_summary_dt_quantile_ms(const replay_summary *s, double q)
{
    if (s->dt_count == 0)
        return NAN;
    uint64_t target = (uint64_t)ceil(q * (double)s->dt_count);
    if (target < 1)
        target = 1;
    uint64_t seen = 0;
    for (int i = 0; i < REPLAY_DT_BINS; i++) {
        seen += s->dt_hist[i];
        if (seen >= target)
            return i / 1000.0;
    }
    return s->dt_max_ms; /* the quantile falls among the >= 20 ms spacings */
}

const char *replay_variant_name(hmd_variant v)
{
    switch (v) {
    case HMD_VARIANT_VIVE: return "Vive";
    case HMD_VARIANT_VIVE_PRO: return "Vive Pro";
    case HMD_VARIANT_VIVE_PRO2: return "Vive Pro 2";
    case HMD_VARIANT_INDEX: return "Index";
    case HMD_VARIANT_UNKNOWN: break;
    }
    return "unknown";
}

static void print_vec(FILE *f, const double v[3])
{
    fprintf(f, "[%.5f, %.5f, %.5f]", v[0], v[1], v[2]);
}

void replay_summary_print(FILE *f, const char *path, const hmd_device_info *info,
                          const hmd_device_stats *st, const replay_summary *s)
{
    const double rad2deg = 180.0 / M_PI, g = 9.80665;
    const hmd_imu_calibration *c = &info->imu;
    fprintf(f, "capture      %s\n", path);
    fprintf(f, "device       %s (%s), serial %s", info->model, replay_variant_name(info->variant),
            info->serial);
    if (info->mainboard_serial[0])
        fprintf(f, ", mainboard %s", info->mainboard_serial);
    fprintf(f, "\n");
    if (info->usb_vid || info->usb_devnum) {
        fprintf(f, "usb          %04x:%04x", info->usb_vid, info->usb_pid);
        if (info->usb_devnum)
            fprintf(f, " bus %d dev %d", info->usb_bus, info->usb_devnum);
        fprintf(f, "\n");
    }
    fprintf(f, "display      %ux%u per eye, aspect %.3f, %.2f Hz (%s)\n", info->eye_width_px,
            info->eye_height_px, info->aspect_x_over_y, info->refresh_hz,
            info->refresh_from_edid ? "EDID" : "model default");
    fprintf(f, "ranges       accel +-%.0f g, gyro +-%.0f deg/s (%s)\n", c->acc_range_m_s2 / g,
            c->gyro_range_rad_s * rad2deg,
            c->ranges_from_device ? "report 0x01" : "no 0x01 reply: default n=1");
    fprintf(f, "calibration  value = raw*full_scale/32768*scale - bias (raw sensor axes)\n");
    fprintf(f, "  acc_bias   ");
    print_vec(f, c->acc_bias);
    fprintf(f, " m/s^2, acc_scale ");
    print_vec(f, c->acc_scale);
    fprintf(f, "\n  gyro_bias  ");
    print_vec(f, c->gyro_bias);
    fprintf(f, " rad/s, gyro_scale ");
    print_vec(f, c->gyro_scale);
    fprintf(f, "\n");

    double dur_s = s->samples > 1 ? ((double)s->last_ticks - (double)s->first_ticks) / 48e6 : 0;
    fprintf(f, "samples      %llu unique from %llu IMU reports (%llu ring duplicates dropped",
            (unsigned long long)s->samples, (unsigned long long)st->imu_reports,
            (unsigned long long)st->duplicate_samples);
    if (st->stale_samples)
        fprintf(f, ", %llu stale", (unsigned long long)st->stale_samples);
    fprintf(f, ")\n");
    fprintf(f, "duration     %.3f s of device time, %.3f s of arrival time\n", dur_s,
            s->samples > 1 ? (double)(s->last_host_ns - s->first_host_ns) * 1e-9 : 0.0);
    fprintf(f, "rate         %.1f Hz\n", dur_s > 0 ? (double)(s->samples - 1) / dur_s : 0.0);
    if (s->dt_count) {
        fprintf(f, "spacing      median %.3f ms, mean %.4f ms, min %.3f ms, p99 %.3f ms, max %.3f ms\n",
                replay_summary_dt_quantile_ms(s, 0.5), s->dt_sum_ms / (double)s->dt_count,
                s->dt_min_ms, replay_summary_dt_quantile_ms(s, 0.99), s->dt_max_ms);
    }
    fprintf(f, "gaps         %llu seq gaps (%llu samples lost), %llu spacings > 1.5 ms\n",
            (unsigned long long)st->gaps, (unsigned long long)st->lost_samples,
            (unsigned long long)s->time_gaps);
    fprintf(f, "saturated    %llu samples\n", (unsigned long long)st->saturated_samples);
    fprintf(f, "tick wraps   %llu\n", (unsigned long long)st->tick_wraps);
    if (st->device_resets || st->stale_first_imu_reports)
        fprintf(f, "resets       %llu device resets (count re-based), %llu stale first IMU report "
                   "dropped\n",
                (unsigned long long)st->device_resets,
                (unsigned long long)st->stale_first_imu_reports);
    if (s->samples) {
        double mean[3];
        for (int i = 0; i < 3; i++)
            mean[i] = s->acc_sum[i] / (double)s->samples;
        fprintf(f, "gravity      mean acc ");
        print_vec(f, mean);
        fprintf(f, " m/s^2, mean |acc| %.4f m/s^2\n", s->acc_norm_sum / (double)s->samples);
    }
    fprintf(f, "vsync        %llu events, %llu light entries, %llu status reports\n",
            (unsigned long long)st->vsync_events, (unsigned long long)st->light_pulses,
            (unsigned long long)st->status_reports);
    fprintf(f, "bad reports  %llu\n", (unsigned long long)st->bad_reports);
}

void replay_csv_header(FILE *f)
{
    fprintf(f, "host_ns,ticks,seq,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z,flags\n");
}

void replay_csv_row(FILE *f, const hmd_imu_sample *x)
{
    fprintf(f, "%lld,%llu,%u,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%u\n", (long long)x->host_ns,
            (unsigned long long)x->ticks, x->seq, x->acc_m_s2[0], x->acc_m_s2[1], x->acc_m_s2[2],
            x->gyro_rad_s[0], x->gyro_rad_s[1], x->gyro_rad_s[2], x->flags);
}
