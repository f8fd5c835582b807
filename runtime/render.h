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

/* A ray batch as the kernels see it, plus where each ray's colour goes. */
typedef struct ray_batch {
    sdfc_rays k;
    int32_t *slot;    /* primary sample the ray adds to (shadow rays: hit x light cell) */
    float *weight;    /* share of that sample's colour the ray carries */
} ray_batch;

/* Hits of one batch, compacted, with everything shading reads and writes (SoA). */
typedef struct hit_set {
    sdfc_points pts;                 /* p, obj in; n out (the normal kernel's view) */
    int32_t *slot;
    float *weight;
    float *vx, *vy, *vz;             /* V = -d */
    float *cr, *cg, *cb, *kd, *ks, *ns;  /* the hit object's material */
    float *dr, *dg, *db;             /* diffuse sum, then the weighted local colour */
    float *sr, *sg, *sb;             /* specular sum */
    float *rx, *ry, *rz;             /* mirror direction */
    float *lx, *ly, *lz, *llen, *ldn;    /* one light's geometry, for shadow rays */
    float *reach;                    /* |o| + t: the size p = o + t d was rounded at */
    float *ao;                       /* the hit object's ao strength (FX_AO only) */
} hit_set;

/* Lights whose shadow rays share one batch: all of them in the paper's scenes (1-2
 * lights), while a scene with many lights does not grow a worker's scratch without
 * bound. */
#define SHADOW_LIGHTS_PER_BATCH 4

/* Aligned, so two workers' scratch (whose counts change per batch) and stats never
 * share a cache line. */
typedef struct tile_scratch {
    _Alignas(SDFC_ALIGN) sdfc_stats stats;
    ray_batch bounce[2];     /* current bounce and the next one, swapped per depth */
    ray_batch shadow;
    hit_set hits;
    float *vis;              /* n_shadow_lights x cap_rays; 1 = the light is seen */
    float *acc_r, *acc_g, *acc_b;    /* colour per primary sample */
    int32_t *prim_steps;     /* primary-march steps per primary sample */
    uint8_t *prim_low;
    float *prim_t;           /* AOVs per primary sample: hit t (+inf: miss), */
    float *prim_nx, *prim_ny, *prim_nz;  /* the normal there, */
    int32_t *prim_obj;       /* and the object (-1: miss) */
    int32_t *pix;            /* image pixel index of each tile pixel, in ray order */
    int cap_rays;            /* primary samples of a full tile, padded */
    int cap_shadow;          /* cap_rays x min(shadowing lights, SHADOW_LIGHTS_PER_BATCH) */
    void *block;             /* the one allocation all of the above live in */
} tile_scratch;

typedef struct render_job {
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
    /* Camera model constants, see sdfc_abi.h. */
    float cam_sx, cam_sy, cam_ra, cam_angle;
    float *rgb_out;          /* region-sized: pixel (x, y) at (y - y0) * w + (x - x0) */
    uint32_t *steps_out;     /* NULL unless frame->collect */
    uint8_t *lowlane_out;
    const sdfc_aov_out *aov; /* NULL unless some AOV array is asked for */
    atomic_int next_tile;
    const volatile int32_t *cancel;  /* optional: nonzero -> hand out no more tiles */
} render_job;

/* Lays the scratch out in one block; returns 0, or -1 when it cannot be allocated. */
int scratch_alloc(tile_scratch *sc, const render_job *job);
void scratch_free(tile_scratch *sc);

/* Fills lanes n .. padded capacity with rays that are done before they start
 * (t = tmax = 0), so a kernel that runs whole packets reads defined values. */
void batch_pad(ray_batch *b);
/* Same for points: origin, object 0. */
void points_pad(sdfc_points *p);

static inline int round_up_width(int n) {
    return (n + SDFC_MAX_WIDTH - 1) / SDFC_MAX_WIDTH * SDFC_MAX_WIDTH;
}

#endif
