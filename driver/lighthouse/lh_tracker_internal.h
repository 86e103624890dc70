/* lh_tracker's parts shared between its two files (lh_tracker.c: hits,
 * solves and poses; lh_tracker_stations.c: the stations' placement and
 * calibration). Not a public contract: see lh_tracker.h. */
#ifndef HMD_LH_TRACKER_INTERNAL_H
#define HMD_LH_TRACKER_INTERNAL_H

#include "lighthouse/lh_tracker.h"

#define LH_TICKS_PER_S 48e6
#define LH_TRACKER_SLOT_TICKS 400000
/* A hit this far from its boot mean is a reflection or motion; the largest
 * residual a solve may keep and still be a pose. */
#define LH_TRACKER_BOOT_GATE_RAD 2e-3
#define LH_TRACKER_MAX_RESIDUAL_RAD 3e-3
#define LH_TRACKER_BOOT_MIN_N 3
/* Light this long without a still boot: the world from one window. */
#define LH_TRACKER_BOOT_FALLBACK_S 1.0
/* A hit this far after the newest before the world exists: what came
 * before was stale, the boot starts again. */
#define LH_TRACKER_BOOT_GAP_S 1.0
/* A switch to OOTX terms may move the pose this much (the world-jump
 * bound, halved). */
#define LH_TRACKER_SWITCH_MAX_M 0.5e-3

/* The scene the tracker's stations make now (model pointing into t). */
void lh_tracker_scene(const lh_tracker *t, lh_scene *sc);
/* Places station s from its boot means; 0 when it was placed. */
int lh_tracker_place_from_boot(lh_tracker *t, int s);
/* Adds a hit to the boot means; 1 when it was more than the gate off its
 * mean (not added). */
int lh_tracker_boot_add(lh_tracker *t, const lh_hit *h);
void lh_tracker_boot_reset(lh_tracker *t);
/* One late-placement step for every unplaced station, from the pose just
 * solved. */
void lh_tracker_place_late(lh_tracker *t, const lh_tracker_pose *pose);
/* Solves the window as it stands, at its newest hit, from every placed
 * station (only < 0) or from station only alone; 0 and *out when a pose
 * came out. used (win_n entries) may be NULL. */
int lh_tracker_solve_window(lh_tracker *t, int only, lh_tracker_pose *out, uint8_t *used);
/* The same, and (verdict not NULL, win_n entries) each hit's LH_HIT_*. */
int lh_tracker_solve_window_why(lh_tracker *t, int only, lh_tracker_pose *out, uint8_t *used, uint8_t *verdict);
/* Hits of station s in the window. */
int lh_tracker_window_hits(const lh_tracker *t, int s);
/* After the boot, from the pose just solved: one bounded step of every
 * station but the anchor toward agreeing with the anchor, and any pending
 * switch to OOTX terms (lh_tracker_refine.c). */
void lh_tracker_refine(lh_tracker *t, const lh_tracker_pose *pose);
/* After the boot, from the pose just solved (used: its hits'): the window
 * offered to the bundle's ring, and every second a bundle solve whose
 * stations become the refinement's targets (lh_tracker_bundle.c). */
void lh_tracker_bundle(lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used);
/* The window just solved (used: its hits') as a bundle window: each hit
 * of a station in the poses (of `only` alone when >= 0) turned to the
 * pose's time by the tracker's motion (the IMU's rate when recent, else the
 * differenced one; the differenced velocity), head the pose (world), cnt
 * the hits per station. 0 when the headset moves too fast for that. */
int lh_tracker_window_turned(const lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used, int only,
                             lh_bundle_window *w, int cnt[LH_MAX_STATIONS]);
/* From the pose just solved (used: its hits'), boot included: a window
 * for each LH1 station's terms fit, and the fit (lh_tracker_stations.c). */
void lh_tracker_fit_cal(lh_tracker *t, const lh_tracker_pose *pose, const uint8_t *used);
/* Station st moved so that it sees the headset where it saw it: by the
 * difference of its own solves of one window under its old terms
 * (old_own) and its new ones (new_own); its refinement targets dropped. */
void lh_tracker_keep_view(lh_tracker_station *st, const lh_tracker_pose *old_own, const lh_tracker_pose *new_own);
/* Station s's pending OOTX terms switched in, its pose moved so that it
 * sees the window's headset where it saw it: 0 when done (or nothing
 * pending), -1 when the window cannot show it yet. */
int lh_tracker_switch_cal(lh_tracker *t, int s);
/* How far the pose the window gives now is from before (the same hits
 * before a calibration switch), m, -1 when no pose came out. */
double lh_tracker_window_moved(lh_tracker *t, const lh_tracker_pose *before);
/* A switch's move of the pose: the largest is kept in stats.switch_jump_m. */
void lh_tracker_note_switch(lh_tracker *t, double moved_m);

#endif
