/* spikes.sl: a field of very narrow, tall cones on a 10 x 10 lattice of the
 * surface's (s, t). Each cone is `width` wide at its base (in s units) and
 * `height` tall: far narrower than a pixel at the demo resolution, so a
 * tessellation of 256 x 256 misses most of them. */
displacement spikes(float width = 0.002; float height = 0.5; float count = 10)
{
    float cx = mod(s * count, 1) - 0.5, cy = mod(t * count, 1) - 0.5;
    float r = sqrt(cx * cx + cy * cy) / count;
    P += height * max(0, 1 - r / width) * normalize(N);
    N = calculatenormal(P);
}
