/* wave.sl: a planar wave with exponential decay (Heidrich & Seidel 1998,
 * Fig. 1). Circular ripples spread from the centre (cs, ct) in texture space;
 * their amplitude decays exponentially with the distance from it. P moves along
 * the normal, and N is recomputed from the displaced surface. */
#include "relief.h"

displacement wave(float Km = 0.05; float freq = 30; float decay = 3;
                  float cs = 0.5, ct = 0.5)
{
    float dist = relief_radial_dist(s, t, cs, ct);
    P += Km * exp(-decay * dist) * sin(freq * dist) * normalize(N);
    N = calculatenormal(P);
}
