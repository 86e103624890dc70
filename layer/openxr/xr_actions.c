/*
 * xr_actions: an honest, small action system. The headset has no
 * controllers in this runtime, so bindings are checked (against the spec's
 * interaction-profile tables, xr_profiles.h) and remembered nowhere, and
 * every action state is inactive; the spec's call-order and validity errors
 * are all there.
 */
#include <stdlib.h>
#include <string.h>

#include "xr_entry.h"
#include "xr_profiles.h"

static const char *const user_paths[] = {"/user/hand/left", "/user/hand/right", "/user/head", "/user/gamepad",
                                         "/user/treadmill"};

/* An action or action set name: NAME_INVALID when empty (or unterminated),
 * PATH_FORMAT_INVALID when it is not a well-formed path element. */
static XrResult name_check(const char *s, size_t cap)
{
    if (!memchr(s, 0, cap) || !s[0]) return XR_ERROR_NAME_INVALID;
    for (; *s; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= '0' && *s <= '9') || *s == '-' || *s == '_' || *s == '.'))
            return XR_ERROR_PATH_FORMAT_INVALID;
    return XR_SUCCESS;
}

/* A subaction path given to a state query, a haptic call or an action
 * space: NULL_PATH means all; otherwise it must be a path (PATH_INVALID)
 * the action was created with (PATH_UNSUPPORTED). */
static XrResult subaction_check(const xr_action *a, XrPath p)
{
    if (p == XR_NULL_PATH) return XR_SUCCESS;
    if (!xr_path_string(a->set->inst, p)) return XR_ERROR_PATH_INVALID;
    for (uint32_t i = 0; i < a->n_subaction; i++)
        if (a->subaction[i] == p) return XR_SUCCESS;
    return XR_ERROR_PATH_UNSUPPORTED;
}

static int localized_valid(const char *s, size_t cap)
{
    return memchr(s, 0, cap) && s[0];
}

/* ---- action sets and actions ---- */

static void action_free(xr_action *a)
{
    xr_handle_release(&xr_handles, a->handle, XR_HT_ACTION);
    free(a);
}

static void action_set_free(xr_action_set *as)
{
    while (as->actions) {
        xr_action *a = as->actions;
        as->actions = a->next;
        action_free(a);
    }
    xr_handle_release(&xr_handles, as->handle, XR_HT_ACTION_SET);
    free(as);
}

void xr_action_sets_free(xr_instance *inst)
{
    while (inst->action_sets) {
        xr_action_set *as = inst->action_sets;
        inst->action_sets = as->next;
        action_set_free(as);
    }
}

XrResult hxr_CreateActionSet(XrInstance h, const XrActionSetCreateInfo *ci, XrActionSet *out)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!ci || !out || ci->type != XR_TYPE_ACTION_SET_CREATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    XrResult r = name_check(ci->actionSetName, sizeof ci->actionSetName);
    if (r != XR_SUCCESS) return r;
    if (!localized_valid(ci->localizedActionSetName, sizeof ci->localizedActionSetName))
        return XR_ERROR_LOCALIZED_NAME_INVALID;
    for (xr_action_set *as = inst->action_sets; as; as = as->next) {
        if (!strcmp(as->name, ci->actionSetName)) return XR_ERROR_NAME_DUPLICATED;
        if (!strcmp(as->localized, ci->localizedActionSetName)) return XR_ERROR_LOCALIZED_NAME_DUPLICATED;
    }
    xr_action_set *as = calloc(1, sizeof *as);
    if (!as) return XR_ERROR_OUT_OF_MEMORY;
    as->inst = inst;
    memcpy(as->name, ci->actionSetName, sizeof as->name);
    memcpy(as->localized, ci->localizedActionSetName, sizeof as->localized);
    as->priority = ci->priority;
    if (!(as->handle = xr_handle_new(&xr_handles, XR_HT_ACTION_SET, as))) {
        free(as);
        return XR_ERROR_LIMIT_REACHED;
    }
    as->next = inst->action_sets;
    inst->action_sets = as;
    *out = (XrActionSet)(uintptr_t)as->handle;
    return XR_SUCCESS;
}

XrResult hxr_DestroyActionSet(XrActionSet h)
{
    XR_GUARD;
    xr_action_set *as = xr_get(XR_H(h), XR_HT_ACTION_SET);
    if (!as) return XR_ERROR_HANDLE_INVALID;
    for (xr_action_set **p = &as->inst->action_sets; *p; p = &(*p)->next)
        if (*p == as) {
            *p = as->next;
            break;
        }
    action_set_free(as);
    return XR_SUCCESS;
}

XrResult hxr_CreateAction(XrActionSet h, const XrActionCreateInfo *ci, XrAction *out)
{
    XR_GUARD;
    xr_action_set *as = xr_get(XR_H(h), XR_HT_ACTION_SET);
    if (!as) return XR_ERROR_HANDLE_INVALID;
    if (!ci || !out || ci->type != XR_TYPE_ACTION_CREATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    if (as->attached) return XR_ERROR_ACTIONSETS_ALREADY_ATTACHED;
    XrResult r = name_check(ci->actionName, sizeof ci->actionName);
    if (r != XR_SUCCESS) return r;
    if (!localized_valid(ci->localizedActionName, sizeof ci->localizedActionName)) return XR_ERROR_LOCALIZED_NAME_INVALID;
    switch (ci->actionType) {
    case XR_ACTION_TYPE_BOOLEAN_INPUT: case XR_ACTION_TYPE_FLOAT_INPUT: case XR_ACTION_TYPE_VECTOR2F_INPUT:
    case XR_ACTION_TYPE_POSE_INPUT: case XR_ACTION_TYPE_VIBRATION_OUTPUT: break;
    default: return XR_ERROR_VALIDATION_FAILURE;
    }
    if (ci->countSubactionPaths > 8 || (ci->countSubactionPaths && !ci->subactionPaths)) return XR_ERROR_PATH_UNSUPPORTED;
    for (uint32_t i = 0; i < ci->countSubactionPaths; i++) {
        const char *p = xr_path_string(as->inst, ci->subactionPaths[i]);
        if (!p) return XR_ERROR_PATH_INVALID;
        int ok = 0;
        for (size_t u = 0; u < sizeof user_paths / sizeof user_paths[0]; u++) ok |= !strcmp(p, user_paths[u]);
        if (!ok) return XR_ERROR_PATH_UNSUPPORTED;
        for (uint32_t j = 0; j < i; j++)
            if (ci->subactionPaths[j] == ci->subactionPaths[i]) return XR_ERROR_PATH_UNSUPPORTED;
    }
    for (xr_action *a = as->actions; a; a = a->next) {
        if (!strcmp(a->name, ci->actionName)) return XR_ERROR_NAME_DUPLICATED;
        if (!strcmp(a->localized, ci->localizedActionName)) return XR_ERROR_LOCALIZED_NAME_DUPLICATED;
    }
    xr_action *a = calloc(1, sizeof *a);
    if (!a) return XR_ERROR_OUT_OF_MEMORY;
    a->set = as;
    memcpy(a->name, ci->actionName, sizeof a->name);
    memcpy(a->localized, ci->localizedActionName, sizeof a->localized);
    a->type = ci->actionType;
    a->n_subaction = ci->countSubactionPaths;
    if (a->n_subaction) memcpy(a->subaction, ci->subactionPaths, a->n_subaction * sizeof(XrPath));
    if (!(a->handle = xr_handle_new(&xr_handles, XR_HT_ACTION, a))) {
        free(a);
        return XR_ERROR_LIMIT_REACHED;
    }
    a->next = as->actions;
    as->actions = a;
    *out = (XrAction)(uintptr_t)a->handle;
    return XR_SUCCESS;
}

XrResult hxr_DestroyAction(XrAction h)
{
    XR_GUARD;
    xr_action *a = xr_get(XR_H(h), XR_HT_ACTION);
    if (!a) return XR_ERROR_HANDLE_INVALID;
    for (xr_action **p = &a->set->actions; *p; p = &(*p)->next)
        if (*p == a) {
            *p = a->next;
            break;
        }
    action_free(a);
    return XR_SUCCESS;
}

/* ---- bindings and attachment ---- */

XrResult hxr_SuggestInteractionProfileBindings(XrInstance h, const XrInteractionProfileSuggestedBinding *sb)
{
    XR_GUARD;
    xr_instance *inst = xr_instance_get(h);
    if (!inst) return XR_ERROR_HANDLE_INVALID;
    if (!sb || sb->type != XR_TYPE_INTERACTION_PROFILE_SUGGESTED_BINDING || sb->countSuggestedBindings == 0 ||
        !sb->suggestedBindings)
        return XR_ERROR_VALIDATION_FAILURE;
    const char *prof = xr_path_string(inst, sb->interactionProfile);
    if (!prof) return XR_ERROR_PATH_INVALID;
    const xr_profile *ip = xr_profile_find(prof);
    if (!ip) return XR_ERROR_PATH_UNSUPPORTED;
    for (uint32_t i = 0; i < sb->countSuggestedBindings; i++) {
        xr_action *a = xr_get(XR_H(sb->suggestedBindings[i].action), XR_HT_ACTION);
        if (!a) return XR_ERROR_HANDLE_INVALID;
        if (a->set->attached) return XR_ERROR_ACTIONSETS_ALREADY_ATTACHED;
        const char *b = xr_path_string(inst, sb->suggestedBindings[i].binding);
        if (!b) return XR_ERROR_PATH_INVALID;
        if (!xr_profile_binding_ok(ip, b, xr_instance_has, inst)) return XR_ERROR_PATH_UNSUPPORTED;
    }
    return XR_SUCCESS;
}

XrResult hxr_AttachSessionActionSets(XrSession h, const XrSessionActionSetsAttachInfo *ai)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!ai || ai->type != XR_TYPE_SESSION_ACTION_SETS_ATTACH_INFO || ai->countActionSets == 0 || !ai->actionSets)
        return XR_ERROR_VALIDATION_FAILURE;
    if (s->actions_attached) return XR_ERROR_ACTIONSETS_ALREADY_ATTACHED;
    for (uint32_t i = 0; i < ai->countActionSets; i++)
        if (!xr_get(XR_H(ai->actionSets[i]), XR_HT_ACTION_SET)) return XR_ERROR_HANDLE_INVALID;
    for (uint32_t i = 0; i < ai->countActionSets; i++)
        ((xr_action_set *)xr_get(XR_H(ai->actionSets[i]), XR_HT_ACTION_SET))->attached = 1;
    s->actions_attached = 1;
    return XR_SUCCESS;
}

XrResult hxr_GetCurrentInteractionProfile(XrSession h, XrPath top, XrInteractionProfileState *st)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!st || st->type != XR_TYPE_INTERACTION_PROFILE_STATE) return XR_ERROR_VALIDATION_FAILURE;
    if (!s->actions_attached) return XR_ERROR_ACTIONSET_NOT_ATTACHED;
    const char *p = xr_path_string(s->inst, top);
    if (!p) return XR_ERROR_PATH_INVALID;
    int ok = 0;
    for (size_t u = 0; u < sizeof user_paths / sizeof user_paths[0]; u++) ok |= !strcmp(p, user_paths[u]);
    if (!ok) return XR_ERROR_PATH_UNSUPPORTED;
    st->interactionProfile = XR_NULL_PATH; /* nothing is bound: no controllers */
    return XR_SUCCESS;
}

/* ---- states ---- */

static XrResult state_action(xr_session **s, XrSession h, const XrActionStateGetInfo *gi, XrActionType want,
                             void *state, XrStructureType state_type)
{
    *s = xr_session_get(h);
    if (!*s) return XR_ERROR_HANDLE_INVALID;
    if (!gi || !state || gi->type != XR_TYPE_ACTION_STATE_GET_INFO ||
        ((XrBaseOutStructure *)state)->type != state_type)
        return XR_ERROR_VALIDATION_FAILURE;
    xr_action *a = xr_get(XR_H(gi->action), XR_HT_ACTION);
    if (!a) return XR_ERROR_HANDLE_INVALID;
    if (!a->set->attached) return XR_ERROR_ACTIONSET_NOT_ATTACHED;
    if (a->type != want) return XR_ERROR_ACTION_TYPE_MISMATCH;
    return subaction_check(a, gi->subactionPath);
}

XrResult hxr_GetActionStateBoolean(XrSession h, const XrActionStateGetInfo *gi, XrActionStateBoolean *st)
{
    XR_GUARD;
    xr_session *s;
    XrResult r = state_action(&s, h, gi, XR_ACTION_TYPE_BOOLEAN_INPUT, st, XR_TYPE_ACTION_STATE_BOOLEAN);
    if (r != XR_SUCCESS) return r;
    st->currentState = XR_FALSE;
    st->changedSinceLastSync = XR_FALSE;
    st->lastChangeTime = 0;
    st->isActive = XR_FALSE;
    return XR_SUCCESS;
}

XrResult hxr_GetActionStateFloat(XrSession h, const XrActionStateGetInfo *gi, XrActionStateFloat *st)
{
    XR_GUARD;
    xr_session *s;
    XrResult r = state_action(&s, h, gi, XR_ACTION_TYPE_FLOAT_INPUT, st, XR_TYPE_ACTION_STATE_FLOAT);
    if (r != XR_SUCCESS) return r;
    st->currentState = 0;
    st->changedSinceLastSync = XR_FALSE;
    st->lastChangeTime = 0;
    st->isActive = XR_FALSE;
    return XR_SUCCESS;
}

XrResult hxr_GetActionStateVector2f(XrSession h, const XrActionStateGetInfo *gi, XrActionStateVector2f *st)
{
    XR_GUARD;
    xr_session *s;
    XrResult r = state_action(&s, h, gi, XR_ACTION_TYPE_VECTOR2F_INPUT, st, XR_TYPE_ACTION_STATE_VECTOR2F);
    if (r != XR_SUCCESS) return r;
    st->currentState.x = st->currentState.y = 0;
    st->changedSinceLastSync = XR_FALSE;
    st->lastChangeTime = 0;
    st->isActive = XR_FALSE;
    return XR_SUCCESS;
}

XrResult hxr_GetActionStatePose(XrSession h, const XrActionStateGetInfo *gi, XrActionStatePose *st)
{
    XR_GUARD;
    xr_session *s;
    XrResult r = state_action(&s, h, gi, XR_ACTION_TYPE_POSE_INPUT, st, XR_TYPE_ACTION_STATE_POSE);
    if (r != XR_SUCCESS) return r;
    st->isActive = XR_FALSE;
    return XR_SUCCESS;
}

XrResult hxr_SyncActions(XrSession h, const XrActionsSyncInfo *si)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!si || si->type != XR_TYPE_ACTIONS_SYNC_INFO || (si->countActiveActionSets && !si->activeActionSets))
        return XR_ERROR_VALIDATION_FAILURE;
    for (uint32_t i = 0; i < si->countActiveActionSets; i++) {
        xr_action_set *as = xr_get(XR_H(si->activeActionSets[i].actionSet), XR_HT_ACTION_SET);
        if (!as) return XR_ERROR_HANDLE_INVALID;
        if (!as->attached) return XR_ERROR_ACTIONSET_NOT_ATTACHED;
        XrPath sp = si->activeActionSets[i].subactionPath;
        if (sp == XR_NULL_PATH) continue;
        if (!xr_path_string(s->inst, sp)) return XR_ERROR_PATH_INVALID;
        int declared = 0;
        for (xr_action *a = as->actions; a && !declared; a = a->next) declared = subaction_check(a, sp) == XR_SUCCESS;
        if (!declared) return XR_ERROR_PATH_UNSUPPORTED;
    }
    if (s->sm.lost) return XR_SESSION_LOSS_PENDING;
    if (s->sm.state != XR_SESSION_STATE_FOCUSED) return XR_SESSION_NOT_FOCUSED;
    return XR_SUCCESS;
}

XrResult hxr_EnumerateBoundSourcesForAction(XrSession h, const XrBoundSourcesForActionEnumerateInfo *ei, uint32_t cap,
                                            uint32_t *count, XrPath *sources)
{
    XR_GUARD;
    (void)cap;
    (void)sources;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!ei || !count || ei->type != XR_TYPE_BOUND_SOURCES_FOR_ACTION_ENUMERATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    xr_action *a = xr_get(XR_H(ei->action), XR_HT_ACTION);
    if (!a) return XR_ERROR_HANDLE_INVALID;
    if (!a->set->attached) return XR_ERROR_ACTIONSET_NOT_ATTACHED;
    *count = 0;
    return XR_SUCCESS;
}

XrResult hxr_GetInputSourceLocalizedName(XrSession h, const XrInputSourceLocalizedNameGetInfo *gi, uint32_t cap,
                                         uint32_t *count, char *buf)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!gi || !count || gi->type != XR_TYPE_INPUT_SOURCE_LOCALIZED_NAME_GET_INFO || gi->whichComponents == 0)
        return XR_ERROR_VALIDATION_FAILURE;
    if (!s->actions_attached) return XR_ERROR_ACTIONSET_NOT_ATTACHED;
    const char *p = xr_path_string(s->inst, gi->sourcePath);
    if (!p) return XR_ERROR_PATH_INVALID;
    return xr_two_call_string(p, cap, count, buf);
}

static XrResult haptic_action(XrSession h, const XrHapticActionInfo *hi)
{
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!hi || hi->type != XR_TYPE_HAPTIC_ACTION_INFO) return XR_ERROR_VALIDATION_FAILURE;
    xr_action *a = xr_get(XR_H(hi->action), XR_HT_ACTION);
    if (!a) return XR_ERROR_HANDLE_INVALID;
    if (!a->set->attached) return XR_ERROR_ACTIONSET_NOT_ATTACHED;
    if (a->type != XR_ACTION_TYPE_VIBRATION_OUTPUT) return XR_ERROR_ACTION_TYPE_MISMATCH;
    XrResult r = subaction_check(a, hi->subactionPath);
    if (r != XR_SUCCESS) return r;
    if (s->sm.state != XR_SESSION_STATE_FOCUSED) return XR_SESSION_NOT_FOCUSED;
    return XR_SUCCESS;
}

XrResult hxr_ApplyHapticFeedback(XrSession h, const XrHapticActionInfo *hi, const XrHapticBaseHeader *fb)
{
    XR_GUARD;
    XrResult r = haptic_action(h, hi);
    if (r < 0) return r;
    if (!fb || fb->type != XR_TYPE_HAPTIC_VIBRATION) return XR_ERROR_VALIDATION_FAILURE;
    return r; /* nothing to vibrate */
}

XrResult hxr_StopHapticFeedback(XrSession h, const XrHapticActionInfo *hi)
{
    XR_GUARD;
    return haptic_action(h, hi);
}

XrResult xr_action_space_create(xr_session *s, const XrActionSpaceCreateInfo *ci, XrSpace *out);

XrResult hxr_CreateActionSpace(XrSession h, const XrActionSpaceCreateInfo *ci, XrSpace *out)
{
    XR_GUARD;
    xr_session *s = xr_session_get(h);
    if (!s) return XR_ERROR_HANDLE_INVALID;
    if (!ci || !out || ci->type != XR_TYPE_ACTION_SPACE_CREATE_INFO) return XR_ERROR_VALIDATION_FAILURE;
    xr_action *a = xr_get(XR_H(ci->action), XR_HT_ACTION);
    if (!a) return XR_ERROR_HANDLE_INVALID;
    if (a->type != XR_ACTION_TYPE_POSE_INPUT) return XR_ERROR_ACTION_TYPE_MISMATCH;
    XrResult r = subaction_check(a, ci->subactionPath);
    if (r != XR_SUCCESS) return r;
    return xr_action_space_create(s, ci, out);
}
