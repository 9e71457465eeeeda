/*
 * bands.sl: written for relief's shader corpus (not fetched; it carries
 * relief's own licence) as a shader in the style of the corpus that uses
 * arrays the way RenderMan shaders do: a weights[] parameter summed in a
 * loop by a function that takes the array by reference, a profile drawn
 * by spline() through an array of knots, and a table of heights read at a
 * varying index and blended from one band to the next.
 *
 *   Km       amplitude
 *   freq     ripples (and bands) per unit of s
 *   weights  the amplitude of each octave of the ripples (any length)
 *   profile  the knots of the ripples' envelope across t
 *   heights  the level of each band along s + t, cycling
 */
float octaves(float w[]; float x)
{
    float i, sum = 0, f = 1;
    for (i = 0; i < arraylength(w); i += 1) {
        sum += w[i] * sin(f * x);
        f *= 2;
    }
    return sum;
}

displacement bands(float Km = 0.02; float freq = 4;
                     float weights[4] = {1, 0.5, 0.25, 0.125};
                     float profile[6] = {0, 0.2, 1, 0.7, 0.2, 0};
                     uniform float heights[3] = {0.2, 1, 0.5})
{
    float x = (s + t) * freq, band = floor(x);
    float level = mix(heights[mod(band, 3)], heights[mod(band + 1, 3)],
                      smoothstep(0, 1, x - band));
    float h = level + 0.25 * octaves(weights, 2 * PI * freq * s) * spline(t, profile);
    P += Km * h * normalize(N);
    N = calculatenormal(P);
}
