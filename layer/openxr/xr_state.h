/*
 * xr_state: the session life cycle of OpenXR 1.0 (spec 9.3), as a pure state
 * machine so it can be tested without a device or a graphics API.
 *
 *   create ─► IDLE ─► READY ──xrBeginSession──► (running)
 *   first xrWaitFrame ─► SYNCHRONIZED; first xrEndFrame ─► VISIBLE ─► FOCUSED
 *   xrRequestExitSession ─► (FOCUSED ─► VISIBLE ─►) SYNCHRONIZED ─► STOPPING
 *   xrEndSession in STOPPING ─► IDLE ─► EXITING (exit asked or device lost)
 *                                      └► READY (otherwise: may begin again)
 *   device gone ─► LOSS_PENDING, from any state, once.
 *
 * `state` changes when a transition is queued, so the checks below see what
 * the app will see once it has polled its events (the runtime queues them
 * in order, the app cannot act on a state it has not been told about except
 * by racing, and the spec permits either answer then).
 * Thread rules: none of its own (the runtime's lock).
 */
#ifndef HMD_XR_STATE_H
#define HMD_XR_STATE_H

#include <openxr/openxr.h>

#define XR_SM_PENDING_MAX 16

typedef struct xr_sm {
    XrSessionState state;
    int running;         /* between a successful xrBeginSession and xrEndSession */
    int exit_requested;
    int lost;
    int frame_waited;    /* a xrWaitFrame since begin */
    XrSessionState pending[XR_SM_PENDING_MAX]; /* queued, not yet taken */
    int n_pending;
} xr_sm;

/* State after xrCreateSession: IDLE then READY queued. */
void xr_sm_init(xr_sm *sm);
/* Takes the oldest queued transition; 0 when none. */
int xr_sm_take(xr_sm *sm, XrSessionState *out);

XrResult xr_sm_begin(xr_sm *sm);
XrResult xr_sm_end(xr_sm *sm);
XrResult xr_sm_request_exit(xr_sm *sm);
/* Frame hooks: both no-ops when not running. */
void xr_sm_on_wait_frame(xr_sm *sm);
void xr_sm_on_end_frame(xr_sm *sm);
/* The device went away. */
void xr_sm_lose(xr_sm *sm);
/* Running and neither exiting nor lost: the frame functions may be used. */
int xr_sm_should_render(const xr_sm *sm);

#endif
