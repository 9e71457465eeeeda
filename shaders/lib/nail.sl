/* nail.sl: turns a small disk into a nail standing on it (Heidrich & Seidel
 * 1998, Fig. 4). The disk is the nail's head, slightly domed; a thin shaft rises
 * from its centre and ends in a conical point. The jump at the shaft's radius is
 * a true discontinuity: the renderer reports it as a vertical wall, as RenderMan
 * does. On a disk, v runs from the rim (0) to the centre (1). */
displacement nail(float head_height = 0.05; float shaft_radius = 0.1;
                  float shaft_length = 1.5; float tip_length = 0.25)
{
    float r = 1 - v;
    float h = head_height * (1 - r * r);
    if (r < shaft_radius) {
        h += shaft_length + tip_length * (1 - r / shaft_radius);
    }
    P += h * normalize(N);
    N = calculatenormal(P);
}
