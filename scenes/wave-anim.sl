/* wave-anim.sl: wave.sl's ripples travelling outwards with the shader global
 * `time` (seconds: the frame / the scene's frames.fps). `speed` is the phase
 * speed in radians per second. */
#include "relief.h"

displacement wave_anim(float Km = 0.05; float freq = 30; float decay = 3;
                       float speed = 6.2831853; float cs = 0.5, ct = 0.5)
{
    float dist = relief_radial_dist(s, t, cs, ct);
    P += Km * exp(-decay * dist) * sin(freq * dist - speed * time) * normalize(N);
    N = calculatenormal(P);
}
