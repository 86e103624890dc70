/* The compositor thread (xr_present.h). */
#include "xr_present.h"

#include <dirent.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "timing/pacer.h"
#include "xr_device.h"

enum { SLOT_FREE, SLOT_WRITING, SLOT_PENDING, SLOT_BUSY };

#define PRESENT_MAX_THREADS 64
#define PRESENT_IMPORTS 16 /* imported swapchain images kept (3 per eye swapchain in use) */
#define PRESENT_FORGETS 16

/* A swapchain image imported into the compositor's device (the shared path). */
typedef struct present_import {
    uint64_t sc_id;
    uint32_t image;
    xr_comp_image *im;
} present_import;

struct xr_present {
    xr_present_info info;
    pthread_t thread;
    int running;
    pthread_mutex_t mu;
    pthread_cond_t cv;          /* thread: new frame, flush, stop; app: slot freed, flush done */
    int stop, flush_req;
    uint64_t seq;               /* of the newest PENDING write */
    uint64_t shown_seq;         /* of the newest composited frame */
    int have_timing;
    vsync_est vsync;
    clock_est clock;
    pacer pacer;                /* the composite's running start */
    xr_present_stats st;
    /* The thread's own. */
    xr_comp *comp;
    int comp_failed;
    uint32_t frame_index;
    int tids[PRESENT_MAX_THREADS]; /* this thread and the Vulkan threads its compositor started */
    uint32_t n_tids;
    int share_ok;               /* under mu: the shared path may be used (xr_present_share_ok) */
    int share_off;              /* HMD_XR_SHARE=0, or an import failed */
    uint64_t forget[PRESENT_FORGETS]; /* under mu: swapchains whose imports go */
    uint32_t n_forget;
    present_import imports[PRESENT_IMPORTS]; /* the thread's */
    uint32_t n_imports;
    int64_t cpu_base_ns;        /* when the CPU window began (0: not yet) */
    double comp_cpu_base_s, process_cpu_base_s;
};

static void mono_deadline(struct timespec *ts, int64_t t_ns)
{
    ts->tv_sec = (time_t)(t_ns / 1000000000LL);
    ts->tv_nsec = (long)(t_ns % 1000000000LL);
}

/* ---- CPU of threads (/proc/self/task/TID/stat, utime + stime) ---- */

static double task_cpu_s(int tid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/self/task/%d/stat", tid);
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    /* Fields after the ")" of the name: state is field 3, utime 14, stime 15. */
    const char *p = strrchr(buf, ')');
    if (!p) return 0;
    unsigned long long ut = 0, st = 0;
    if (sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &ut, &st) != 2) return 0;
    long hz = sysconf(_SC_CLK_TCK);
    return (double)(ut + st) / (double)(hz > 0 ? hz : 100);
}

/* The process's threads now; count, up to cap. */
static uint32_t list_tasks(int *tids, uint32_t cap)
{
    DIR *d = opendir("/proc/self/task");
    if (!d) return 0;
    uint32_t n = 0;
    struct dirent *e;
    while ((e = readdir(d)) && n < cap)
        if (e->d_name[0] != '.') tids[n++] = atoi(e->d_name);
    closedir(d);
    return n;
}

static double clock_s(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

/* This thread and the threads its compositor started (the thread's own
 * entry is read from its clock: /proc loses it when it exits). */
static double comp_cpu_s(const xr_present *p)
{
    double c = clock_s(CLOCK_THREAD_CPUTIME_ID);
    for (uint32_t i = 1; i < p->n_tids; i++) c += task_cpu_s(p->tids[i]);
    return c;
}

static int has_tid(const int *tids, uint32_t n, int t)
{
    for (uint32_t i = 0; i < n; i++)
        if (tids[i] == t) return 1;
    return 0;
}

/* ---- the compositor, made on this thread ---- */

/* (Re)makes the compositor for eyes of w x h. The threads that appear while
 * it is made are its Vulkan device's (llvmpipe's rasterisers on lavapipe):
 * their CPU is the compositor's. */
static void comp_ensure(xr_present *p, uint32_t w, uint32_t h)
{
    if (p->comp) {
        uint32_t cw, ch;
        xr_comp_eye_size(p->comp, &cw, &ch);
        if (cw == w && ch == h) return;
        for (uint32_t i = 0; i < p->n_imports; i++) xr_comp_image_free(p->comp, p->imports[i].im);
        p->n_imports = 0;
        uint32_t m = xr_comp_destroy(p->comp);
        p->comp = NULL;
        pthread_mutex_lock(&p->mu);
        p->st.validation_messages += m;
        pthread_mutex_unlock(&p->mu);
    }
    if (p->comp_failed) return;
    int before[256];
    uint32_t nb = list_tasks(before, 256);
    xr_comp_info ci = {.desc = &p->info.desc, .eye_width = w, .eye_height = h,
                       .device_name = p->info.device_name[0] ? p->info.device_name : NULL,
                       .validation = p->info.validation};
    char err[512] = "";
    if (xr_comp_create(&ci, &p->comp, err, sizeof err)) {
        fprintf(stderr, "libhmd openxr: compositor: %s\n", err);
        p->comp_failed = 1;
        return;
    }
    int share = !p->share_off && strcmp(xr_comp_pipeline(p->comp), "copy") &&
                xr_comp_can_import(p->comp, &p->info.app_device_props);
    pthread_mutex_lock(&p->mu);
    p->share_ok = share;
    pthread_mutex_unlock(&p->mu);
    int after[256];
    uint32_t na = list_tasks(after, 256);
    for (uint32_t i = 0; i < na && p->n_tids < PRESENT_MAX_THREADS; i++)
        if (!has_tid(before, nb, after[i]) && !has_tid(p->tids, p->n_tids, after[i]))
            p->tids[p->n_tids++] = after[i];
    if (!p->cpu_base_ns) {
        /* The CPU window starts once the compositor is made (start-up, with
         * its shader compiles, is not a frame). */
        p->cpu_base_ns = xr_now_ns();
        p->comp_cpu_base_s = comp_cpu_s(p);
        p->process_cpu_base_s = clock_s(CLOCK_PROCESS_CPUTIME_ID);
    }
}

/* The slot's image of eye e, imported on first use. */
static xr_comp_image *import_of(xr_present *p, const xr_present_slot *s, int e)
{
    for (uint32_t i = 0; i < p->n_imports; i++)
        if (p->imports[i].sc_id == s->sc_id[e] && p->imports[i].image == s->image[e]) return p->imports[i].im;
    if (p->n_imports == PRESENT_IMPORTS) {
        /* Full (swapchains made and destroyed without a forget reaching us
         * yet): the oldest goes. */
        xr_comp_image_free(p->comp, p->imports[0].im);
        memmove(p->imports, p->imports + 1, (PRESENT_IMPORTS - 1) * sizeof p->imports[0]);
        p->n_imports--;
    }
    char err[512];
    xr_comp_image *im;
    if (xr_comp_import(p->comp, &s->imp[e], &im, err, sizeof err)) {
        fprintf(stderr, "libhmd openxr: importing a swapchain image failed (%s); copying frames from now on\n", err);
        return NULL;
    }
    p->imports[p->n_imports++] = (present_import){s->sc_id[e], s->image[e], im};
    return im;
}

/* The shared path: the pass samples the app's images. 0, or -1 when they
 * cannot be imported (the app side then copies again). */
static int composite_shared(xr_present *p, xr_present_slot *s)
{
    if (!p->comp) return -1;
    xr_comp_image *im[2] = {import_of(p, s, 0), NULL};
    if (im[0]) im[1] = import_of(p, s, 1);
    if (!im[0] || !im[1]) {
        p->share_off = 1;
        pthread_mutex_lock(&p->mu);
        p->share_ok = 0;
        pthread_mutex_unlock(&p->mu);
        return -1;
    }
    char err[512];
    if (xr_comp_submit_images(p->comp, im, (const uint32_t(*)[4])s->rect, p->frame_index++, err, sizeof err)) {
        fprintf(stderr, "libhmd openxr: composite: %s\n", err);
        return -1;
    }
    return 0;
}

/* Frees the imports of swapchains the app destroyed. */
static void forget_imports(xr_present *p, const uint64_t *ids, uint32_t n)
{
    for (uint32_t i = 0; i < p->n_imports;) {
        int gone = 0;
        for (uint32_t k = 0; k < n; k++) gone |= p->imports[i].sc_id == ids[k];
        if (!gone) {
            i++;
            continue;
        }
        xr_comp_image_free(p->comp, p->imports[i].im);
        p->imports[i] = p->imports[--p->n_imports];
    }
}

static void composite(xr_present *p, xr_present_slot *s)
{
    VkDevice dev = p->info.app_device;
    uint8_t *rgba[2];
    size_t stride[2];
    for (int e = 0; e < 2; e++) {
        xr_readback *rb = &s->eye[e];
        if (!rb->coherent) {
            VkMappedMemoryRange mr = {.sType = VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, .memory = rb->mem,
                                      .size = VK_WHOLE_SIZE};
            vkInvalidateMappedMemoryRanges(dev, 1, &mr);
        }
        xr_vk_convert_rows(rb->map, (size_t)s->w * s->h, s->format[e]);
        rgba[e] = rb->map;
        stride[e] = (size_t)s->w * 4;
    }
    for (uint32_t q = 0; q < s->n_quads; q++) {
        xr_readback *rb = &s->quad[q].rb;
        if (!rb->coherent) {
            VkMappedMemoryRange mr = {.sType = VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE, .memory = rb->mem,
                                      .size = VK_WHOLE_SIZE};
            vkInvalidateMappedMemoryRanges(dev, 1, &mr);
        }
        xr_vk_convert_rows(rb->map, (size_t)s->quad[q].w * s->quad[q].h, s->quad[q].format);
    }
    xr_present_draw_quads(s, rgba, stride, s->w, s->h);
    if (!p->comp) return;
    char err[512];
    const uint8_t *in[2] = {rgba[0], rgba[1]};
    if (xr_comp_submit(p->comp, in, stride, p->frame_index++, err, sizeof err))
        fprintf(stderr, "libhmd openxr: composite: %s\n", err);
}

/* The newest PENDING slot whose copy is done (any, when flushing: its fence
 * is waited after). The PENDING slots older than it are dropped. Under mu. */
static int pick(xr_present *p, int flushing)
{
    int best = -1;
    for (int i = 0; i < XR_PRESENT_SLOTS; i++) {
        xr_present_slot *s = &p->info.slots[i];
        if (s->state != SLOT_PENDING || (best >= 0 && s->seq < p->info.slots[best].seq)) continue;
        if (flushing || vkGetFenceStatus(p->info.app_device, s->fence) == VK_SUCCESS) best = i;
    }
    if (best < 0) return -1;
    for (int i = 0; i < XR_PRESENT_SLOTS; i++) {
        xr_present_slot *s = &p->info.slots[i];
        if (s->state == SLOT_PENDING && s->seq < p->info.slots[best].seq) {
            s->state = SLOT_FREE;
            p->st.dropped++;
        }
    }
    p->info.slots[best].state = SLOT_BUSY;
    return best;
}

/* Sleeps on cv until t_ns or until a flush or stop. Under mu. */
static void wait_until(xr_present *p, int64_t t_ns)
{
    struct timespec ts;
    mono_deadline(&ts, t_ns);
    while (!p->stop && !p->flush_req && xr_now_ns() < t_ns)
        if (pthread_cond_timedwait(&p->cv, &p->mu, &ts) == ETIMEDOUT) break;
}

/* The next wake: the pacer's plan on the vblank model, or one nominal
 * period when there is none (or it is not sane, as in xrWaitFrame). */
static void plan(xr_present *p, int64_t now, pacer_frame *f)
{
    int64_t period = p->info.period_ns;
    if (p->have_timing) {
        int64_t limit = now + pacer_need_ns(&p->pacer) + 4 * period + 100000000LL;
        pacer_plan(&p->pacer, &p->vsync, &p->clock, now, f);
        if (f->wake_ns > limit && p->pacer.has_target) {
            p->pacer.has_target = 0;
            pacer_plan(&p->pacer, &p->vsync, &p->clock, now, f);
        }
        if (f->wake_ns <= limit) return;
    }
    memset(f, 0, sizeof *f);
    f->wake_ns = now + period;
    f->vsync_ns = f->wake_ns + pacer_need_ns(&p->pacer);
}

static void *present_main(void *arg)
{
    xr_present *p = arg;
    p->tids[p->n_tids++] = (int)syscall(SYS_gettid);
    pthread_mutex_lock(&p->mu);
    while (!p->stop) {
        pacer_frame f;
        plan(p, xr_now_ns(), &f);
        wait_until(p, f.wake_ns);
        if (p->stop) break;
        int flushing = p->flush_req;
        if (!flushing) {
            /* What pacer_wait commits: the vblank is taken, its lateness kept. */
            int64_t late = xr_now_ns() - f.wake_ns;
            if (late > p->pacer.cfg.tolerance_ns) p->st.late_wakes++;
            p->st.vblanks_skipped += f.skipped;
            p->pacer.has_target = p->have_timing;
            p->pacer.last_target = f.frame_id;
            p->pacer.last_vsync_ns = f.vsync_ns;
        }
        int k = pick(p, flushing);
        if (k < 0) {
            if (flushing) {
                p->flush_req = 0; /* nothing newer than the panel: done */
                pthread_cond_broadcast(&p->cv);
            } else {
                p->st.repeats++;
            }
            continue;
        }
        xr_present_slot *s = &p->info.slots[k];
        uint64_t seq = s->seq;
        uint64_t gone[PRESENT_FORGETS];
        uint32_t n_gone = p->n_forget;
        memcpy(gone, p->forget, n_gone * sizeof gone[0]);
        p->n_forget = 0;
        pthread_mutex_unlock(&p->mu);
        if (n_gone && p->comp) forget_imports(p, gone, n_gone);
        if (flushing) vkWaitForFences(p->info.app_device, 1, &s->fence, VK_TRUE, UINT64_MAX);
        comp_ensure(p, s->w, s->h); /* start-up (or a new eye size), not a frame's cost */
        int64_t t0 = xr_now_ns();
        int shown = 1;
        if (s->shared)
            shown = composite_shared(p, s) == 0;
        else
            composite(p, s);
        int64_t dt = xr_now_ns() - t0;
        pthread_mutex_lock(&p->mu);
        s->state = SLOT_FREE;
        if (!shown) {
            p->st.dropped++; /* its images could not be sampled */
            pthread_cond_broadcast(&p->cv);
            continue;
        }
        if (s->shared) p->st.shared++;
        p->st.composited++;
        p->st.composite_ns_total += dt;
        p->shown_seq = seq;
        pacer_report_app(&p->pacer, dt, 0);
        if (flushing && seq >= p->seq) p->flush_req = 0;
        pthread_cond_broadcast(&p->cv);
    }
    /* The CPU window ends here, while the compositor's threads still live. */
    if (p->cpu_base_ns) {
        p->st.cpu_window_s = (double)(xr_now_ns() - p->cpu_base_ns) / 1e9;
        p->st.comp_cpu_s = comp_cpu_s(p) - p->comp_cpu_base_s;
        p->st.process_cpu_s = clock_s(CLOCK_PROCESS_CPUTIME_ID) - p->process_cpu_base_s;
    }
    p->st.comp_threads = p->n_tids;
    p->st.thread_cpu_ns = (int64_t)(clock_s(CLOCK_THREAD_CPUTIME_ID) * 1e9);
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

int xr_present_start(const xr_present_info *info, xr_present **out, char *err, size_t cap)
{
    *out = NULL;
    xr_present *p = calloc(1, sizeof *p);
    if (!p) {
        snprintf(err, cap, "out of memory");
        return -1;
    }
    p->info = *info;
    const char *sh = getenv("HMD_XR_SHARE");
    p->share_off = sh && !strcmp(sh, "0");
    pacer_init(&p->pacer, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->cv, &ca);
    pthread_condattr_destroy(&ca);
    for (int i = 0; i < XR_PRESENT_SLOTS; i++) p->info.slots[i].state = SLOT_FREE;
    int rc = pthread_create(&p->thread, NULL, present_main, p);
    if (rc) {
        snprintf(err, cap, "compositor thread: %s", strerror(rc));
        pthread_cond_destroy(&p->cv);
        pthread_mutex_destroy(&p->mu);
        free(p);
        return -1;
    }
    p->running = 1;
    *out = p;
    return 0;
}

void xr_present_set_timing(xr_present *p, const vsync_est *v, const clock_est *c)
{
    pthread_mutex_lock(&p->mu);
    p->vsync = *v;
    p->clock = *c;
    p->have_timing = 1;
    pthread_mutex_unlock(&p->mu);
}

int xr_present_begin_write(xr_present *p, int *stolen)
{
    *stolen = 0;
    pthread_mutex_lock(&p->mu);
    int k = -1;
    for (int i = 0; i < XR_PRESENT_SLOTS && k < 0; i++)
        if (p->info.slots[i].state == SLOT_FREE) k = i;
    for (int i = 0; i < XR_PRESENT_SLOTS && k < 0; i++) {
        /* None free: the oldest complete frame gives way (a drop). */
        xr_present_slot *s = &p->info.slots[i];
        if (s->state == SLOT_PENDING) {
            int oldest = 1;
            for (int j = 0; j < XR_PRESENT_SLOTS; j++)
                if (p->info.slots[j].state == SLOT_PENDING && p->info.slots[j].seq < s->seq) oldest = 0;
            if (oldest) k = i;
        }
    }
    if (k >= 0) {
        if (p->info.slots[k].state == SLOT_PENDING) {
            *stolen = 1;
            p->st.dropped++;
        }
        p->info.slots[k].state = SLOT_WRITING;
    }
    pthread_mutex_unlock(&p->mu);
    if (k < 0) return -1;
    xr_present_slot *s = &p->info.slots[k];
    if (s->submitted) {
        vkWaitForFences(p->info.app_device, 1, &s->fence, VK_TRUE, UINT64_MAX);
        vkResetFences(p->info.app_device, 1, &s->fence);
        s->submitted = 0;
    }
    s->gen++;
    return k;
}

void xr_present_end_write(xr_present *p, int slot, int ok)
{
    pthread_mutex_lock(&p->mu);
    xr_present_slot *s = &p->info.slots[slot];
    if (ok) {
        s->seq = ++p->seq;
        s->state = SLOT_PENDING;
        p->st.submitted++;
    } else {
        s->state = SLOT_FREE;
    }
    pthread_cond_broadcast(&p->cv);
    pthread_mutex_unlock(&p->mu);
}

void xr_present_flush(xr_present *p)
{
    pthread_mutex_lock(&p->mu);
    if (p->running && p->shown_seq < p->seq) {
        p->flush_req = 1;
        pthread_cond_broadcast(&p->cv);
        while (p->flush_req && !p->stop) pthread_cond_wait(&p->cv, &p->mu);
    }
    pthread_mutex_unlock(&p->mu);
}

int xr_present_share_ok(xr_present *p)
{
    pthread_mutex_lock(&p->mu);
    int ok = p->share_ok;
    pthread_mutex_unlock(&p->mu);
    return ok;
}

static int slot_names(const xr_present_slot *s, uint64_t sc_id, int image)
{
    for (int e = 0; e < 2; e++)
        if (s->shared && s->sc_id[e] == sc_id && (image < 0 || s->image[e] == (uint32_t)image)) return 1;
    return 0;
}

/* Drops the PENDING slots naming (sc_id, image: -1 any) and waits until no
 * BUSY one does, until deadline_ns (INT64_MAX: no limit). 0, or -1 when the
 * deadline passed first. Under mu. */
static int release_images(xr_present *p, uint64_t sc_id, int image, int64_t deadline_ns)
{
    struct timespec ts;
    mono_deadline(&ts, deadline_ns);
    for (;;) {
        int busy = 0;
        for (int i = 0; i < XR_PRESENT_SLOTS; i++) {
            xr_present_slot *s = &p->info.slots[i];
            if (!slot_names(s, sc_id, image)) continue;
            if (s->state == SLOT_PENDING) {
                s->state = SLOT_FREE;
                p->st.dropped++;
            } else if (s->state == SLOT_BUSY) {
                busy = 1;
            }
        }
        if (!busy || !p->running) return 0;
        if (deadline_ns == INT64_MAX)
            pthread_cond_wait(&p->cv, &p->mu);
        else if (pthread_cond_timedwait(&p->cv, &p->mu, &ts) == ETIMEDOUT)
            return -1;
    }
}

int xr_present_image_busy(xr_present *p, uint64_t sc_id, uint32_t image)
{
    pthread_mutex_lock(&p->mu);
    int busy = 0;
    for (int i = 0; i < XR_PRESENT_SLOTS; i++)
        busy |= p->info.slots[i].state == SLOT_BUSY && slot_names(&p->info.slots[i], sc_id, (int)image);
    pthread_mutex_unlock(&p->mu);
    return busy;
}

int xr_present_reclaim(xr_present *p, uint64_t sc_id, uint32_t image, int64_t timeout_ns)
{
    int64_t now = xr_now_ns();
    int64_t deadline = timeout_ns < 0 ? now : timeout_ns >= INT64_MAX - now ? INT64_MAX : now + timeout_ns;
    pthread_mutex_lock(&p->mu);
    int rc = release_images(p, sc_id, (int)image, deadline);
    pthread_mutex_unlock(&p->mu);
    return rc;
}

void xr_present_forget(xr_present *p, uint64_t sc_id)
{
    pthread_mutex_lock(&p->mu);
    release_images(p, sc_id, -1, INT64_MAX);
    if (p->n_forget < PRESENT_FORGETS) p->forget[p->n_forget++] = sc_id;
    pthread_mutex_unlock(&p->mu);
}

int64_t xr_present_need_ns(xr_present *p)
{
    pthread_mutex_lock(&p->mu);
    int64_t n = pacer_need_ns(&p->pacer);
    pthread_mutex_unlock(&p->mu);
    return n;
}

void xr_present_get_stats(xr_present *p, xr_present_stats *out)
{
    pthread_mutex_lock(&p->mu);
    *out = p->st;
    pthread_mutex_unlock(&p->mu);
}

void xr_present_stop(xr_present *p, xr_present_stats *final)
{
    if (p->running) {
        pthread_mutex_lock(&p->mu);
        p->stop = 1;
        pthread_cond_broadcast(&p->cv);
        pthread_mutex_unlock(&p->mu);
        pthread_join(p->thread, NULL);
        p->running = 0;
        if (p->comp) p->st.validation_messages += xr_comp_validation_messages(p->comp);
    }
    if (final) *final = p->st;
}

xr_comp *xr_present_comp(xr_present *p)
{
    return p->running ? NULL : p->comp;
}

uint32_t xr_present_destroy(xr_present *p)
{
    if (!p) return 0;
    xr_present_stop(p, NULL);
    for (uint32_t i = 0; i < p->n_imports; i++) xr_comp_image_free(p->comp, p->imports[i].im);
    uint32_t m = xr_comp_destroy(p->comp);
    pthread_cond_destroy(&p->cv);
    pthread_mutex_destroy(&p->mu);
    free(p);
    return m;
}
