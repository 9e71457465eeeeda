/* wood.sl: solid wood, RenderMan style: concentric rings around the shader
 * space x axis, perturbed by noise so they wobble, with a fine grain on top
 * and a plastic-like highlight. The paper's UFO (Fig. 8) wears this one. */
#include <relief.h>

surface wood(float Ka = 1, Kd = 0.75, Ks = 0.15, roughness = 0.1;
             float ringscale = 15, swirl = 0.4, grainy = 1;
             color lightwood = color(0.69, 0.44, 0.25),
                   darkwood = color(0.35, 0.22, 0.08))
{
    point PP = transform("shader", P);
    /* wobble the rings */
    PP += swirl * vector noise(PP);
    float y = ycomp(PP), z = zcomp(PP);
    float r = sqrt(y * y + z * z) * ringscale;
    r += abs(noise(r));
    r -= floor(r);
    r = relief_pulse(0, 0.8, 0.1, r);
    color Cwood = mix(lightwood, darkwood, r);
    /* fine grain along the rings */
    Cwood *= 1 - 0.25 * grainy * smoothstep(0.55, 0.75, noise(PP * 60));

    normal Nf = faceforward(normalize(N), I);
    vector V = -normalize(I);
    Oi = Os;
    Ci = Os * (Cwood * (Ka * ambient() + Kd * diffuse(Nf)) + Ks * specular(Nf, V, roughness));
}
