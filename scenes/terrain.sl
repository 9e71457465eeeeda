/* terrain.sl: a height field read from a texture, the RSL way: the file
   name is a string parameter, and s, t (the defaults) pick the texel. */
displacement terrain(string heightmap = ""; float Km = 0.25)
{
    float h = texture(heightmap, s, t, "wrap", "clamp");
    P += Km * h * normalize(N);
    N = calculatenormal(P);
}
