/* terrain_color.sl: a diffuse surface coloured by a texture map. */
surface terrain_color(string colormap = ""; float Ka = 1; float Kd = 1)
{
    normal Nf = faceforward(normalize(N), I);
    color c = color texture(colormap, s, t);
    Oi = Os;
    Ci = Os * c * (Ka * ambient() + Kd * diffuse(Nf));
}
