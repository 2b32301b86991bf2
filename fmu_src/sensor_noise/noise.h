/* Counter-based Gaussian noise: sample k of a channel is a pure function of (seed, channel, k),
   computed with integer hashing and IEEE basic arithmetic only (no libm transcendentals), so
   the same arguments give the same bits on every platform. */
#ifndef NOISE_H
#define NOISE_H

#include <stdint.h>

/* A 64-bit mixing hash of (seed, channel, k, draw): SplitMix64's finaliser applied to a
   combination of the arguments. */
uint64_t noise_hash(int32_t seed, uint32_t channel, int64_t k, uint32_t draw);

/* A standard normal sample for (seed, channel, k) by the Box-Muller transform. */
double noise_gaussian(int32_t seed, uint32_t channel, int64_t k);

/* Natural logarithm and cosine of 2*pi*u from +, -, *, / only (and exact frexp/ldexp). */
double noise_log(double x);
double noise_cos_2pi(double u);

#endif
