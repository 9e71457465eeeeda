#include "a.h"
displacement d() { P += f(u) * N; }
//@file a.h
#include "b.h"
float f(float x) { return g(x); }
//@file b.h
#include "a.h"
float g(float x) { return f(x); }
