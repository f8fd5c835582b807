/* real.h - the real type of one instantiation of the runtime's geometry code.
 *
 * The code that handles rays and points (camera.c, scratch.c, shade.c) is written once
 * over REAL and compiled twice: as itself for f32 frames (REAL float: the code of ABI
 * 2, instruction for instruction) and, through camera_f64.c, scratch_f64.c and
 * shade_f64.c (which define RUNTIME_F64 and include it), for f64 frames (REAL double,
 * on sdfc_rays_f64 / sdfc_points_f64). R_(name) names an instantiation's own types and
 * functions: name in f32, name_f64 in f64. Colours, weights and the image stay float in
 * both; only geometry is REAL.
 *
 * No include guard: render.h includes it with REAL_BITS 32, then 64, to declare both
 * instantiations' types, and last without REAL_BITS, which selects the translation
 * unit's own (64 where RUNTIME_F64 is defined, else 32).
 */
#undef REAL
#undef R_
#undef RAYS_T
#undef POINTS_T
#undef SQRT_R
#undef REAL_IS_F64

#if defined(REAL_BITS) ? REAL_BITS == 64 : defined(RUNTIME_F64)
#define REAL double
#define R_(name) name##_f64
#define RAYS_T sdfc_rays_f64
#define POINTS_T sdfc_points_f64
#define SQRT_R sqrt
#define REAL_IS_F64 1
#else
#define REAL float
#define R_(name) name
#define RAYS_T sdfc_rays
#define POINTS_T sdfc_points
#define SQRT_R sqrtf
#define REAL_IS_F64 0
#endif
