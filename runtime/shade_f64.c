/* shade_f64.c - shade.c for f64 frames: REAL is double (real.h). */
#define RUNTIME_F64 1
#include "shade.c"
