/*
 * clock_ticks: exact conversions between the headset's 48 MHz ticks and
 * nanoseconds, with no floating point and no overflow.
 *
 * 1 tick = 1e9/48e6 ns = 125/6 ns. The naive ticks*1e9/48e6 in int64 overflows
 * after 9.2e9 ticks (192 s of device time); ticks*125 overflows after 2^63/125
 * ticks. Splitting ticks = 6q + r gives ticks*125/6 = 125q + 125r/6, exact for
 * every tick count below 4.4e17 (290 years) and rounded to the nearest ns.
 *
 * Units: ticks are device ticks (uint64_t unwrapped, or int64_t differences);
 * ns are nanoseconds on the device's nominal clock (no skew applied).
 * Thread rules: pure functions. Cost: a division and a few multiplies.
 */
#ifndef HMD_TIMING_CLOCK_TICKS_H
#define HMD_TIMING_CLOCK_TICKS_H

#include <stdint.h>

#define CLOCK_TICK_HZ 48000000LL
#define CLOCK_NS_PER_TICK_NUM 125 /* ns per tick = 125/6 */
#define CLOCK_NS_PER_TICK_DEN 6

/* ticks -> ns, rounded to nearest (ties up). */
static inline int64_t clock_ticks_to_ns(uint64_t ticks)
{
    uint64_t q = ticks / 6u, r = ticks % 6u;
    return (int64_t)(q * 125u + (r * 125u + 3u) / 6u);
}

/* Signed tick difference -> ns (symmetric rounding, so -x maps to -f(x)). */
static inline int64_t clock_dticks_to_ns(int64_t dticks)
{
    if (dticks < 0) return -clock_ticks_to_ns((uint64_t)0 - (uint64_t)dticks);
    return clock_ticks_to_ns((uint64_t)dticks);
}

/* ns (>= 0) -> ticks, rounded to nearest. */
static inline uint64_t clock_ns_to_ticks(int64_t ns)
{
    if (ns <= 0) return 0;
    uint64_t u = (uint64_t)ns, q = u / 125u, r = u % 125u;
    return q * 6u + (r * 6u + 62u) / 125u;
}

/* Signed ns difference -> signed ticks, rounded symmetrically. */
static inline int64_t clock_dns_to_ticks(int64_t dns)
{
    if (dns == INT64_MIN) dns++; /* -INT64_MIN does not exist */
    if (dns < 0) return -(int64_t)clock_ns_to_ticks(-dns);
    return (int64_t)clock_ns_to_ticks(dns);
}

#endif
