displacement d(float a = 1; float b = a) { float c = d(1); P = (1,2); float q = u ^ v; break; u = 1; Ci = 0; P = transform("nowhere", P); }
