surface s(output varying color c = 1) {
	illuminance("a", P, N, PI/2) { Ci += Cl * (normalize(L) . N); }
	illuminance(P) { Ci += Cl; }
	float a = 1., b = .5e-3;
	for (a = 0; a < 3; a++) { if (a > 1) break; else continue; }
	while (b < 1) b *= 2;
	Ci = color "hsv" (0.5, 1, 1) + color noise(P) + spline("catmull-rom", u, Cs, Os, Cs, Os);
}
