/*
 * The optics tests' headsets: 0 the synthesised Vive, 1 a hand-written
 * Index config, 2 and 3 the real captures' configs (from $HMD_CAPTURES;
 * 0 is returned, with a message, when they are absent). Include after
 * cmocka.h.
 */
#ifndef HMD_TESTS_OPTICS_LOAD_H
#define HMD_TESTS_OPTICS_LOAD_H

#include "optics_fixtures.h"

static int load(vive_device_desc *d, int which, const char **name)
{
    char err[512] = "", path[1024];
    hmd_result r;
    static const char *names[4] = {"synth vive", "hand index", "vive_cal.pcap.gz",
                                   "index-yank-up-down.rec.gz"};
    *name = names[which];
    if (which == 0)
        r = optics_fixture_vive_synth(d, err, sizeof err);
    else if (which == 1)
        r = optics_fixture_index_hand(d, err, sizeof err);
    else
        r = optics_fixture_from_capture(optics_fixture_capture_path(path, sizeof path, names[which]),
                                        d, err, sizeof err);
    if (r == HMD_ERROR_IO) {
        print_message("captures not found (%s): skipping\n", err);
        return 0;
    }
    if (r != HMD_SUCCESS)
        fail_msg("%s: %s", *name, err);
    return 1;
}

#endif
