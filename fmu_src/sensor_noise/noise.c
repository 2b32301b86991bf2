/* See noise.h. The polynomial approximations are accurate to a few ulp, which is plenty for
   noise; what matters is that they are evaluated identically everywhere. */
#include "noise.h"

#include <math.h>

static uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

uint64_t noise_hash(int32_t seed, uint32_t channel, int64_t k, uint32_t draw)
{
    uint64_t key = mix64((uint64_t)(int64_t)seed * UINT64_C(0x9E3779B97F4A7C15) + 1u);
    uint64_t counter = ((uint64_t)k << 3) ^ ((uint64_t)channel << 1) ^ (uint64_t)draw;
    return mix64(key ^ mix64(counter + UINT64_C(0x632BE59BD9B4E019)));
}

double noise_log(double x)
{
    /* x = m 2^e with m in [sqrt(1/2), sqrt(2)); log m = 2 atanh(s), s = (m - 1)/(m + 1) */
    static const double ln2_hi = 6.93147180369123816490e-01;
    static const double ln2_lo = 1.90821492927058770002e-10;
    int e;
    double m = frexp(x, &e), s, s2, sum, term;
    int i;
    if (m < 0.70710678118654752440) {
        m *= 2.0;
        e -= 1;
    }
    s = (m - 1.0) / (m + 1.0);
    s2 = s * s;
    sum = 0.0;
    term = s;
    for (i = 1; i <= 25; i += 2) {
        sum += term / (double)i;
        term *= s2;
    }
    return (double)e * ln2_hi + ((double)e * ln2_lo + 2.0 * sum);
}

static double sin_poly(double y)
{
    /* Taylor series, |y| <= pi/4 */
    double y2 = y * y, term = y, sum = 0.0;
    int n;
    for (n = 1; n <= 21; n += 2) {
        sum += term;
        term *= -y2 / (double)((n + 1) * (n + 2));
    }
    return sum;
}

static double cos_poly(double y)
{
    double y2 = y * y, term = 1.0, sum = 0.0;
    int n;
    for (n = 0; n <= 20; n += 2) {
        sum += term;
        term *= -y2 / (double)((n + 1) * (n + 2));
    }
    return sum;
}

double noise_cos_2pi(double u)
{
    /* reduce the angle 2 pi u, u in [0, 1), by octants: exact in turns */
    static const double two_pi = 6.28318530717958647693;
    double turns = u - floor(u);
    double eighths = turns * 8.0;
    int octant = (int)floor(eighths);
    double r = (eighths - (double)octant) / 8.0; /* in [0, 1/8) turns */
    double y, c, s;
    if (octant % 2 == 1) {
        r -= 0.125; /* in [-1/8, 0) turns, measured from the next octant boundary */
        octant += 1;
    }
    y = r * two_pi;
    c = cos_poly(y);
    s = sin_poly(y);
    switch (octant % 8) {
    case 0:
        return c;
    case 2:
        return -s;
    case 4:
        return -c;
    default: /* 6 */
        return s;
    }
}

double noise_gaussian(int32_t seed, uint32_t channel, int64_t k)
{
    const double scale = 1.0 / 9007199254740992.0; /* 2^-53 */
    double u1 = (double)((noise_hash(seed, channel, k, 0) >> 11) + 1u) * scale; /* (0, 1] */
    double u2 = (double)(noise_hash(seed, channel, k, 1) >> 11) * scale;        /* [0, 1) */
    return sqrt(-2.0 * noise_log(u1)) * noise_cos_2pi(u2);
}
