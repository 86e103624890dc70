#include "xr_state.h"

#include <string.h>

static void push(xr_sm *sm, XrSessionState s)
{
    if (sm->state == s) return;
    if (sm->n_pending < XR_SM_PENDING_MAX) sm->pending[sm->n_pending++] = s;
    sm->state = s;
}

void xr_sm_init(xr_sm *sm)
{
    memset(sm, 0, sizeof *sm);
    sm->state = XR_SESSION_STATE_UNKNOWN;
    push(sm, XR_SESSION_STATE_IDLE);
    push(sm, XR_SESSION_STATE_READY);
}

int xr_sm_take(xr_sm *sm, XrSessionState *out)
{
    if (sm->n_pending == 0) return 0;
    *out = sm->pending[0];
    memmove(sm->pending, sm->pending + 1, (size_t)(sm->n_pending - 1) * sizeof sm->pending[0]);
    sm->n_pending--;
    return 1;
}

XrResult xr_sm_begin(xr_sm *sm)
{
    if (sm->lost) return XR_ERROR_SESSION_LOST;
    if (sm->running) return XR_ERROR_SESSION_RUNNING;
    if (sm->state != XR_SESSION_STATE_READY) return XR_ERROR_SESSION_NOT_READY;
    sm->running = 1;
    sm->frame_waited = 0;
    return XR_SUCCESS;
}

/* Steps down from wherever a running session is to STOPPING. */
static void step_down_to_stopping(xr_sm *sm)
{
    if (sm->state == XR_SESSION_STATE_FOCUSED) push(sm, XR_SESSION_STATE_VISIBLE);
    if (sm->state == XR_SESSION_STATE_VISIBLE || sm->state == XR_SESSION_STATE_READY)
        push(sm, XR_SESSION_STATE_SYNCHRONIZED);
    if (sm->state == XR_SESSION_STATE_SYNCHRONIZED) push(sm, XR_SESSION_STATE_STOPPING);
}

XrResult xr_sm_request_exit(xr_sm *sm)
{
    if (sm->lost) return XR_ERROR_SESSION_LOST;
    if (!sm->running) return XR_ERROR_SESSION_NOT_RUNNING;
    if (!sm->exit_requested) {
        sm->exit_requested = 1;
        step_down_to_stopping(sm);
    }
    return XR_SUCCESS;
}

XrResult xr_sm_end(xr_sm *sm)
{
    if (!sm->running) return XR_ERROR_SESSION_NOT_RUNNING;
    if (sm->state != XR_SESSION_STATE_STOPPING && !sm->lost) return XR_ERROR_SESSION_NOT_STOPPING;
    sm->running = 0;
    if (sm->lost) return XR_SUCCESS; /* LOSS_PENDING stays the last word */
    push(sm, XR_SESSION_STATE_IDLE);
    if (sm->exit_requested)
        push(sm, XR_SESSION_STATE_EXITING);
    else
        push(sm, XR_SESSION_STATE_READY);
    return XR_SUCCESS;
}

void xr_sm_on_wait_frame(xr_sm *sm)
{
    if (!sm->running || sm->lost) return;
    sm->frame_waited = 1;
    if (sm->state == XR_SESSION_STATE_READY && !sm->exit_requested)
        push(sm, XR_SESSION_STATE_SYNCHRONIZED);
}

void xr_sm_on_end_frame(xr_sm *sm)
{
    if (!sm->running || sm->lost || sm->exit_requested) return;
    if (sm->state == XR_SESSION_STATE_SYNCHRONIZED) {
        push(sm, XR_SESSION_STATE_VISIBLE);
        push(sm, XR_SESSION_STATE_FOCUSED);
    }
}

void xr_sm_lose(xr_sm *sm)
{
    if (sm->lost) return;
    sm->lost = 1;
    push(sm, XR_SESSION_STATE_LOSS_PENDING);
}

int xr_sm_should_render(const xr_sm *sm)
{
    return sm->running && !sm->lost &&
           (sm->state == XR_SESSION_STATE_VISIBLE || sm->state == XR_SESSION_STATE_FOCUSED);
}
