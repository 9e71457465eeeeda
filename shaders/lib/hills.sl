/* hills.sl: a gentle, smooth bump field, the kind of displacement a user
 * renders every day (rolling terrain, a worn surface): a few octaves of
 * low-frequency signed Perlin noise over texture space (s, t), each octave
 * twice the frequency and half the amplitude of the last. P moves along the
 * normal, and N is recomputed from the displaced surface. */
displacement hills(float Km = 0.06; float freq = 3; float octaves = 2)
{
    float h = 0, amp = 1, f = freq, i;
    for (i = 0; i < octaves; i += 1) {
        h += amp * snoise(s * f, t * f);
        amp *= 0.5;
        f *= 2;
    }
    P += Km * h * normalize(N);
    N = calculatenormal(P);
}
