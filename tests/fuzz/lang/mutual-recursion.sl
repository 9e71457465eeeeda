float f(float x) { return g(x); }
float g(float x) { return f(x); }
displacement d() { P += f(u) * N; }
