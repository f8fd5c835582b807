/* render.h - what one render shares with its workers, and each worker's scratch.
 *
 * A render is cut into square tiles; every tile is traced start to finish by one worker
 * into its own scratch (no locks past the tile counter), and writes only its own
 * pixels, so the image cannot depend on which worker took which tile or in what order.
 * Every SoA array here has a capacity that is a multiple of SDFC_MAX_WIDTH and starts
 * on a 64-byte boundary.
 */
#ifndef SDFC_RENDER_H
#define SDFC_RENDER_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "sdfc_abi.h"

#define SDFC_ALIGN 64

/* Marks a loop over the rays of a batch: its arrays never overlap (restrict alone is
 * lost once a function is inlined into an outer loop), so gcc may vectorize it.
 * tests/runtime/test_runtime_vectorized.py checks that every loop so marked is. */
#define PER_RAY _Pragma("GCC ivdep")

/* Lights whose shadow rays share one batch: all of them in the paper's scenes (1-2
 * lights), while a scene with many lights does not grow a worker's scratch without
 * bound. */
#define SHADOW_LIGHTS_PER_BATCH 4

typedef struct render_job render_job;

/* Renders tile `tile` of job into job->rgb_out (and the collect outputs), using the
 * worker's scratch (the tile_scratch of the variant's instantiation) and adding to the
 * worker's stats. */
typedef void (*trace_tile_fn)(const render_job *job, void *scratch, int tile, sdfc_stats *stats);

/* Both instantiations' scratch types and functions (render_real.h). */
#define REAL_BITS 32
#include "real.h"
#include "render_real.h"
#undef REAL_BITS
#define REAL_BITS 64
#include "real.h"
#include "render_real.h"
#undef REAL_BITS

struct render_job {
    const sdfc_frame *frame;
    /* The region rendered (the whole frame for sdfc_render): pixels x0 <= x < x0 + w,
     * y0 <= y < y0 + h of the full frame. Tiles stay on the full frame's grid (tile tx0
     * of a row starts at tx0 * tile), clipped to the region, so a region's tiles trace
     * the same rays in the same packets as the whole frame's wherever the region's edges
     * fall on tile edges (and the same rays anyway: kernels are per-ray pure). */
    int x0, y0, w, h;
    int tile, tiles_x, tiles_y, n_tiles;
    int tx0, ty0;            /* full-frame tile coordinates of the region's first tile */
    int n_shadow_lights;     /* lights with shadows != 0, when FX_SHADOWS is on */
    /* Pixel offsets inside a full tile in Z (Morton) order: any aligned run of 2^k
     * pixels is a compact block, so consecutive groups of 8 and 16 rays are too. */
    const uint16_t *order_x, *order_y;
    int order_n;
    /* Per primary ray of a whole tile, in ray order (order_n x n_samples): samples x its
     * pixel's column and row in the tile, and its sample's offsets, so camera_tile_rays
     * makes a whole tile's rays in one vector loop. */
    const int32_t *ray_u, *ray_v;
    const float *ray_su, *ray_sv;
    /* Camera model constants, see sdfc_abi.h: float for f32 frames, double (the _f64
     * ones, last below) for f64 frames; camera_setup fills the frame's. */
    float cam_sx, cam_sy, cam_ra, cam_angle;
    float *rgb_out;          /* region-sized: pixel (x, y) at (y - y0) * w + (x - x0) */
    uint32_t *steps_out;     /* NULL unless frame->collect */
    uint8_t *lowlane_out;
    const sdfc_aov_out *aov; /* NULL unless some AOV array is asked for */
    atomic_int next_tile;
    const volatile int32_t *cancel;  /* optional: nonzero -> hand out no more tiles */
    double cam_sx_f64, cam_sy_f64, cam_ra_f64, cam_angle_f64;
};

static inline int round_up_width(int n) {
    return (n + SDFC_MAX_WIDTH - 1) / SDFC_MAX_WIDTH * SDFC_MAX_WIDTH;
}

/* The translation unit's own instantiation: REAL, R_() for the code that follows. */
#include "real.h"

#endif
