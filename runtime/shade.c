/* shade.c - traces and shades one tile: the paper's Phong-and-mirror model, iteratively.
 *
 * Every bounce is one batch: march it, compact its hits, take their normals, trace
 * their shadow rays as one batch (per four shadowing lights), shade, and compact the
 * mirror rays into the next batch. Instead of recursion each ray carries a weight w: a
 * hit adds w (1 - r) local to its primary sample and passes w r to its mirror ray
 * (r = ks), which is the paper's colour = r reflected + (1 - r) local, unrolled.
 *
 * The tile function is always-inlined into one function per effect mask with the mask a
 * constant, so the compiler deletes the code of every effect the mask leaves out (the
 * project's promise: what a scene does not use is absent, not skipped). Geometry (hit
 * points, normals, light and mirror directions, the surface lift, the rays traced next)
 * is REAL (real.h): float here, double in shade_f64.c for f64 frames, whose kernels
 * read and write sdfc_rays_f64 / sdfc_points_f64; colours are float in both. Per-ray
 * loops are marked PER_RAY and kept branch-free (select_f, no
 * libm calls but sqrtf) so that gcc -O3 -mavx2 vectorizes them; a test checks it.
 * Contraction into FMA stays off (-std=c11), so a vector loop and its scalar tail round
 * alike and the image does not depend on where packets or tiles begin.
 */
#include <math.h>
#include <string.h>

#include "camera.h"
#include "pool.h"
#include "shade.h"
#include "vmath.h"

static const float FOUR_PI = 12.566370614359172f;

/* The per-batch stages (below) are compiled once per combination of the effect bits
 * they read, not once per tile variant: the 36 tile variants are glue around direct
 * calls of them, so the code of an effect is still only in the variants whose mask has
 * it (tests/effects follows the calls), and shade.c compiles in a fraction of the time
 * 36 fully inlined copies take. A call per batch costs nothing next to its loops. */
#define NOINLINE static __attribute__((noinline))

/* A batch handed to a kernel: kernels are declared on sdfc_rays / sdfc_points, whose
 * layout sdfc_rays_f64 / sdfc_points_f64 share (sdfc_abi.h); an f64 frame's kernels
 * read the doubles. */
#define KERNEL_RAYS(r) ((sdfc_rays *)(r))
#define KERNEL_POINTS(p) ((sdfc_points *)(p))

/* The hit set's geometry and material of hit j, which is ray i = j (`dense`: every ray
 * of the batch hit) or idx[j] of batch b: p = o + t d, V = -d, |o| + t, and the hit
 * object's material (ks only for variants that read it, ns only with specular). */
INLINE void gather_hits(const render_job *job, R_(tile_scratch) *sc, const R_(ray_batch) *b, int nh,
                        const int fx, const int dense) {
    const RAYS_T *r = &b->k;
    R_(hit_set) *h = &sc->hits;
    const sdfc_material *materials = job->frame->materials;
    const int32_t *restrict idx = sc->hit_index;
    const REAL *restrict ox = r->ox, *restrict oy = r->oy, *restrict oz = r->oz;
    const REAL *restrict dx = r->dx, *restrict dy = r->dy, *restrict dz = r->dz;
    const REAL *restrict t = r->t;
    const float *restrict w = b->weight;
    const int32_t *restrict obj = r->obj, *restrict slot = b->slot;
    REAL *restrict px = h->pts.px, *restrict py = h->pts.py, *restrict pz = h->pts.pz;
    REAL *restrict vx = h->vx, *restrict vy = h->vy, *restrict vz = h->vz;
    float *restrict cr = h->cr, *restrict cg = h->cg, *restrict cb = h->cb;
    float *restrict kd = h->kd, *restrict ks = h->ks, *restrict ns = h->ns;
    float *restrict hw = h->weight;
    REAL *restrict reach = h->reach;
    int32_t *restrict hobj = h->pts.obj, *restrict hslot = h->slot;
    PER_RAY
    for (int j = 0; j < nh; j++) {
        const int i = dense ? j : idx[j];
        px[j] = ox[i] + t[i] * dx[i];
        py[j] = oy[i] + t[i] * dy[i];
        pz[j] = oz[i] + t[i] * dz[i];
        reach[j] = SQRT_R(ox[i] * ox[i] + oy[i] * oy[i] + oz[i] * oz[i]) + t[i];
        vx[j] = -dx[i];
        vy[j] = -dy[i];
        vz[j] = -dz[i];
        hslot[j] = slot[i];
        hw[j] = w[i];
        const int o = obj[i];
        hobj[j] = o;
        cr[j] = materials[o].color[0];
        cg[j] = materials[o].color[1];
        cb[j] = materials[o].color[2];
        kd[j] = materials[o].kd;
        if (fx & (SDFC_FX_SPECULAR | SDFC_FX_REFLECT))
            ks[j] = materials[o].ks;
        if (fx & SDFC_FX_SPECULAR)
            ns[j] = materials[o].ns;
    }
}

/* Moves the hits of batch b into the hit set and adds the background to the samples of
 * the misses. Returns the hits. The hits are found first (their ray indices, in order,
 * branch-free), then moved by one vector loop: a contiguous one when every ray hit, as
 * most of a primary batch's do. */
INLINE int collect_hits(const render_job *job, R_(tile_scratch) *sc, const R_(ray_batch) *b, const int fx,
                        const int in_order) {
    const sdfc_frame *f = job->frame;
    const RAYS_T *r = &b->k;
    const float bg_r = f->background[0], bg_g = f->background[1], bg_b = f->background[2];
    const int n = r->n;
    const unsigned n_objects = (unsigned)f->n_objects;  /* >= 0: frame_is_valid */
    const int32_t *restrict obj = r->obj, *restrict slot = b->slot;
    const float *restrict w = b->weight;
    float *restrict acc_r = sc->acc_r, *restrict acc_g = sc->acc_g, *restrict acc_b = sc->acc_b;
    int32_t *restrict idx = sc->hit_index;
    int nh = 0;
    if (in_order) {
        /* Ray i's sample is i (a primary batch): the misses' background in a vector
         * loop, a select where a hit leaves the sum as it is. */
        PER_RAY
        for (int i = 0; i < n; i++) {
            const int miss = !((unsigned)obj[i] < n_objects);
            acc_r[i] = select_f(miss, acc_r[i] + w[i] * bg_r, acc_r[i]);
            acc_g[i] = select_f(miss, acc_g[i] + w[i] * bg_g, acc_g[i]);
            acc_b[i] = select_f(miss, acc_b[i] + w[i] * bg_b, acc_b[i]);
        }
        for (int i = 0; i < n; i++) {
            idx[nh] = i;
            nh += (unsigned)obj[i] < n_objects;  /* 0 <= obj < n_objects */
        }
    } else {
        for (int i = 0; i < n; i++) {
            const int hit = (unsigned)obj[i] < n_objects;
            if (!hit) {
                const int s = slot[i];
                acc_r[s] += w[i] * bg_r;
                acc_g[s] += w[i] * bg_g;
                acc_b[s] += w[i] * bg_b;
            }
            idx[nh] = i;
            nh += hit;
        }
    }
    if (nh == n)
        gather_hits(job, sc, b, nh, fx, 1);
    else
        gather_hits(job, sc, b, nh, fx, 0);
    sc->hits.pts.n = nh;
    return nh;
}

/* Direction, distance and the unnormalized dot(Lvec, n) from every hit to one light. */
INLINE void light_geometry(R_(hit_set) *h, const sdfc_light *light, int nh) {
    const REAL Px = light->position[0], Py = light->position[1], Pz = light->position[2];
    const REAL *restrict px = h->pts.px, *restrict py = h->pts.py, *restrict pz = h->pts.pz;
    const REAL *restrict nx = h->pts.nx, *restrict ny = h->pts.ny, *restrict nz = h->pts.nz;
    REAL *restrict lx = h->lx, *restrict ly = h->ly, *restrict lz = h->lz;
    REAL *restrict llen = h->llen, *restrict ldn = h->ldn;
    PER_RAY
    for (int i = 0; i < nh; i++) {
        const REAL x = Px - px[i], y = Py - py[i], z = Pz - pz[i];
        const REAL d = SQRT_R(x * x + y * y + z * z);
        ldn[i] = x * nx[i] + y * ny[i] + z * nz[i];
        llen[i] = d;
        lx[i] = x / d;
        ly[i] = y / d;
        lz[i] = z / d;
    }
}

/* Moves every hit point out of its solid along its normal by SURFACE_LIFT (|o| + t).
 * p = o + t d is camera-relative f32, so it and the distance at it are rounded at
 * about 2^-24 (|o| + t): at normal incidence the hit lands on the surface and that
 * rounding puts half the points a little inside. A shadow ray leaving such a point
 * towards a light at a grazing angle would count its own surface as an occluder
 * (acne), and a mirror ray started at t_start 0 would hit its own origin. 2^-18 is 64
 * of those rounding units; it scales with the scene and stays far below any feature
 * sdfc can resolve at that distance (docs/numerics.md, tests/stability/test_surfaces.py).
 * In f64 frames p is a double, rounded at 2^-53 (|o| + t), and the lift is 2^-44: 512
 * of those units (the f64 kernels' distances round a few units off where they sum
 * constants of the size of p), 2e-10 m at 1 km instead of the f32 lift's 4 mm. */
#if REAL_IS_F64
#define SURFACE_LIFT 5.684341886080802e-14 /* 2^-44 */
#else
#define SURFACE_LIFT 3.814697265625e-06f /* 2^-18 */
#endif

INLINE void lift_points(R_(hit_set) *h, int nh) {
    REAL *restrict px = h->pts.px, *restrict py = h->pts.py, *restrict pz = h->pts.pz;
    const REAL *restrict nx = h->pts.nx, *restrict ny = h->pts.ny, *restrict nz = h->pts.nz;
    const REAL *restrict reach = h->reach;
    PER_RAY
    for (int i = 0; i < nh; i++) {
        const REAL lift = SURFACE_LIFT * reach[i];
        px[i] += lift * nx[i];
        py[i] += lift * ny[i];
        pz[i] += lift * nz[i];
    }
}

/* Calls a march or shadow kernel (CALL, a direct call through the frame's pointer, so
 * each variant's call site stays where the checks of tests/effects look) and books its
 * steps, evaluations and time under the ray kind (the kernels add to the totals only;
 * the split is the runtime's). */
#define RUN_KERNEL(job, CALL, st, kind)                                                    \
    do {                                                                                   \
        const int timed_ = (job)->frame->collect;                                          \
        const uint64_t steps_ = (st)->steps, evals_ = (st)->evals;                         \
        const uint64_t t0_ = timed_ ? pool_cpu_ns() : 0;                                   \
        CALL;                                                                              \
        if (timed_)                                                                        \
            (st)->kind_ns[kind] += pool_cpu_ns() - t0_;                                    \
        (st)->kind_steps[kind] += (st)->steps - steps_;                                    \
        (st)->kind_evals[kind] += (st)->evals - evals_;                                    \
    } while (0)

/* Traces the shadow rays gathered so far as one batch and records what they see: 1 or
 * 0 (hard shadows), or the soft-shadow kernel's visibility in [0, 1] (FX_SOFT). */
INLINE void flush_shadows(const render_job *job, R_(tile_scratch) *sc, sdfc_stats *stats, const int fx) {
    R_(ray_batch) *sb = &sc->shadow;
    RAYS_T *r = &sb->k;
    if (r->n == 0)
        return;
    stats->rays_shadow += (uint64_t)r->n;
    R_(batch_pad)(sb);
    if (fx & SDFC_FX_SOFT) {
        RUN_KERNEL(job, job->frame->soft_shadow(KERNEL_RAYS(r), stats), stats, SDFC_KIND_SHADOW);
        for (int j = 0; j < r->n; j++)
            sc->vis[sb->slot[j]] = r->vis[j];
    } else {
        RUN_KERNEL(job, job->frame->shadow(KERNEL_RAYS(r), stats), stats, SDFC_KIND_SHADOW);
        for (int j = 0; j < r->n; j++)
            sc->vis[sb->slot[j]] = r->obj[j] < 0 ? 1.0f : 0.0f;
    }
    r->n = 0;
}

/* Rays n .. n + m of r start where their hits are, at hit idx[j] (`dense`: hit j) of h,
 * and go along (ux, uy, uz) there, from t0: what a shadow ray and a mirror ray share. */
INLINE void rays_from_hits(RAYS_T *r, int n, const R_(hit_set) *h, const int32_t *restrict idx, int m,
                           const REAL *restrict ux, const REAL *restrict uy, const REAL *restrict uz,
                           REAL t0, const int dense) {
    const REAL *restrict px = h->pts.px, *restrict py = h->pts.py, *restrict pz = h->pts.pz;
    REAL *restrict ox = r->ox + n, *restrict oy = r->oy + n, *restrict oz = r->oz + n;
    REAL *restrict dx = r->dx + n, *restrict dy = r->dy + n, *restrict dz = r->dz + n;
    REAL *restrict t = r->t + n;
    PER_RAY
    for (int j = 0; j < m; j++) {
        const int i = dense ? j : idx[j];
        ox[j] = px[i];
        oy[j] = py[i];
        oz[j] = pz[i];
        dx[j] = ux[i];
        dy[j] = uy[i];
        dz[j] = uz[i];
        t[j] = t0;
    }
}

/* Appends the shadow rays of hits idx[0 .. m) (`dense`: hits 0 .. m) towards one light
 * to the shadow batch, from n on: from p along L up to the light, cast from the hit's
 * object, their visibility going to cell `base` + hit. */
INLINE void add_shadow_rays(R_(tile_scratch) *sc, int n, int m, int base, REAL t0, float softness,
                            const int fx, const int dense) {
    const R_(hit_set) *h = &sc->hits;
    R_(ray_batch) *sb = &sc->shadow;
    RAYS_T *r = &sb->k;
    const int32_t *restrict idx = sc->hit_index;
    rays_from_hits(r, n, h, idx, m, h->lx, h->ly, h->lz, t0, dense);
    const REAL *restrict llen = h->llen;
    const int32_t *restrict hobj = h->pts.obj;
    REAL *restrict tmax = r->tmax + n;
    int32_t *restrict slot = sb->slot + n, *restrict origin = sb->origin + n;
    float *restrict soft = (float *)r->softness + n;
    PER_RAY
    for (int j = 0; j < m; j++) {
        const int i = dense ? j : idx[j];
        tmax[j] = llen[i];
        origin[j] = hobj[i];
        slot[j] = base + i;
        if (fx & SDFC_FX_SOFT)
            soft[j] = softness;
    }
}

/* Traces one shadow ray per (hit, shadowing light) with dot(Lvec, n) > 0, in one batch
 * for up to SHADOW_LIGHTS_PER_BATCH lights, and sets vis to 1 where the light is seen
 * (FX_SOFT: how much of it) and 0 elsewhere (facing away included), so shading needs no
 * second, possibly differently rounded, facing test. */
INLINE void trace_shadows(const render_job *job, R_(tile_scratch) *sc, int nh, sdfc_stats *stats,
                          const int fx) {
    const sdfc_frame *f = job->frame;
    R_(hit_set) *h = &sc->hits;
    RAYS_T *r = &sc->shadow.k;
    r->n = 0;
    int cell = 0;
    for (int l = 0; l < f->n_lights; l++) {
        if (!f->lights[l].shadows)
            continue;
        if (r->n + nh > sc->cap_shadow)
            flush_shadows(job, sc, stats, fx);
        light_geometry(h, &f->lights[l], nh);
        memset(sc->vis + (size_t)cell * (size_t)sc->cap_rays, 0, sizeof(float) * (size_t)nh);
        /* The hits facing the light, in order (branch-free). */
        const REAL *restrict ldn = h->ldn;
        int32_t *restrict idx = sc->hit_index;
        int m = 0;
        for (int i = 0; i < nh; i++) {
            idx[m] = i;
            m += ldn[i] > 0.0f;
        }
        const int base = cell * sc->cap_rays;
        if (m == nh)
            add_shadow_rays(sc, r->n, m, base, f->shadow_t_start, f->lights[l].softness, fx, 1);
        else
            add_shadow_rays(sc, r->n, m, base, f->shadow_t_start, f->lights[l].softness, fx, 0);
        r->n += m;
        cell++;
    }
    flush_shadows(job, sc, stats, fx);
}

/* Adds one light's diffuse (and specular) term to every hit. With `shadowed`, vis says
 * whether the light is seen (and faced), and with FX_SOFT how much of it: the terms are
 * scaled by it (by 1, exactly, for a hard light's unshadowed hits); otherwise
 * dot(Lvec, n) > 0 decides. */
INLINE void shade_light(R_(hit_set) *h, const sdfc_light *light, const float *restrict vis, int nh,
                        const int fx, const int shadowed) {
    const REAL Px = light->position[0], Py = light->position[1], Pz = light->position[2];
    const float Er = light->emission[0], Eg = light->emission[1], Eb = light->emission[2];
    const REAL *restrict px = h->pts.px, *restrict py = h->pts.py, *restrict pz = h->pts.pz;
    const REAL *restrict nx = h->pts.nx, *restrict ny = h->pts.ny, *restrict nz = h->pts.nz;
    const REAL *restrict vx = h->vx, *restrict vy = h->vy, *restrict vz = h->vz;
    const float *restrict cr = h->cr, *restrict cg = h->cg, *restrict cb = h->cb;
    const float *restrict ns = h->ns;
    float *restrict dr = h->dr, *restrict dg = h->dg, *restrict db = h->db;
    float *restrict sr = h->sr, *restrict sg = h->sg, *restrict sb = h->sb;
    PER_RAY
    for (int i = 0; i < nh; i++) {
        /* The geometry in REAL; from ln and d2 on, float colour arithmetic. */
        const REAL x = Px - px[i], y = Py - py[i], z = Pz - pz[i];
        const REAL dn = x * nx[i] + y * ny[i] + z * nz[i];
        const REAL d2r = x * x + y * y + z * z;
        const REAL d = SQRT_R(d2r);
        const REAL Lx = x / d, Ly = y / d, Lz = z / d;
        const float ln = (float)(Lx * nx[i] + Ly * ny[i] + Lz * nz[i]);
        const float q = FOUR_PI * (float)d2r;
        const float ir = cap_f(Er / q), ig = cap_f(Eg / q), ib = cap_f(Eb / q);
        const int lit = shadowed ? vis[i] > 0.0f : dn > 0.0f;
        float gr = cr[i] * ir * ln, gg = cg[i] * ig * ln, gb = cb[i] * ib * ln;
        const float seen = ((fx & SDFC_FX_SOFT) && shadowed) ? vis[i] : 1.0f;
        if ((fx & SDFC_FX_SOFT) && shadowed) {
            gr *= seen;
            gg *= seen;
            gb *= seen;
        }
        dr[i] = cap_f(dr[i] + select_f(lit, gr, 0.0f));
        dg[i] = cap_f(dg[i] + select_f(lit, gg, 0.0f));
        db[i] = cap_f(db[i] + select_f(lit, gb, 0.0f));
        if (fx & SDFC_FX_SPECULAR) {
            const REAL ln2 = 2.0f * ln;
            const REAL Rx0 = ln2 * nx[i] - Lx, Ry0 = ln2 * ny[i] - Ly, Rz0 = ln2 * nz[i] - Lz;
            const REAL rl = SQRT_R(Rx0 * Rx0 + Ry0 * Ry0 + Rz0 * Rz0);
            const float rv = (float)(Rx0 / rl * vx[i] + Ry0 / rl * vy[i] + Rz0 / rl * vz[i]);
            const float sp = pow_unit(select_f(rv > 0.0f, rv, 0.0f), ns[i]);
            const float hr = ir * sp * seen, hg = ig * sp * seen, hb = ib * sp * seen;
            sr[i] = cap_f(sr[i] + select_f(lit, hr, 0.0f));
            sg[i] = cap_f(sg[i] + select_f(lit, hg, 0.0f));
            sb[i] = cap_f(sb[i] + select_f(lit, hb, 0.0f));
        }
    }
}

/* local = kd diffuse + ks specular, weighted into dr/dg/db: by w (1 - r) where a mirror
 * ray follows (`mirror`, r = ks > 0), by w elsewhere; mirror directions into rx/ry/rz. */
INLINE void mix_local(R_(hit_set) *h, int nh, const int fx, const int mirror) {
    const float *restrict kd = h->kd, *restrict ks = h->ks, *restrict w = h->weight;
    const float *restrict sr = h->sr, *restrict sg = h->sg, *restrict sb = h->sb;
    const REAL *restrict nx = h->pts.nx, *restrict ny = h->pts.ny, *restrict nz = h->pts.nz;
    const REAL *restrict vx = h->vx, *restrict vy = h->vy, *restrict vz = h->vz;
    float *restrict dr = h->dr, *restrict dg = h->dg, *restrict db = h->db;
    REAL *restrict rx = h->rx, *restrict ry = h->ry, *restrict rz = h->rz;
    PER_RAY
    for (int i = 0; i < nh; i++) {
        float lr = kd[i] * dr[i], lg = kd[i] * dg[i], lb = kd[i] * db[i];
        if (fx & SDFC_FX_SPECULAR) {
            lr += ks[i] * sr[i];
            lg += ks[i] * sg[i];
            lb += ks[i] * sb[i];
        }
        lr = cap_f(lr);
        lg = cap_f(lg);
        lb = cap_f(lb);
        float wl = w[i];
        if (mirror) {
            const float kept = wl * (1.0f - ks[i]);
            wl = select_f(ks[i] > 0.0f, kept, wl);
            const REAL vn2 = 2.0f * (vx[i] * nx[i] + vy[i] * ny[i] + vz[i] * nz[i]);
            const REAL x = vn2 * nx[i] - vx[i], y = vn2 * ny[i] - vy[i], z = vn2 * nz[i] - vz[i];
            const REAL len = SQRT_R(x * x + y * y + z * z);
            rx[i] = x / len;
            ry[i] = y / len;
            rz[i] = z / len;
        }
        dr[i] = wl * lr;
        dg[i] = wl * lg;
        db[i] = wl * lb;
    }
}

/* The mirror rays of hits idx[0 .. m) (`dense`: hits 0 .. m) into next, from p along
 * the mirror direction, each carrying its hit's weight times ks. */
INLINE void add_mirror_rays(const render_job *job, R_(tile_scratch) *sc, int m, R_(ray_batch) *next,
                            const int dense) {
    const sdfc_frame *f = job->frame;
    const R_(hit_set) *h = &sc->hits;
    const int32_t *restrict idx = sc->hit_index;
    RAYS_T *r = &next->k;
    rays_from_hits(r, 0, h, idx, m, h->rx, h->ry, h->rz, f->t_start, dense);
    const REAL *restrict rx = h->rx, *restrict ry = h->ry, *restrict rz = h->rz;
    const REAL *restrict nx = h->pts.nx, *restrict ny = h->pts.ny, *restrict nz = h->pts.nz;
    const float *restrict ks = h->ks, *restrict hw = h->weight;
    const int32_t *restrict hobj = h->pts.obj, *restrict hslot = h->slot;
    REAL *restrict tmax = r->tmax;
    float *restrict w = next->weight;
    int32_t *restrict slot = next->slot, *restrict origin = next->origin;
    const REAL t1 = f->max_distance;
    PER_RAY
    for (int j = 0; j < m; j++) {
        const int i = dense ? j : idx[j];
        /* A mirror ray leaves its object outwards when dot(r, n) > 0 (a front-face hit):
         * then it is that object's to skip (sdfc_rays.origin), else nobody's. */
        const int front = rx[i] * nx[i] + ry[i] * ny[i] + rz[i] * nz[i] > 0;
        origin[j] = hobj[i] | -(1 - front); /* (-1 | o) = -1 */
        tmax[j] = t1;
        slot[j] = hslot[i];
        w[j] = hw[i] * ks[i];
    }
}

/* Adds the weighted local colours to their samples (`in_order`: hit i's sample is i,
 * as on a primary batch that every ray hit); with `mirror`, compacts the mirror rays of
 * reflective hits into next. Returns the mirror rays. */
INLINE int finish_hits(const render_job *job, R_(tile_scratch) *sc, int nh, R_(ray_batch) *next,
                       const int mirror, const int in_order) {
    const R_(hit_set) *h = &sc->hits;
    const int32_t *restrict hslot = h->slot;
    const float *restrict dr = h->dr, *restrict dg = h->dg, *restrict db = h->db;
    float *restrict acc_r = sc->acc_r, *restrict acc_g = sc->acc_g, *restrict acc_b = sc->acc_b;
    if (in_order) {
        PER_RAY
        for (int i = 0; i < nh; i++) {
            acc_r[i] = cap_f(acc_r[i] + dr[i]);
            acc_g[i] = cap_f(acc_g[i] + dg[i]);
            acc_b[i] = cap_f(acc_b[i] + db[i]);
        }
    } else {
        for (int i = 0; i < nh; i++) {
            const int s = hslot[i];
            acc_r[s] = cap_f(acc_r[s] + dr[i]);
            acc_g[s] = cap_f(acc_g[s] + dg[i]);
            acc_b[s] = cap_f(acc_b[s] + db[i]);
        }
    }
    if (!mirror)
        return 0;
    /* The reflective hits, in order (branch-free). */
    const float *restrict ks = h->ks;
    int32_t *restrict idx = sc->hit_index;
    int m = 0;
    for (int i = 0; i < nh; i++) {
        idx[m] = i;
        m += ks[i] > 0.0f;
    }
    if (m == nh)
        add_mirror_rays(job, sc, m, next, 1);
    else
        add_mirror_rays(job, sc, m, next, 0);
    return m;
}

/* Per primary sample, after the primary march: the hit's t (+inf for a miss) and object. */
static void record_primary_hits(R_(tile_scratch) *sc, const R_(ray_batch) *b, int n_objects) {
    const RAYS_T *r = &b->k;
    for (int i = 0; i < r->n; i++) {
        const int s = b->slot[i], o = r->obj[i];
        const int hit = o >= 0 && o < n_objects;
        sc->prim_t[s] = hit ? (float)r->t[i] : INFINITY;
        sc->prim_obj[s] = hit ? o : -1;
        sc->prim_nx[s] = sc->prim_ny[s] = sc->prim_nz[s] = 0.0f;
    }
}

/* Per primary sample, after the normal kernel on the primary hits: their normals. */
static void record_primary_normals(R_(tile_scratch) *sc, int nh) {
    const R_(hit_set) *h = &sc->hits;
    for (int i = 0; i < nh; i++) {
        const int s = h->slot[i];
        sc->prim_nx[s] = (float)h->pts.nx[i];
        sc->prim_ny[s] = (float)h->pts.ny[i];
        sc->prim_nz[s] = (float)h->pts.nz[i];
    }
}

/* One pixel's AOVs: those of its nearest-hitting sample (the first among equals). */
static void write_aov_pixel(const sdfc_aov_out *aov, const R_(tile_scratch) *sc, int s0, int ns, size_t px) {
    int best = s0;
    for (int k = 1; k < ns; k++)
        if (sc->prim_t[s0 + k] < sc->prim_t[best])
            best = s0 + k;
    if (aov->depth)
        aov->depth[px] = sc->prim_t[best];
    if (aov->normal) {
        aov->normal[3 * px + 0] = sc->prim_nx[best];
        aov->normal[3 * px + 1] = sc->prim_ny[best];
        aov->normal[3 * px + 2] = sc->prim_nz[best];
    }
    if (aov->object)
        aov->object[px] = sc->prim_obj[best];
}

/* The colour of tile pixels 0 .. np into pix_r/g/b: the sum of each one's ns (a
 * constant, 1 to 4) samples in order (the first, plus the second, ...), capped, over
 * the count. */
#define SAMPLE_SUM(a, p, ns)                                                                \
    ((ns) == 1 ? (a)[p] : (ns) == 2 ? (a)[2 * (p)] + (a)[2 * (p) + 1]                       \
     : (ns) == 3 ? (a)[3 * (p)] + (a)[3 * (p) + 1] + (a)[3 * (p) + 2]                      \
                 : (a)[4 * (p)] + (a)[4 * (p) + 1] + (a)[4 * (p) + 2] + (a)[4 * (p) + 3])
INLINE void pixel_colours(R_(tile_scratch) *sc, int np, const int ns) {
    const float count = (float)ns;
    const float *restrict ar = sc->acc_r, *restrict ag = sc->acc_g, *restrict ab = sc->acc_b;
    float *restrict pr = sc->pix_r, *restrict pg = sc->pix_g, *restrict pb = sc->pix_b;
    /* cap_f as a select on the bits: a float ternary here would take the division by
     * the constant count into its arms (FLT_MAX / count folds) and then not if-convert. */
    const float big = 3.4028234663852886e38f;
    PER_RAY
    for (int p = 0; p < np; p++) {
        const float r = SAMPLE_SUM(ar, p, ns), g = SAMPLE_SUM(ag, p, ns), b = SAMPLE_SUM(ab, p, ns);
        pr[p] = select_f(big < r, big, r) / count;
        pg[p] = select_f(big < g, big, g) / count;
        pb[p] = select_f(big < b, big, b) / count;
    }
}

/* Averages each tile pixel's samples into the image (and the collect outputs). */
static void write_pixels(const render_job *job, R_(tile_scratch) *sc, int np) {
    const int ns = job->frame->n_samples, W = job->frame->width;
    const float count = (float)ns;
    /* Each pixel's colour first: in a vector loop for 1 and 4 (2x2) samples. */
    if (ns == 4) {
        pixel_colours(sc, np, 4);
    } else if (ns == 1) {
        pixel_colours(sc, np, 1);
    } else {
        const float *acc[3] = {sc->acc_r, sc->acc_g, sc->acc_b};
        float *col[3] = {sc->pix_r, sc->pix_g, sc->pix_b};
        for (int c = 0; c < 3; c++)
            for (int p = 0; p < np; p++) {
                float v = acc[c][p * ns];
                for (int k = 1; k < ns; k++)
                    v += acc[c][p * ns + k];
                col[c][p] = cap_f(v) / count;
            }
    }
    const float *pr = sc->pix_r, *pg = sc->pix_g, *pb = sc->pix_b;
    /* A region as wide as the frame (a whole frame, a band) is its rows in order.
     * sc->pix holds full-frame indices; the outputs are the region's. */
    const int full_rows = job->x0 == 0 && job->w == W;
    const int32_t *restrict pix = sc->pix;
    int32_t *restrict out = sc->hit_index;  /* free once the tile is traced */
    if (full_rows) {
        const int32_t row0 = job->y0 * W;  /* < INT32_MAX / 4: frame_is_valid */
        PER_RAY
        for (int p = 0; p < np; p++)
            out[p] = pix[p] - row0;
    } else {
        for (int p = 0; p < np; p++)
            out[p] = (pix[p] / W - job->y0) * job->w + (pix[p] % W - job->x0);
    }
    float *restrict rgb = job->rgb_out;
    for (int p = 0; p < np; p++) {
        const size_t px = (size_t)out[p];
        rgb[3 * px + 0] = pr[p];
        rgb[3 * px + 1] = pg[p];
        rgb[3 * px + 2] = pb[p];
    }
    if (job->steps_out)
        for (int p = 0; p < np; p++) {
            uint32_t steps = 0;
            for (int k = 0; k < ns; k++)
                steps += (uint32_t)sc->prim_steps[p * ns + k];
            job->steps_out[out[p]] = steps;
        }
    if (job->lowlane_out)
        for (int p = 0; p < np; p++) {
            uint8_t low = 0;
            for (int k = 0; k < ns; k++)
                low |= sc->prim_low[p * ns + k] != 0;
            job->lowlane_out[out[p]] = low;
        }
    if (job->aov)
        for (int p = 0; p < np; p++)
            write_aov_pixel(job->aov, sc, p * ns, ns, (size_t)out[p]);
}

/* The ambient term: color * ambient into the diffuse sum (which kd then weights), times
 * 1 - ao * occlusion under FX_AO, the occlusion kernel's estimate at each hit. */
INLINE void shade_ambient(const render_job *job, R_(tile_scratch) *sc, int nh, const int fx) {
    const sdfc_frame *f = job->frame;
    R_(hit_set) *h = &sc->hits;
    if (fx & SDFC_FX_AO) {
        f->occlusion(KERNEL_POINTS(&h->pts));
        for (int i = 0; i < nh; i++)
            h->ao[i] = f->materials[h->pts.obj[i]].ao;
    }
    const float ar = f->ambient[0], ag = f->ambient[1], ab = f->ambient[2];
    const float *restrict cr = h->cr, *restrict cg = h->cg, *restrict cb = h->cb;
    const float *restrict ao = h->ao, *restrict occ = h->pts.occ;
    float *restrict dr = h->dr, *restrict dg = h->dg, *restrict db = h->db;
    PER_RAY
    for (int i = 0; i < nh; i++) {
        const float open = (fx & SDFC_FX_AO) ? 1.0f - ao[i] * occ[i] : 1.0f;
        dr[i] = cap_f(dr[i] + cr[i] * ar * open);
        dg[i] = cap_f(dg[i] + cg[i] * ag * open);
        db[i] = cap_f(db[i] + cb[i] * ab * open);
    }
}

#define LIGHT_STAGE(m, shadowed)                                                            \
    NOINLINE void light_fx##m##_##shadowed(R_(hit_set) *h, const sdfc_light *light, const float *vis, int nh) { \
        shade_light(h, light, vis, nh, m, shadowed);                                        \
    }
LIGHT_STAGE(0, 0) LIGHT_STAGE(2, 0) LIGHT_STAGE(0, 1) LIGHT_STAGE(2, 1) LIGHT_STAGE(8, 1) LIGHT_STAGE(10, 1)

INLINE void light_stage(R_(hit_set) *h, const sdfc_light *light, const float *vis, int nh, const int fx,
                        const int shadowed) {
    const int soft = shadowed && (fx & SDFC_FX_SOFT), spec = fx & SDFC_FX_SPECULAR;
    if (!shadowed)
        spec ? light_fx2_0(h, light, vis, nh) : light_fx0_0(h, light, vis, nh);
    else if (soft)
        spec ? light_fx10_1(h, light, vis, nh) : light_fx8_1(h, light, vis, nh);
    else
        spec ? light_fx2_1(h, light, vis, nh) : light_fx0_1(h, light, vis, nh);
}

NOINLINE void shadows_hard(const render_job *job, R_(tile_scratch) *sc, int nh, sdfc_stats *stats) {
    trace_shadows(job, sc, nh, stats, SDFC_FX_SHADOWS);
}
NOINLINE void shadows_soft(const render_job *job, R_(tile_scratch) *sc, int nh, sdfc_stats *stats) {
    trace_shadows(job, sc, nh, stats, SDFC_FX_SHADOWS | SDFC_FX_SOFT);
}
NOINLINE void ambient_flat(const render_job *job, R_(tile_scratch) *sc, int nh) {
    shade_ambient(job, sc, nh, SDFC_FX_AMBIENT);
}
NOINLINE void ambient_occluded(const render_job *job, R_(tile_scratch) *sc, int nh) {
    shade_ambient(job, sc, nh, SDFC_FX_AMBIENT | SDFC_FX_AO);
}

INLINE void shade_hits(const render_job *job, R_(tile_scratch) *sc, int nh, sdfc_stats *stats,
                       const int fx) {
    const sdfc_frame *f = job->frame;
    R_(hit_set) *h = &sc->hits;
    const size_t bytes = sizeof(float) * (size_t)nh;
    memset(h->dr, 0, bytes);
    memset(h->dg, 0, bytes);
    memset(h->db, 0, bytes);
    if (fx & SDFC_FX_SPECULAR) {
        memset(h->sr, 0, bytes);
        memset(h->sg, 0, bytes);
        memset(h->sb, 0, bytes);
    }
    if (fx & SDFC_FX_SHADOWS)
        (fx & SDFC_FX_SOFT) ? shadows_soft(job, sc, nh, stats) : shadows_hard(job, sc, nh, stats);
    int cell = 0;
    for (int l = 0; l < f->n_lights; l++) {
        const sdfc_light *light = &f->lights[l];
        if ((fx & SDFC_FX_SHADOWS) && light->shadows) {
            const float *vis = sc->vis + (size_t)cell * (size_t)sc->cap_rays;
            light_stage(h, light, vis, nh, fx, 1);
            cell++;
        } else {
            light_stage(h, light, NULL, nh, fx, 0);
        }
    }
    if (fx & SDFC_FX_AMBIENT)
        (fx & SDFC_FX_AO) ? ambient_occluded(job, sc, nh) : ambient_flat(job, sc, nh);
}

/* Cone-marched starts (frame->cone): every aligned group of CONE_RAYS primary rays (a
 * compact block by the Morton order: 2x2 pixels at 2x2 samples) is stood for by one
 * cone from the camera around the normalized mean of its directions; its radius at t is
 * slope * t with slope >= |d_i - axis| for every ray i of every group (one slope per
 * batch, the largest). A ray's point t d_i is then within slope * t of the axis point
 * t axis, so distance(t d_i) >= distance(t axis) - slope * t (distances are
 * 1-Lipschitz); the cone kernel marches that bound and stops CONE_MARGIN hit thresholds
 * short, so each ray of the group may start at the cone's t: nothing it could have hit
 * lies before, beyond one hit threshold (docs/numerics.md has the argument). Starts
 * only grow. */
#define CONE_RAYS 16

static void cone_starts(const render_job *job, R_(ray_batch) *prim, R_(ray_batch) *cones, sdfc_stats *stats) {
    const sdfc_frame *f = job->frame;
    RAYS_T *r = &prim->k, *c = &cones->k;
    c->origin = NULL; /* cones leave no object */
    const int n = r->n;
    const int groups = (n + CONE_RAYS - 1) / CONE_RAYS;
    double slope = 0.0;
    for (int g = 0; g < groups; g++) {
        const int lo = g * CONE_RAYS, hi = lo + CONE_RAYS < n ? lo + CONE_RAYS : n;
        double ax = 0.0, ay = 0.0, az = 0.0;
        for (int i = lo; i < hi; i++) {
            ax += r->dx[i];
            ay += r->dy[i];
            az += r->dz[i];
        }
        const double len = sqrt(ax * ax + ay * ay + az * az);
        const REAL fx = (REAL)(ax / len), fy = (REAL)(ay / len), fz = (REAL)(az / len);
        for (int i = lo; i < hi; i++) {  /* against the REAL axis the kernel marches */
            const double ex = (double)r->dx[i] - fx, ey = (double)r->dy[i] - fy, ez = (double)r->dz[i] - fz;
            const double k = sqrt(ex * ex + ey * ey + ez * ez);
            slope = k > slope ? k : slope;
        }
        c->ox[g] = c->oy[g] = c->oz[g] = 0.0f;
        c->dx[g] = fx;
        c->dy[g] = fy;
        c->dz[g] = fz;
        c->t[g] = r->t[lo];
        c->tmax[g] = r->tmax[lo];
    }
    c->n = groups;
    /* rounded up, so the float slope still bounds every ray */
    c->cone_slope = (float)(slope * (1.0 + 1e-4) + 1e-7);
    R_(batch_pad)(cones);
    RUN_KERNEL(job, f->cone(KERNEL_RAYS(c), stats), stats, SDFC_KIND_PRIMARY);
    for (int i = 0; i < n; i++) {
        const REAL tc = c->t[i / CONE_RAYS];
        r->t[i] = tc > r->t[i] ? tc : r->t[i];
    }
}

#define COLLECT_STAGE(m)                                                                    \
    NOINLINE int collect_fx##m(const render_job *job, R_(tile_scratch) *sc, const R_(ray_batch) *b, \
                               int in_order) {                                              \
        return in_order ? collect_hits(job, sc, b, m, 1) : collect_hits(job, sc, b, m, 0);  \
    }
COLLECT_STAGE(0) COLLECT_STAGE(2) COLLECT_STAGE(4) COLLECT_STAGE(6)

#define MIX_STAGE(m, mirror)                                                                \
    NOINLINE void mix_fx##m##_##mirror(R_(hit_set) *h, int nh) { mix_local(h, nh, m, mirror); }
MIX_STAGE(0, 0) MIX_STAGE(0, 1) MIX_STAGE(2, 0) MIX_STAGE(2, 1)

#define FINISH_STAGE(mirror)                                                                \
    NOINLINE int finish_##mirror(const render_job *job, R_(tile_scratch) *sc, int nh, R_(ray_batch) *next, \
                                 int in_order) {                                            \
        return in_order ? finish_hits(job, sc, nh, next, mirror, 1) : finish_hits(job, sc, nh, next, mirror, 0); \
    }
FINISH_STAGE(0) FINISH_STAGE(1)

#define SHADE_STAGE(m)                                                                      \
    NOINLINE void shade_fx##m(const render_job *job, R_(tile_scratch) *sc, int nh, sdfc_stats *stats) { \
        shade_hits(job, sc, nh, stats, m);                                                  \
    }
#define SHADE_BITS (SDFC_FX_SHADOWS | SDFC_FX_SOFT | SDFC_FX_SPECULAR | SDFC_FX_AMBIENT | SDFC_FX_AO)
SHADE_STAGE(0) SHADE_STAGE(1) SHADE_STAGE(2) SHADE_STAGE(3) SHADE_STAGE(9) SHADE_STAGE(11)
SHADE_STAGE(16) SHADE_STAGE(17) SHADE_STAGE(18) SHADE_STAGE(19) SHADE_STAGE(25) SHADE_STAGE(27)
SHADE_STAGE(48) SHADE_STAGE(49) SHADE_STAGE(50) SHADE_STAGE(51) SHADE_STAGE(57) SHADE_STAGE(59)

/* The stage of each kind for the tile variant's mask fx (a constant: one call remains). */
INLINE int collect_stage(const render_job *job, R_(tile_scratch) *sc, const R_(ray_batch) *b, const int fx,
                        const int in_order) {
    switch (fx & (SDFC_FX_SPECULAR | SDFC_FX_REFLECT)) {
    case 0: return collect_fx0(job, sc, b, in_order);
    case 2: return collect_fx2(job, sc, b, in_order);
    case 4: return collect_fx4(job, sc, b, in_order);
    default: return collect_fx6(job, sc, b, in_order);
    }
}

INLINE void mix_stage(R_(hit_set) *h, int nh, const int fx, const int mirror) {
    if (fx & SDFC_FX_SPECULAR) {
        if (mirror) mix_fx2_1(h, nh); else mix_fx2_0(h, nh);
    } else {
        if (mirror) mix_fx0_1(h, nh); else mix_fx0_0(h, nh);
    }
}

INLINE void shade_stage(const render_job *job, R_(tile_scratch) *sc, int nh, sdfc_stats *stats, const int fx) {
    switch (fx & SHADE_BITS) {
    case 0: shade_fx0(job, sc, nh, stats); break;
    case 1: shade_fx1(job, sc, nh, stats); break;
    case 2: shade_fx2(job, sc, nh, stats); break;
    case 3: shade_fx3(job, sc, nh, stats); break;
    case 9: shade_fx9(job, sc, nh, stats); break;
    case 11: shade_fx11(job, sc, nh, stats); break;
    case 16: shade_fx16(job, sc, nh, stats); break;
    case 17: shade_fx17(job, sc, nh, stats); break;
    case 18: shade_fx18(job, sc, nh, stats); break;
    case 19: shade_fx19(job, sc, nh, stats); break;
    case 25: shade_fx25(job, sc, nh, stats); break;
    case 27: shade_fx27(job, sc, nh, stats); break;
    case 48: shade_fx48(job, sc, nh, stats); break;
    case 49: shade_fx49(job, sc, nh, stats); break;
    case 50: shade_fx50(job, sc, nh, stats); break;
    case 51: shade_fx51(job, sc, nh, stats); break;
    case 57: shade_fx57(job, sc, nh, stats); break;
    case 59: shade_fx59(job, sc, nh, stats); break;
    }
}

INLINE void trace_tile(const render_job *job, R_(tile_scratch) *sc, int tile, sdfc_stats *stats,
                       const int fx) {
    const sdfc_frame *f = job->frame;
    const int collect = job->steps_out || job->lowlane_out;
    R_(ray_batch) *cur = &sc->bounce[0], *next = &sc->bounce[1];
    const int np = R_(camera_tile_rays)(job, tile, cur, sc->pix);
    const size_t prim = (size_t)cur->k.n;
    memset(sc->acc_r, 0, sizeof(float) * prim);
    memset(sc->acc_g, 0, sizeof(float) * prim);
    memset(sc->acc_b, 0, sizeof(float) * prim);
    stats->rays_primary += prim;
    /* The bounce loop: without FX_REFLECT the body ends in an unconditional break, so
     * those variants have no loop at all, only the primary bounce. */
    for (int depth = 0; cur->k.n > 0; depth++) {
        R_(batch_pad)(cur);
        if (depth == 0 && collect) {
            memset(cur->k.steps, 0, sizeof(int32_t) * prim);
            memset(cur->k.lowlane, 0, prim);
        }
        if (depth == 0 && f->cone)
            cone_starts(job, cur, next, stats);
        cur->k.origin = depth == 0 ? NULL : cur->origin; /* primary rays leave no object */
        RUN_KERNEL(job, f->march(KERNEL_RAYS(&cur->k), stats), stats, depth == 0 ? SDFC_KIND_PRIMARY : SDFC_KIND_REFLECTION);
        if (depth == 0 && collect) {
            memcpy(sc->prim_steps, cur->k.steps, sizeof(int32_t) * prim);
            memcpy(sc->prim_low, cur->k.lowlane, prim);
        }
        if (depth == 0 && job->aov)
            record_primary_hits(sc, cur, f->n_objects);
        /* A primary batch's samples are its rays (camera_tile_rays). */
        const int nh = collect_stage(job, sc, cur, fx, depth == 0);
        if (nh == 0)
            break;
        R_(points_pad)(&sc->hits.pts);
        f->normal(KERNEL_POINTS(&sc->hits.pts));
        if (depth == 0 && job->aov)
            record_primary_normals(sc, nh);
        lift_points(&sc->hits, nh);
        shade_stage(job, sc, nh, stats, fx);
        const int mirror = (fx & SDFC_FX_REFLECT) && depth < f->reflection_depth;
        mix_stage(&sc->hits, nh, fx, mirror);
        /* When all of a primary batch's rays hit, hit i's sample is i too. */
        const int in_order = depth == 0 && nh == cur->k.n;
        next->k.n = mirror ? finish_1(job, sc, nh, next, in_order) : finish_0(job, sc, nh, next, in_order);
        if (!(fx & SDFC_FX_REFLECT))
            break;
        stats->rays_reflection += (uint64_t)next->k.n;
        R_(ray_batch) *done = cur;
        cur = next;
        next = done;
    }
    write_pixels(job, sc, np);
}

#define TRACE_TILE_VARIANT(fx)                                                              \
    static void trace_tile_fx##fx(const render_job *job, void *sc, int tile,                \
                                  sdfc_stats *stats) {                                      \
        trace_tile(job, (R_(tile_scratch) *)sc, tile, stats, fx);                           \
    }

/* One variant per consistent mask (shadows none/hard/soft x specular x reflections x
 * ambient none/flat/occluded: 36), the others NULL. */
TRACE_TILE_VARIANT(0) TRACE_TILE_VARIANT(1) TRACE_TILE_VARIANT(2) TRACE_TILE_VARIANT(3) TRACE_TILE_VARIANT(4) TRACE_TILE_VARIANT(5)
TRACE_TILE_VARIANT(6) TRACE_TILE_VARIANT(7) TRACE_TILE_VARIANT(9) TRACE_TILE_VARIANT(11) TRACE_TILE_VARIANT(13) TRACE_TILE_VARIANT(15)
TRACE_TILE_VARIANT(16) TRACE_TILE_VARIANT(17) TRACE_TILE_VARIANT(18) TRACE_TILE_VARIANT(19) TRACE_TILE_VARIANT(20) TRACE_TILE_VARIANT(21)
TRACE_TILE_VARIANT(22) TRACE_TILE_VARIANT(23) TRACE_TILE_VARIANT(25) TRACE_TILE_VARIANT(27) TRACE_TILE_VARIANT(29) TRACE_TILE_VARIANT(31)
TRACE_TILE_VARIANT(48) TRACE_TILE_VARIANT(49) TRACE_TILE_VARIANT(50) TRACE_TILE_VARIANT(51) TRACE_TILE_VARIANT(52) TRACE_TILE_VARIANT(53)
TRACE_TILE_VARIANT(54) TRACE_TILE_VARIANT(55) TRACE_TILE_VARIANT(57) TRACE_TILE_VARIANT(59) TRACE_TILE_VARIANT(61) TRACE_TILE_VARIANT(63)

const trace_tile_fn R_(trace_tile_variants)[SDFC_FX_ALL + 1] = {
    [0] = trace_tile_fx0, [1] = trace_tile_fx1, [2] = trace_tile_fx2, [3] = trace_tile_fx3,
    [4] = trace_tile_fx4, [5] = trace_tile_fx5, [6] = trace_tile_fx6, [7] = trace_tile_fx7,
    [9] = trace_tile_fx9, [11] = trace_tile_fx11, [13] = trace_tile_fx13, [15] = trace_tile_fx15,
    [16] = trace_tile_fx16, [17] = trace_tile_fx17, [18] = trace_tile_fx18, [19] = trace_tile_fx19,
    [20] = trace_tile_fx20, [21] = trace_tile_fx21, [22] = trace_tile_fx22, [23] = trace_tile_fx23,
    [25] = trace_tile_fx25, [27] = trace_tile_fx27, [29] = trace_tile_fx29, [31] = trace_tile_fx31,
    [48] = trace_tile_fx48, [49] = trace_tile_fx49, [50] = trace_tile_fx50, [51] = trace_tile_fx51,
    [52] = trace_tile_fx52, [53] = trace_tile_fx53, [54] = trace_tile_fx54, [55] = trace_tile_fx55,
    [57] = trace_tile_fx57, [59] = trace_tile_fx59, [61] = trace_tile_fx61, [63] = trace_tile_fx63,
};
