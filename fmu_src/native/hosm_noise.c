/* hosm_core.noise: SplitMix64 and the uniform sample on [-eps, eps) of the plants'
   sigma_measured, the same doubles as UniformNoise. */
#include "hosm_model.h"

typedef struct {
    uint64_t state, seed;
    double amplitude;
} hosm_noise;

HOSM_HELPER static void hosm_noise_reset(hosm_noise *g)
{
    g->state = g->seed;
}

/* UniformNoise.draw: 0.0 when the amplitude is 0 (and nothing drawn) */
HOSM_HELPER static double hosm_noise_draw(hosm_noise *g)
{
    uint64_t z;
    if (g->amplitude == 0.0) return 0.0;
    g->state += 0x9E3779B97F4A7C15ULL;
    z = g->state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z = z ^ (z >> 31);
    return g->amplitude * (2.0 * ((double)(z >> 11) * 0x1.0p-53) - 1.0);
}

/* UniformNoise(amplitude, seed) (amplitude >= 0 and the seed 0..2^31-1: the table's
   checks, run before model_setup) */
HOSM_HELPER static void hosm_noise_setup(hosm_noise *g, double amplitude, int seed)
{
    g->amplitude = amplitude;
    g->seed = (uint64_t)seed;
    hosm_noise_reset(g);
}
