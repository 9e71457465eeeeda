/* relief.h: helpers and constants shared by the stock shaders.
 * Include it with #include "relief.h" (or <relief.h>); it is part of the stock
 * library every job can include. */
#ifndef RELIEF_H
#define RELIEF_H

#define RELIEF_TWO_PI 6.28318530717958647692

/* Distance of (ss, tt) from the centre (cs, ct) in texture space. */
float relief_radial_dist(float ss, tt, cs, ct) {
  float ds = ss - cs, dt = tt - ct;
  return sqrt(ds * ds + dt * dt);
}

/* A pulse of height 1 on [a, b], with smooth edges of width fuzz. */
float relief_pulse(float a, b, fuzz, x) {
  return smoothstep(a - fuzz, a, x) - smoothstep(b, b + fuzz, x);
}

/* Fractional Brownian motion: `octaves` octaves of signed noise. */
float relief_fbm(point p; float octaves, lacunarity, gain) {
  float sum = 0, amp = 1, i;
  point pp = p;
  for (i = 0; i < octaves; i += 1) {
    sum += amp * snoise(pp);
    amp *= gain;
    pp *= lacunarity;
  }
  return sum;
}

#endif /* RELIEF_H */
