/* camera_f64.c - camera.c for f64 frames: REAL is double (real.h). */
#define RUNTIME_F64 1
#include "camera.c"
