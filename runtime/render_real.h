/* render_real.h - a worker's tile scratch in one instantiation's real type (real.h).
 *
 * No include guard: render.h includes it once per instantiation, with REAL float
 * (ray_batch, hit_set, tile_scratch) and REAL double (ray_batch_f64, ...). The geometry
 * of rays and hits is REAL; colours, weights and the AOVs are float in both.
 */

/* A ray batch as the kernels see it, plus where each ray's colour goes. */
typedef struct R_(ray_batch) {
    RAYS_T k;
    int32_t *slot;    /* primary sample the ray adds to (shadow rays: hit x light cell) */
    float *weight;    /* share of that sample's colour the ray carries */
    int32_t *origin;  /* the object each ray is cast from, -1 for none (k.origin points
                         here for the rays that have one: mirror and shadow rays) */
} R_(ray_batch);

/* Hits of one batch, compacted, with everything shading reads and writes (SoA). */
typedef struct R_(hit_set) {
    POINTS_T pts;                    /* p, obj in; n out (the normal kernel's view) */
    int32_t *slot;
    float *weight;
    REAL *vx, *vy, *vz;              /* V = -d */
    float *cr, *cg, *cb, *kd, *ks, *ns;  /* the hit object's material */
    float *dr, *dg, *db;             /* diffuse sum, then the weighted local colour */
    float *sr, *sg, *sb;             /* specular sum */
    REAL *rx, *ry, *rz;              /* mirror direction */
    REAL *lx, *ly, *lz, *llen, *ldn;     /* one light's geometry, for shadow rays */
    REAL *reach;                     /* |o| + t: the size p = o + t d was rounded at */
    float *ao;                       /* the hit object's ao strength (FX_AO only) */
} R_(hit_set);

/* Aligned, so two workers' scratch (whose counts change per batch) and stats never
 * share a cache line. */
typedef struct R_(tile_scratch) {
    _Alignas(SDFC_ALIGN) sdfc_stats stats;
    R_(ray_batch) bounce[2];     /* current bounce and the next one, swapped per depth */
    R_(ray_batch) shadow;
    R_(hit_set) hits;
    float *vis;              /* n_shadow_lights x cap_rays; 1 = the light is seen */
    float *acc_r, *acc_g, *acc_b;    /* colour per primary sample */
    int32_t *prim_steps;     /* primary-march steps per primary sample */
    uint8_t *prim_low;
    float *prim_t;           /* AOVs per primary sample: hit t (+inf: miss), */
    float *prim_nx, *prim_ny, *prim_nz;  /* the normal there, */
    int32_t *prim_obj;       /* and the object (-1: miss) */
    int32_t *pix;            /* image pixel index of each tile pixel, in ray order */
    int32_t *hit_index;      /* ray or hit indices a compaction keeps (collect, shadows, mirrors); write_pixels: output indices */
    float *pix_r, *pix_g, *pix_b;    /* write_pixels: each tile pixel's colour */
    int cap_rays;            /* primary samples of a full tile, padded */
    int cap_shadow;          /* cap_rays x min(shadowing lights, SHADOW_LIGHTS_PER_BATCH) */
    void *block;             /* the one allocation all of the above live in */
} R_(tile_scratch);

/* Lays the scratch out in one block; returns 0, or -1 when it cannot be allocated. */
int R_(scratch_alloc)(R_(tile_scratch) *sc, const render_job *job);
void R_(scratch_free)(R_(tile_scratch) *sc);

/* Fills lanes n .. padded capacity with rays that are done before they start
 * (t = tmax = 0), so a kernel that runs whole packets reads defined values. */
void R_(batch_pad)(R_(ray_batch) *b);
/* Same for points: origin, object 0. */
void R_(points_pad)(POINTS_T *p);

/* Writes the primary rays of tile `tile` into out (pixels in Z order, a pixel's samples
 * consecutive, slot = ray index, weight 1) and each tile pixel's image index into pix.
 * Returns the number of tile pixels (camera.c). */
int R_(camera_tile_rays)(const render_job *job, int tile, R_(ray_batch) *out, int32_t *pix);

/* Indexed by a mask of SDFC_FX_* (shade.c). The code of an effect that is not in the
 * mask is absent from that variant. Only consistent masks have a variant (FX_SOFT with
 * FX_SHADOWS, FX_AO with FX_AMBIENT); the others are NULL (fx_consistent says which). */
extern const trace_tile_fn R_(trace_tile_variants)[SDFC_FX_ALL + 1];
