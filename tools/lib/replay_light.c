/* replay_light: --light-poses and the light summary (contract in replay_light.h). */
#include "replay_light.h"

#include <math.h>

#include "api/api_light.h"

void replay_light_init(replay_light *rl, FILE *csv)
{
    rl->csv = csv;
    rl->poses = 0;
    if (csv)
        fprintf(csv, "t_ns,ticks,px,py,pz,qw,qx,qy,qz,flags,residual\n");
}

void replay_light_drain(replay_light *rl, hmd_device *dev)
{
    lh_tracker_pose p[64];
    uint32_t n;
    while (api_light_read_poses(dev, 64, &n, p) == HMD_SUCCESS && n > 0) {
        rl->poses += n;
        for (uint32_t i = 0; rl->csv && i < n; i++) {
            int64_t t_ns = 0;
            hmd_device_ticks_to_host(dev, p[i].ticks, &t_ns);
            const lh_pose *w = &p[i].world_from_head;
            fprintf(rl->csv, "%lld,%llu,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f,%u,%.3e\n", (long long)t_ns,
                    (unsigned long long)p[i].ticks, w->p[0], w->p[1], w->p[2], w->q.w, w->q.x, w->q.y, w->q.z,
                    (unsigned)p[i].flags, p[i].residual_rad);
        }
    }
}

void replay_light_print(FILE *f, hmd_device *dev)
{
    api_light_info li;
    if (api_light_get_info(dev, &li) != HMD_SUCCESS || !li.tracker.have_first_hit)
        return;
    const lh_tracker_stats *s = &li.tracker;
    fprintf(f,
            "lighthouse   LH%d, %llu hits used, %llu rejected (%llu facing away, %llu off the fit), %llu bad; "
            "%llu solves (%llu failed)\n",
            li.gen, (unsigned long long)s->hits_used, (unsigned long long)s->hits_rejected,
            (unsigned long long)s->hits_facing, (unsigned long long)s->hits_gated, (unsigned long long)s->hits_bad,
            (unsigned long long)s->solves, (unsigned long long)s->solves_failed);
    for (int k = 0; k < LH_MAX_STATIONS; k++) {
        const lh_tracker_station *st = &li.station[k];
        if (!st->hits)
            continue;
        char ootx[64];
        if (st->info.have_ootx)
            snprintf(ootx, sizeof ootx, "OOTX id %08x%s", (unsigned)st->info.id, st->cal_in_use ? ", applied" : "");
        else
            snprintf(ootx, sizeof ootx, "no OOTX");
        char fit[96] = "";
        if (st->fitted)
            snprintf(fit, sizeof fit, "; fitted before OOTX: phase %.4f/%.4f, tilt %.4f/%.4f rad", st->fit[0].phase,
                     st->fit[1].phase, st->fit[0].tilt, st->fit[1].tilt);
        if (st->calibrated)
            fprintf(f, "  station  %s %d: %s, %llu hits, at [%.3f, %.3f, %.3f] m, q [%.4f, %.4f, %.4f, %.4f]%s\n",
                    li.gen == 2 ? "channel" : "slot", k, ootx, (unsigned long long)st->hits,
                    st->world_from_station.p[0], st->world_from_station.p[1], st->world_from_station.p[2],
                    st->world_from_station.q.w, st->world_from_station.q.x, st->world_from_station.q.y,
                    st->world_from_station.q.z, fit);
        else
            fprintf(f, "  station  %s %d: %s, %llu hits, not placed\n", li.gen == 2 ? "channel" : "slot",
                    k, ootx, (unsigned long long)st->hits);
    }
    if (!s->have_first_pose) {
        fprintf(f, "poses        none\n");
        return;
    }
    double span = (double)(s->last_pose_ticks - s->first_pose_ticks) / 48e6;
    fprintf(f, "poses        %llu, %.1f Hz; first light to first pose %.3f s; calibration switches %llu "
               "(largest move %.3f mm)\n",
            (unsigned long long)s->poses, span > 0 ? (double)(s->poses - 1) / span : 0.0,
            li.first_light_ticks ? ((double)s->first_pose_ticks - (double)li.first_light_ticks) / 48e6 : NAN, (unsigned long long)s->cal_switches,
            1000 * s->switch_jump_m);
    if (s->station_steps)
        fprintf(f, "refined      %llu steps of stations toward their targets (a late one's: the anchor's view; "
                   "the bundle's) (largest from 2 s after the first pose on: %.3f mm at the headset)\n",
                (unsigned long long)s->station_steps, 1000 * s->step_max_m);
    if (li.lh2.angles_compared)
        fprintf(f, "recorded     %llu LH2 angles (B lines) against ours from their raw hits: "
                   "%llu planes differ, largest difference %.1e rad\n",
                (unsigned long long)li.lh2.angles_compared,
                (unsigned long long)li.lh2.angles_plane_differs, li.lh2.angles_max_err_rad);
    if (span > 0)
        fprintf(f, "light CPU    %.4f s per second of light in the tracker; %.1f LM steps, %.0f hits a solve\n",
                li.tracker_cpu_s / span, s->solves ? (double)s->iterations / (double)s->solves : 0.0,
                s->solves ? (double)s->hits_solved / (double)s->solves : 0.0);
    const lh_bundle_stats *bs = &li.bundle;
    if (bs->solves)
        fprintf(f, "bundle       %llu solves (%llu refused), %d windows; last %d LM steps, %d hits, residual %.1e rad; "
                   "CPU %.2f ms a solve (max %.2f)\n",
                (unsigned long long)bs->solves, (unsigned long long)bs->solves_failed, bs->windows,
                bs->last.iterations, bs->last.hits, bs->last.rms_after_rad,
                1e-6 * (double)bs->cpu_ns_total / (double)bs->solves, 1e-6 * (double)bs->cpu_ns_max);
    static const char *const src[] = {"the start's orientation", "the orientation filter's tilt",
                                      "the stations' OOTX gravity", "a rest's mean acceleration",
                                      "the mean acceleration of tracked motion"};
    const lh_tracker_level *lv = &li.level;
    if (lv->made) {
        fprintf(f, "world up     from %s; %u re-levels", src[lv->source], (unsigned)lv->changes);
        if (lv->changes)
            fprintf(f, " (last %.2f deg)", lv->last_angle_rad * 180 / M_PI);
        if (isfinite(li.up_ootx_angle_rad))
            fprintf(f, "; %.2f deg from the stations' OOTX gravity", li.up_ootx_angle_rad * 180 / M_PI);
        fprintf(f, "\n");
    }
}
