/* The reader thread: for a live headset or a real-time replay, a library
 * thread reads reports as they arrive, so samples are fused and vsyncs
 * counted even while the application is busy elsewhere. It reads without
 * the device lock (a read may block for READER_SLICE_MS) and takes the
 * lock only to decode what it read. */
#include "api_internal.h"

#define READER_SLICE_MS 10

static void *api_reader_main(void *arg)
{
    api_device *dev = arg;
    uint8_t buf[TRANSPORT_REPORT_MAX];
    for (;;) {
        pthread_mutex_lock(&dev->lock);
        int stop = dev->reader_stop || dev->ended || dev->pending_error != HMD_SUCCESS;
        pthread_mutex_unlock(&dev->lock);
        if (stop)
            break;
        size_t len = 0;
        int64_t arrival_ns = 0;
        /* Only this thread touches the transport while it runs. */
        hmd_result r = transport_read_input(dev->transport, READER_SLICE_MS, buf, sizeof buf, &len,
                                            &arrival_ns);
        if (r == HMD_TIMEOUT)
            continue;
        pthread_mutex_lock(&dev->lock);
        r = api_device_dispatch(dev, r, buf, len, arrival_ns);
        if (r == HMD_END_OF_STREAM)
            dev->ended = 1;
        else if (r < 0)
            dev->pending_error = r;
        pthread_cond_broadcast(&dev->samples_ready);
        pthread_mutex_unlock(&dev->lock);
    }
    pthread_mutex_lock(&dev->lock);
    pthread_cond_broadcast(&dev->samples_ready); /* wake readers waiting for more */
    pthread_mutex_unlock(&dev->lock);
    return NULL;
}

hmd_result api_reader_start(api_device *dev)
{
    dev->reader_stop = 0;
    if (pthread_create(&dev->reader, NULL, api_reader_main, dev) != 0)
        return api_fail(dev->ctx, HMD_ERROR_OUT_OF_MEMORY, "%s: cannot start the reader thread",
                        dev->transport->name);
    dev->reader_running = 1;
    return HMD_SUCCESS;
}

void api_reader_stop(api_device *dev)
{
    if (!dev->reader_running)
        return;
    pthread_mutex_lock(&dev->lock);
    dev->reader_stop = 1;
    pthread_mutex_unlock(&dev->lock);
    pthread_join(dev->reader, NULL);
    dev->reader_running = 0;
}
