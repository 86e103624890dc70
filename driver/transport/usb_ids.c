/*
 * The VID:PID table of PROTOCOL.md section 1. Both the live backend (which
 * devices to open) and the replay backend (which sidecar line is the
 * headset) read it, so a new headset variant is one line here.
 */
#include "transport/transport.h"

const transport_usb_id transport_usb_ids[] = {
    {0x28de, 0x2000, TRANSPORT_ROLE_SENSORS, "Vive lighthouse FPGA (IMU, config, light capture)"},
    {0x28de, 0x2300, TRANSPORT_ROLE_SENSORS, "Vive Pro / Index sensors (IMU, config, lightcap)"},
    {0x0bb4, 0x2c87, TRANSPORT_ROLE_MAINBOARD, "Vive mainboard"},
    {0x0bb4, 0x0309, TRANSPORT_ROLE_MAINBOARD, "Vive Pro mainboard"},
    {0x28de, 0x2101, TRANSPORT_ROLE_IGNORE, "Watchman dongle (controller)"},
    {0x28de, 0x2102, TRANSPORT_ROLE_IGNORE, "Watchman dongle (controller)"},
};

const size_t transport_usb_id_count = sizeof transport_usb_ids / sizeof transport_usb_ids[0];

const transport_usb_id *transport_usb_id_find(uint16_t vid, uint16_t pid)
{
    for (size_t i = 0; i < transport_usb_id_count; i++)
        if (transport_usb_ids[i].vid == vid && transport_usb_ids[i].pid == pid)
            return &transport_usb_ids[i];
    return NULL;
}
