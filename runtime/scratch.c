/* scratch.c - a worker's tile scratch: every SoA array of a tile in one aligned block.
 *
 * The block is laid out twice by the same function: once to measure it, once to carve
 * it, so the sizes can never disagree with the pointers. Compiled once per real type
 * (real.h; scratch_f64.c): every CARVE sizes its array by its own element type, so the
 * f64 block holds doubles wherever render_real.h says REAL.
 */
#include <stdlib.h>
#include <string.h>

#include "render.h"

typedef struct carver {
    char *base;    /* NULL while measuring */
    size_t used;
} carver;

static void *carve(carver *c, size_t count, size_t elem) {
    size_t bytes = (count * elem + SDFC_ALIGN - 1) / SDFC_ALIGN * SDFC_ALIGN;
    void *p = c->base ? c->base + c->used : NULL;
    c->used += bytes;
    return p;
}

#define CARVE(c, ptr, count) ((ptr) = carve((c), (count), sizeof *(ptr)))

static void carve_rays(carver *c, R_(ray_batch) *b, size_t cap) {
    RAYS_T *k = &b->k;
    memset(b, 0, sizeof *b);
    CARVE(c, k->ox, cap); CARVE(c, k->oy, cap); CARVE(c, k->oz, cap);
    CARVE(c, k->dx, cap); CARVE(c, k->dy, cap); CARVE(c, k->dz, cap);
    CARVE(c, k->t, cap); CARVE(c, k->tmax, cap);
    CARVE(c, k->obj, cap); CARVE(c, k->steps, cap); CARVE(c, k->lowlane, cap);
    CARVE(c, b->slot, cap); CARVE(c, b->weight, cap); CARVE(c, b->origin, cap);
    CARVE(c, k->vis, cap);
    float *softness;
    CARVE(c, softness, cap);
    k->softness = softness;
}

static void carve_hits(carver *c, R_(hit_set) *h, size_t cap) {
    POINTS_T *p = &h->pts;
    memset(h, 0, sizeof *h);
    CARVE(c, p->px, cap); CARVE(c, p->py, cap); CARVE(c, p->pz, cap);
    CARVE(c, p->obj, cap);
    CARVE(c, p->nx, cap); CARVE(c, p->ny, cap); CARVE(c, p->nz, cap);
    CARVE(c, h->slot, cap); CARVE(c, h->weight, cap);
    CARVE(c, h->vx, cap); CARVE(c, h->vy, cap); CARVE(c, h->vz, cap);
    CARVE(c, h->cr, cap); CARVE(c, h->cg, cap); CARVE(c, h->cb, cap);
    CARVE(c, h->kd, cap); CARVE(c, h->ks, cap); CARVE(c, h->ns, cap);
    CARVE(c, h->dr, cap); CARVE(c, h->dg, cap); CARVE(c, h->db, cap);
    CARVE(c, h->sr, cap); CARVE(c, h->sg, cap); CARVE(c, h->sb, cap);
    CARVE(c, h->rx, cap); CARVE(c, h->ry, cap); CARVE(c, h->rz, cap);
    CARVE(c, h->lx, cap); CARVE(c, h->ly, cap); CARVE(c, h->lz, cap);
    CARVE(c, h->llen, cap); CARVE(c, h->ldn, cap);
    CARVE(c, h->reach, cap);
    CARVE(c, h->ao, cap);
    CARVE(c, p->occ, cap);
}

static void carve_scratch(carver *c, R_(tile_scratch) *sc, size_t rays, size_t shadow, size_t vis) {
    carve_rays(c, &sc->bounce[0], rays);
    carve_rays(c, &sc->bounce[1], rays);
    carve_rays(c, &sc->shadow, shadow);
    sc->shadow.k.origin = sc->shadow.origin; /* every shadow ray has one */
    carve_hits(c, &sc->hits, rays);
    CARVE(c, sc->vis, vis);
    CARVE(c, sc->acc_r, rays); CARVE(c, sc->acc_g, rays); CARVE(c, sc->acc_b, rays);
    CARVE(c, sc->prim_steps, rays);
    CARVE(c, sc->prim_low, rays);
    CARVE(c, sc->prim_t, rays);
    CARVE(c, sc->prim_nx, rays); CARVE(c, sc->prim_ny, rays); CARVE(c, sc->prim_nz, rays);
    CARVE(c, sc->prim_obj, rays);
    CARVE(c, sc->pix, rays);
    CARVE(c, sc->hit_index, rays);
    CARVE(c, sc->pix_r, rays); CARVE(c, sc->pix_g, rays); CARVE(c, sc->pix_b, rays);
}

int R_(scratch_alloc)(R_(tile_scratch) *sc, const render_job *job) {
    size_t tile_pixels = (size_t)job->tile * (size_t)job->tile;
    size_t rays = tile_pixels * (size_t)job->frame->n_samples;
    const int lights = job->n_shadow_lights > 0 ? job->n_shadow_lights : 1;
    const int batched = lights < SHADOW_LIGHTS_PER_BATCH ? lights : SHADOW_LIGHTS_PER_BATCH;
    memset(sc, 0, sizeof *sc);
    if (rays > (size_t)(INT32_MAX / 2) / (size_t)lights)
        return -1;
    sc->cap_rays = round_up_width((int)rays);
    sc->cap_shadow = sc->cap_rays * batched;
    const size_t vis_cells = (size_t)sc->cap_rays * (size_t)lights;

    carver measure = {NULL, 0};
    carve_scratch(&measure, sc, (size_t)sc->cap_rays, (size_t)sc->cap_shadow, vis_cells);
    sc->block = aligned_alloc(SDFC_ALIGN, measure.used);
    if (!sc->block)
        return -1;
    carver cut = {sc->block, 0};
    carve_scratch(&cut, sc, (size_t)sc->cap_rays, (size_t)sc->cap_shadow, vis_cells);
    /* Every batch a kernel sees carries the frame's parameter block. */
    sc->bounce[0].k.params = sc->bounce[1].k.params = sc->shadow.k.params = job->frame->params;
    sc->hits.pts.params = job->frame->params;
    return 0;
}

void R_(scratch_free)(R_(tile_scratch) *sc) {
    free(sc->block);
    sc->block = NULL;
}

void R_(batch_pad)(R_(ray_batch) *b) {
    RAYS_T *k = &b->k;
    for (int i = k->n; i < round_up_width(k->n); i++) {
        k->ox[i] = k->oy[i] = k->oz[i] = 0.0f;
        k->dx[i] = k->dy[i] = 0.0f;
        k->dz[i] = 1.0f;
        k->t[i] = k->tmax[i] = 0.0f;
        k->obj[i] = -1;
        k->steps[i] = 0;
        k->lowlane[i] = 0;
        k->vis[i] = 1.0f;
        ((float *)k->softness)[i] = 0.0f;
        b->origin[i] = -1;
        b->slot[i] = 0;
        b->weight[i] = 0.0f;
    }
}

void R_(points_pad)(POINTS_T *p) {
    for (int i = p->n; i < round_up_width(p->n); i++) {
        p->px[i] = p->py[i] = p->pz[i] = 0.0f;
        p->obj[i] = 0;
        p->nx[i] = p->nz[i] = 0.0f;
        p->ny[i] = 1.0f;
        p->occ[i] = 0.0f;
    }
}
