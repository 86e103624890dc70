/*
 * synth_rng: the synthesiser's seeded random numbers (xoshiro256**).
 *
 * State lives in the struct, so every stream (USB delays, sensor noise, …)
 * has its own and adding draws to one never shifts another: a capture stays
 * byte-identical for a seed as long as each stream's use is unchanged.
 */
#ifndef HMD_TOOLS_SYNTH_RNG_H
#define HMD_TOOLS_SYNTH_RNG_H

#include <stdint.h>

typedef struct synth_rng {
    uint64_t s[4];
    int has_spare;
    double spare;
} synth_rng;

/* Seeds from (seed, stream): different streams of one seed are independent. */
void synth_rng_seed(synth_rng *r, uint64_t seed, uint64_t stream);
uint64_t synth_rng_u64(synth_rng *r);
double synth_rng_uniform(synth_rng *r);              /* [0, 1) */
double synth_rng_gauss(synth_rng *r);                /* N(0, 1) */
double synth_rng_exp(synth_rng *r, double mean);
/* Uniform integer in [lo, hi]. */
int64_t synth_rng_range(synth_rng *r, int64_t lo, int64_t hi);

#endif
