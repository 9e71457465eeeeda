/* threads.sl: a screw thread (after the RenderMan Companion's "threads"
 * shader). A sine of t and s winds around a cylinder as a helix; near both
 * ends (within dampzone of t = 0 and t = 1) the thread is damped to nothing. */
displacement threads(float Km = 0.05; float frequency = 5; float phase = 0;
                     float offset = 0; float dampzone = 0.05)
{
    float magnitude = (sin(PI * 2 * (t * frequency + s + phase)) + offset) * Km;
    if (t > 1 - dampzone)
        magnitude *= (1 - t) / dampzone;
    else if (t < dampzone)
        magnitude *= t / dampzone;
    P += normalize(N) * magnitude;
    N = calculatenormal(P);
}
