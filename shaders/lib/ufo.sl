/* ufo.sl: the "UFO" displacement of Heidrich & Seidel 1998 (Fig. 8), applied to
 * a sphere. The profile is a function of t (0 at the bottom pole, 1 at the
 * top): the sphere is squashed into a saucer, a sharp flange sticks out at the
 * equator, a cockpit dome bulges on top, and fine rings run around the hull.
 * The paper does not print the shader; this approximates the picture. */
displacement ufo(float Km = 1; float flatten = 0.45; float rim = 0.3;
                 float rim_width = 0.06; float dome = 0.35; float dome_start = 0.82;
                 float ring_freq = 80; float ring_depth = 0.008)
{
    float d = abs(t - 0.5);
    /* saucer: pull the hull in towards the equatorial plane */
    float h = -flatten * smoothstep(0.05, 0.5, d);
    /* the flange around the equator */
    h += rim * (1 - smoothstep(0, rim_width, d));
    /* the cockpit dome on top */
    if (t > dome_start) {
        float x = (t - dome_start) / (1 - dome_start);
        h += dome * sqrt(x * (2 - x));
    } else {
        /* rings on the hull, fading out towards the rim */
        h -= ring_depth * abs(sin(ring_freq * t)) * smoothstep(rim_width, 2 * rim_width, d);
    }
    P += Km * h * normalize(N);
    N = calculatenormal(P);
}
