light l(float i = 1) { illuminate(P, vector (0,0,1), 0.5) { Cl = i / (L . L); } solar() Cl = 0; }
