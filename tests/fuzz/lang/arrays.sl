float total(float w[]) {
  float s = 0, i;
  for (i = 0; i < arraylength(w); i += 1) s += w[i];
  return s;
}
void fill(output float a[]; float v) { float i; for (i = 0; i < arraylength(a); i += 1) a[i] = v; }
void bump(output float x) { x += 1; }
displacement d(float w[4] = {0.1, 0.2, 0.3, 0.4}; varying point q[2] = {(0, 0, 1), 0};
               uniform string names[] = {"a", "b"}) {
  float a[3] = {1, 2, 3}, b[3];
  fill(b, 2);
  b = a;
  a[u * 3] += w[1];
  a[0]++;
  bump(a[v * 2]);
  setcomp(q[1], 0, a[2]);
  float h = spline(u, w) + spline("linear", v, a) + total(w) + total(a);
  point c = spline(u, q[0], q[1], q[0], q[1]) + spline("bezier", v, q[0], q[1], q[0], q[1]);
  P += h * normalize(N) + c * arraylength(names) + q[u * 2] * a[v * 2.999];
}
