/* dented.sl: dents from a fractal sum of noise (after the RenderMan "dented"
 * shader). Each octave doubles the frequency (lacunarity) and halves the
 * amplitude (gain); the sum pushes the surface inwards along the normal. */
displacement dented(float Km = 0.5; float freq = 4; float octaves = 6;
                    float lacunarity = 2; float gain = 0.5)
{
    point PP = transform("shader", P) * freq;
    float magnitude = 0, amp = 1, i;
    for (i = 0; i < octaves; i += 1) {
        magnitude += amp * abs(0.5 - noise(PP));
        PP *= lacunarity;
        amp *= gain;
    }
    P -= Km * magnitude * magnitude * normalize(N);
    N = calculatenormal(P);
}
