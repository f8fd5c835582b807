/* sdfc_abi.h - the one seam between generated kernels and the C runtime.
 *
 * The code generator (sdfc.compiler) emits functions with exactly these signatures and
 * reads these structs by the field offsets below; the runtime (sdfc_runtime.c) calls
 * them. Python mirrors: runtime/abi.py (ctypes; tests/runtime/test_runtime_abi.py checks
 * it against this header field by field) and compiler/abi_types.py (LLVM).
 *
 * Invariants:
 *  - All coordinates handed to kernels are camera-relative (the camera sits at the
 *    origin); the compiler folds -camera.position into every scene constant in f64.
 *  - Ray arrays are structure-of-arrays with capacity rounded up to a multiple of
 *    SDFC_MAX_WIDTH; lanes at index >= n may be read and written by kernels and hold
 *    no meaning (the runtime fills them with finished rays, t = tmax = 0, obj = -1,
 *    and points of object 0, so whole packets read defined values). Arrays start on
 *    64-byte boundaries.
 *  - Precision (sdfc_frame.precision): the geometry of rays and points (ray origins,
 *    directions, t and tmax; hit points and normals) is float in an f32 frame and
 *    double in an f64 frame, from the camera model to the normal. The structs keep one
 *    layout: sdfc_rays / sdfc_points name the f32 element types, sdfc_rays_f64 /
 *    sdfc_points_f64 the f64 ones, field for field at the same offsets (checked below).
 *    Everything else (counts, object ids, softness, visibility, occlusion, colours, the
 *    image) is the same type in both.
 *  - Kernels are pure functions of their inputs (and the compiled scene): the image
 *    does not depend on the batch size, thread count or packet boundaries.
 */
#ifndef SDFC_ABI_H
#define SDFC_ABI_H

#include <stddef.h>
#include <stdint.h>

#define SDFC_ABI_VERSION 4
#define SDFC_MAX_WIDTH 16
#define SDFC_DEFAULT_TILE 8  /* tile edge in pixels when sdfc_frame.tile <= 0 */

/* Ray kinds, the index of sdfc_stats' kind_* arrays. */
#define SDFC_KIND_PRIMARY 0
#define SDFC_KIND_SHADOW 1
#define SDFC_KIND_REFLECTION 2
#define SDFC_KINDS 3

/* Per-render counters. Kernels add to them only when compiled with stats on. */
typedef struct sdfc_stats {
    uint64_t rays_primary;
    uint64_t rays_shadow;
    uint64_t rays_reflection;
    uint64_t steps;          /* march iterations summed over rays (all ray kinds) */
    uint64_t evals;          /* object distance evaluations (one ray, one object) */
    uint64_t exhausted;      /* rays that ran out of max_steps */
    uint64_t packet_iters;   /* vector loop iterations (ray layout: packets; object layout: rays) */
    uint64_t lanes[SDFC_MAX_WIDTH + 1]; /* ray layout: iterations with k live lanes, k = 0..W */
    /* By ray kind (SDFC_KIND_*), kept by the runtime around each kernel call, so kernels
     * never see these fields: steps and evals split (they sum to the totals above; stats
     * builds only), and the thread CPU nanoseconds spent inside march/shadow kernels,
     * summed over workers (only when frame->collect: reading the clock is a system
     * call). trace_ns: CPU nanoseconds spent tracing tiles (camera, kernels, shading,
     * writing), summed over workers, so kind_ns / trace_ns is each kind's share of the
     * render and the rest is the runtime's own work. */
    uint64_t kind_steps[SDFC_KINDS];
    uint64_t kind_evals[SDFC_KINDS];
    uint64_t kind_ns[SDFC_KINDS];
    uint64_t trace_ns;
    uint64_t nodes;          /* bounding-hierarchy nodes a table walk visited (one packet, one node) */
} sdfc_stats;

/* A batch of rays. march: in t = start t, tmax; out t, obj (hit object index, or -1
 * for a miss; a ray that ran out of steps reports its nearest object).
 * shadow: in t = start t, tmax = distance to the light (the kernel stops 4 occlusion
 * thresholds short of it, so a light on a surface is not hidden by that surface); out
 * obj = -1 when the light is visible, >= 0 (an occluder) when blocked. Kernels built for
 * rays that may start at t = 0 (compiler/march.py's leave pass) may overwrite t of such a
 * ray with the t it starts marching at (a ray leaving the surface it is born on). */
typedef struct sdfc_rays {
    int32_t n;
    int32_t reserved;
    float *ox, *oy, *oz;
    float *dx, *dy, *dz;
    float *t;
    float *tmax;
    int32_t *obj;
    int32_t *steps;    /* optional, stats builds only: march iterations per ray */
    uint8_t *lowlane;  /* optional, stats builds only: 1 when the ray spent an iteration
                          in a packet with <= 25% live lanes. The runtime always passes
                          both arrays (never NULL), so kernels need not test them. */
    const double *params; /* the frame's parameter block (sdfc_frame.params); NULL
                             when the kernels were compiled without parameters */
    float cone_slope;  /* read by the cone kernel only (sdfc_cone): every ray of the
                          batch is the axis of a cone whose radius at t is
                          cone_slope * t (a bound on |t d_i - t d_axis| over the rays it
                          stands for); the kernel marches distance - cone_slope * t and
                          writes t where that stops: up to there the whole cone is free. */
    const float *softness; /* read by the soft-shadow kernel only (sdfc_soft_shadow):
                              per ray, its light's softness (0: a hard shadow) */
    float *vis;        /* written by the soft-shadow kernel only: per ray, how much of
                          its light it sees, in [0, 1] (0: occluded) */
    const int32_t *origin; /* read by the march and shadow kernels, may be NULL (no ray
                              has one: primary rays): per ray, the object it leaves
                              outwards (a shadow ray's hit, dot(L, n) > 0; a mirror
                              ray's hit where dot(r, n) > 0), -1 for none. A kernel built
                              to skip it (Plan.skip_origin, compiler/march.py) leaves that
                              object out of the ray's distance when it is convex: a ray
                              leaving a convex solid outwards never meets it again. */
} sdfc_rays;

/* Points on hit objects; the kernel writes the normalized gradient of object obj[i]'s
 * own distance (zero gradients give (0, 1, 0), never NaN). */
typedef struct sdfc_points {
    int32_t n;
    int32_t reserved;
    float *px, *py, *pz;
    int32_t *obj;
    float *nx, *ny, *nz;
    const double *params; /* as in sdfc_rays */
    float *occ;        /* written by the occlusion kernel only (sdfc_occlusion), which
                          reads p and the unit normal n: per point, the ambient
                          occlusion in [0, 1] (0: open, 1: fully occluded) */
} sdfc_points;

/* The same batches in an f64 frame: the geometry arrays hold doubles. f64 kernels (a
 * scene compiled with `precision f64`) read and write these; a kernel's signature
 * still names sdfc_rays / sdfc_points, whose layout these share. */
typedef struct sdfc_rays_f64 {
    int32_t n;
    int32_t reserved;
    double *ox, *oy, *oz;
    double *dx, *dy, *dz;
    double *t;
    double *tmax;
    int32_t *obj;
    int32_t *steps;
    uint8_t *lowlane;
    const double *params;
    float cone_slope;
    const float *softness;
    float *vis;
    const int32_t *origin;
} sdfc_rays_f64;

typedef struct sdfc_points_f64 {
    int32_t n;
    int32_t reserved;
    double *px, *py, *pz;
    int32_t *obj;
    double *nx, *ny, *nz;
    const double *params;
    float *occ;
} sdfc_points_f64;

/* Every field at the same offset in both precisions. */
#define SDFC_SAME_FIELD(a, b, f) _Static_assert(offsetof(a, f) == offsetof(b, f), #a "." #f)
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, n); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, ox);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, oy); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, oz);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, dx); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, dy);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, dz); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, t);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, tmax); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, obj);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, steps); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, lowlane);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, params); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, cone_slope);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, softness); SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, vis);
SDFC_SAME_FIELD(sdfc_rays, sdfc_rays_f64, origin);
SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, n); SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, px);
SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, py); SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, pz);
SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, obj); SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, nx);
SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, ny); SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, nz);
SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, params); SDFC_SAME_FIELD(sdfc_points, sdfc_points_f64, occ);
_Static_assert(sizeof(sdfc_rays) == sizeof(sdfc_rays_f64), "sdfc_rays_f64 size");
_Static_assert(sizeof(sdfc_points) == sizeof(sdfc_points_f64), "sdfc_points_f64 size");

typedef void (*sdfc_march_fn)(sdfc_rays *rays, sdfc_stats *stats);
typedef void (*sdfc_normal_fn)(sdfc_points *pts);

/* Generated symbol names (march and normal always; the others only when the scene
 * calls for them). */
#define SDFC_SYM_MARCH  "sdfc_march"
#define SDFC_SYM_SHADOW "sdfc_shadow"
#define SDFC_SYM_SOFT_SHADOW "sdfc_soft_shadow"
#define SDFC_SYM_CONE   "sdfc_cone"
#define SDFC_SYM_NORMAL "sdfc_normal"
#define SDFC_SYM_OCCLUSION "sdfc_occlusion"

typedef struct sdfc_light {
    float position[3];  /* camera-relative */
    float emission[3];
    int32_t shadows;    /* 0: this light casts no shadows */
    float softness;     /* penumbra width (about the light's radius over its distance);
                           0: hard shadows; read only by the FX_SOFT variant */
} sdfc_light;

typedef struct sdfc_material {
    float color[3];
    float kd, ks, ns;   /* kd = 1 - ks; ks = reflection; ns = shininess */
    float ao;           /* ambient occlusion strength in [0, 1] (FX_AO variant only) */
} sdfc_material;

/* Shading features compiled into the chosen runtime variant. */
#define SDFC_FX_SHADOWS  1
#define SDFC_FX_SPECULAR 2
#define SDFC_FX_REFLECT  4
#define SDFC_FX_SOFT     8   /* soft shadows: shadow rays go to frame->soft_shadow (needs FX_SHADOWS) */
#define SDFC_FX_AMBIENT  16  /* the ambient term: kd * color * ambient (times 1 - ao * occlusion) */
#define SDFC_FX_AO       32  /* ambient occlusion from frame->occlusion (needs FX_AMBIENT) */
#define SDFC_FX_ALL      63

/* sdfc_frame.precision: the element type of the rays' and points' geometry. */
#define SDFC_PRECISION_F32 0  /* float: sdfc_rays, sdfc_points */
#define SDFC_PRECISION_F64 1  /* double: sdfc_rays_f64, sdfc_points_f64 */

typedef struct sdfc_frame {
    int32_t width, height;
    int32_t samples;          /* per axis; the supersampling grid is samples x samples */
    int32_t n_samples;        /* entries in sample_u / sample_v */
    const float *sample_u;    /* sub-sample offsets in [0, samples), see camera model */
    const float *sample_v;
    float camera[9];          /* camera-to-world rotation, row-major (f32 frames) */
    float tan_half_fov;       /* angle = tan(fov/2) (f32 frames) */
    float max_distance;
    float t_start;            /* primary and reflection rays */
    float shadow_t_start;
    float background[3];
    int32_t reflection_depth;
    int32_t effects;          /* SDFC_FX_* */
    int32_t n_lights;
    int32_t n_objects;
    const sdfc_light *lights;
    const sdfc_material *materials;  /* one per object index */
    sdfc_march_fn march;
    sdfc_march_fn shadow;     /* NULL when no light casts shadows */
    sdfc_normal_fn normal;
    int32_t tile;             /* tile edge in pixels */
    int32_t collect;          /* 1: fill per-pixel steps/lowlane outputs */
    int32_t *progress;        /* optional: progress[1] = tile count, progress[0] = tiles
                                 finished so far (relaxed atomic stores while rendering) */
    const double *params;     /* per-frame parameter block of an animated scene's kernels
                                 (the values that depend on time, camera-relative, f64),
                                 handed to every kernel in sdfc_rays/sdfc_points.params;
                                 NULL for kernels compiled without parameters */
    sdfc_march_fn cone;       /* optional (NULL: off): cone-marched starts for primary
                                 rays; each group of 16 primary rays (2x2 pixels at 2x2
                                 samples) starts where its cone's march stopped */
    sdfc_march_fn soft_shadow; /* FX_SOFT: traces every shadow ray (hard lights have
                                  softness 0 and see exactly what sdfc_shadow sees) */
    sdfc_normal_fn occlusion;  /* FX_AO: ambient occlusion at hit points */
    float ambient[3];          /* FX_AMBIENT: ambient radiance reaching every hit */
    int32_t precision;         /* SDFC_PRECISION_*: which kernels these are (ABI 3) */
    double camera_f64[9];      /* f64 frames: the camera model's rotation and angle in */
    double tan_half_fov_f64;   /* double (camera[] and tan_half_fov are then unread) */
} sdfc_frame;

/* Camera model (the paper's): for pixel (i, j) from the top-left and sample k,
 *   u = samples*i + sample_u[k],  v = samples*j + sample_v[k]
 *   x = u * (2 ratio angle / (samples W)) - ratio angle,   y = angle - v * (2 angle / (samples H))
 *   d = camera @ normalize(x, y, -1)   (no renormalization after the rotation)
 * in float for an f32 frame, in double (camera_f64, tan_half_fov_f64) for an f64 one.
 * rgb_out (H*W*3 floats) receives the unclamped average of the samples.
 * steps_out (H*W uint32, optional) the summed primary-march steps of the pixel's
 * samples; lowlane_out (H*W bytes, optional) 1 where any primary sample sat in a
 * low-utilization packet; both are written only when frame->collect. stats (optional)
 * is overwritten with this render's totals. threads <= 0: one per online core; tile <= 0:
 * SDFC_DEFAULT_TILE. Returns 0, -1 on allocation failure (before anything is written), -2 on an invalid frame (size <= 0, no samples, NULL march/normal, NULL
 * shadow (soft_shadow under FX_SOFT) while FX_SHADOWS is on and a light casts shadows,
 * FX_SOFT without FX_SHADOWS, FX_AO without FX_AMBIENT, FX_AO with NULL occlusion, or a
 * precision that is neither SDFC_PRECISION_F32 nor SDFC_PRECISION_F64). */
int sdfc_render(const sdfc_frame *frame, int threads, float *rgb_out, sdfc_stats *stats,
                uint32_t *steps_out, uint8_t *lowlane_out);

/* Optional per-pixel outputs of the primary hits (AOVs), for sdfc_render_aov. Each
 * array is optional (NULL: not written). Of a pixel's samples the one whose primary
 * ray hit nearest is used:
 *   depth   H*W floats: that hit's t (distance along the unit ray from the camera);
 *           +infinity where no sample hit anything
 *   normal  H*W*3 floats: the unit normal at that hit (the normal kernel's); 0 where none
 *   object  H*W int32: that hit's object index; -1 where none */
typedef struct sdfc_aov_out {
    float *depth;
    float *normal;
    int32_t *object;
} sdfc_aov_out;

/* sdfc_render with AOVs: the same image, statuses and other outputs, and *aov's arrays
 * (aov may be NULL, which is sdfc_render). */
int sdfc_render_aov(const sdfc_frame *frame, int threads, float *rgb_out, sdfc_stats *stats,
                    uint32_t *steps_out, uint8_t *lowlane_out, const sdfc_aov_out *aov);

/* sdfc_render_aov, stoppable: while *cancel (if cancel is not NULL) is 0 it renders as
 * sdfc_render_aov does; once another thread sets it nonzero, no worker starts another
 * tile and the call returns -3 within about one tile's time (the outputs then hold a
 * partial image, to be thrown away). */
int sdfc_render_cancellable(const sdfc_frame *frame, int threads, float *rgb_out, sdfc_stats *stats,
                            uint32_t *steps_out, uint8_t *lowlane_out, const sdfc_aov_out *aov,
                            const volatile int32_t *cancel);

/* One rectangle of the frame: pixels x0 <= x < x0 + w, y0 <= y < y0 + h of the frame
 * `frame` describes (its width, height and camera are the whole image's). Every output
 * is region-sized (rgb_out w*h*3 floats, pixel (x, y) at index (y - y0) * w + (x - x0),
 * the same for steps_out and lowlane_out), and holds exactly the values sdfc_render
 * writes for those pixels, so regions that tile the frame assemble into its image bit
 * for bit (tiles stay on the whole frame's grid); so are *aov's arrays (region-sized,
 * aov may be NULL). sdfc_render_aov is the region (0, 0, width, height). Returns as
 * sdfc_render; -2 also for a region not inside the frame or empty. Added in ABI version
 * 1 without changing any struct. */
int sdfc_render_region(const sdfc_frame *frame, int x0, int y0, int w, int h, int threads,
                       float *rgb_out, sdfc_stats *stats, uint32_t *steps_out,
                       uint8_t *lowlane_out, const sdfc_aov_out *aov);

/* sdfc_render_region, stoppable by *cancel as sdfc_render_cancellable is: the one call
 * the others are made of. */
int sdfc_render_region_cancellable(const sdfc_frame *frame, int x0, int y0, int w, int h, int threads,
                                   float *rgb_out, sdfc_stats *stats, uint32_t *steps_out,
                                   uint8_t *lowlane_out, const sdfc_aov_out *aov,
                                   const volatile int32_t *cancel);

int sdfc_abi_version(void);

#endif
