/* sdfc_runtime.c - sdfc_render(_region): checks a frame, cuts it (or a region of it) into
 * tiles and runs the workers.
 *
 * Everything a render allocates is allocated here, before any thread starts, so an
 * allocation failure returns -1 with nothing half done. Each worker owns its scratch
 * and its stats; tiles go to whichever worker asks next (one atomic counter), and the
 * stats are summed once all workers have joined. A render started with a cancel flag
 * (sdfc_render_cancellable) checks it before each tile: once it is set, no worker takes
 * another tile, so the call returns within one tile's time with status -3.
 */
#include <stdlib.h>
#include <string.h>

#include "camera.h"
#include "pool.h"
#include "shade.h"

#define MAX_TILE 256
#define MAX_THREADS 256

enum { RENDER_OK = 0, RENDER_NO_MEMORY = -1, RENDER_BAD_FRAME = -2, RENDER_CANCELLED = -3 };

/* A worker's scratch, of the frame's precision (render_real.h). Both kinds begin with
 * their stats (a common initial sequence), so the stats are read through .f32 for either. */
typedef union worker_scratch {
    tile_scratch f32;
    tile_scratch_f64 f64;
} worker_scratch;

typedef struct worker_pool {
    render_job *job;
    trace_tile_fn trace;
    worker_scratch *scratch; /* one per worker, each with its own stats */
} worker_pool;

/* The scratch of the frame's precision. */
static int worker_scratch_alloc(worker_scratch *s, const render_job *job) {
    return job->frame->precision == SDFC_PRECISION_F64 ? scratch_alloc_f64(&s->f64, job)
                                                       : scratch_alloc(&s->f32, job);
}

static void worker_scratch_free(worker_scratch *s, const render_job *job) {
    if (job->frame->precision == SDFC_PRECISION_F64)
        scratch_free_f64(&s->f64);
    else
        scratch_free(&s->f32);
}

static void run_worker(void *arg, int w) {
    worker_pool *wp = arg;
    for (;;) {
        if (wp->job->cancel && __atomic_load_n(wp->job->cancel, __ATOMIC_RELAXED))
            return;
        const int tile = atomic_fetch_add(&wp->job->next_tile, 1);
        if (tile >= wp->job->n_tiles)
            return;
        const int timed = wp->job->frame->collect;
        const uint64_t t0 = timed ? pool_cpu_ns() : 0;
        wp->trace(wp->job, &wp->scratch[w], tile, &wp->scratch[w].f32.stats);
        if (timed)
            wp->scratch[w].f32.stats.trace_ns += pool_cpu_ns() - t0;
        if (wp->job->frame->progress)
            __atomic_fetch_add(&wp->job->frame->progress[0], 1, __ATOMIC_RELAXED);
    }
}

static int count_shadow_lights(const sdfc_frame *f) {
    int n = 0;
    for (int l = 0; l < f->n_lights; l++)
        n += f->lights[l].shadows != 0;
    return n;
}

static int frame_is_valid(const sdfc_frame *f) {
    if (f->width <= 0 || f->height <= 0 || (long long)f->width * f->height > INT32_MAX / 4)
        return 0;
    if (f->samples <= 0 || f->n_samples <= 0 || !f->sample_u || !f->sample_v)
        return 0;
    if (f->n_lights < 0 || (f->n_lights > 0 && !f->lights))
        return 0;
    if (f->n_objects < 0 || (f->n_objects > 0 && !f->materials))
        return 0;
    if (!f->march || !f->normal)
        return 0;
    if (f->precision != SDFC_PRECISION_F32 && f->precision != SDFC_PRECISION_F64)
        return 0;
    const int fx = f->effects & SDFC_FX_ALL;
    if (!fx_consistent(fx))
        return 0;
    if ((fx & SDFC_FX_SHADOWS) && count_shadow_lights(f) > 0 && !((fx & SDFC_FX_SOFT) ? f->soft_shadow : f->shadow))
        return 0;
    if ((fx & SDFC_FX_AO) && !f->occlusion)
        return 0;
    return 1;
}

static void add_stats(sdfc_stats *to, const sdfc_stats *s) {
    to->rays_primary += s->rays_primary;
    to->rays_shadow += s->rays_shadow;
    to->rays_reflection += s->rays_reflection;
    to->steps += s->steps;
    to->evals += s->evals;
    to->exhausted += s->exhausted;
    to->packet_iters += s->packet_iters;
    for (int k = 0; k <= SDFC_MAX_WIDTH; k++)
        to->lanes[k] += s->lanes[k];
    for (int k = 0; k < SDFC_KINDS; k++) {
        to->kind_steps[k] += s->kind_steps[k];
        to->kind_evals[k] += s->kind_evals[k];
        to->kind_ns[k] += s->kind_ns[k];
    }
    to->trace_ns += s->trace_ns;
    to->nodes += s->nodes;
}

static int tile_edge(const sdfc_frame *f) {
    int tile = f->tile > 0 ? f->tile : SDFC_DEFAULT_TILE;
    const int longest = f->width > f->height ? f->width : f->height;
    tile = tile < longest ? tile : longest;
    return tile < MAX_TILE ? tile : MAX_TILE;
}

static int worker_count(int threads, int n_tiles) {
    int n = threads > 0 ? threads : pool_cores();
    n = n < MAX_THREADS ? n : MAX_THREADS;
    return n < n_tiles ? n : n_tiles;
}

/* Allocates everything, runs the workers, frees everything. */
static int render_tiles(render_job *job, int threads, sdfc_stats *stats) {
    const sdfc_frame *f = job->frame;
    /* The variant the frame asks for, even FX_SHADOWS with no shadowing light: the
     * generic build (--no-specialize) runs the full variant and switches effects off by
     * data; its shadow pass then finds no light to trace and calls no kernel. */
    const int fx = f->effects & SDFC_FX_ALL;  /* consistent: frame_is_valid checked it */
    const int workers = worker_count(threads, job->n_tiles);

    const trace_tile_fn *variants = f->precision == SDFC_PRECISION_F64 ? trace_tile_variants_f64 : trace_tile_variants;
    worker_pool wp = {job, variants[fx], NULL};
    const size_t bytes = sizeof *wp.scratch * (size_t)workers; /* a multiple of SDFC_ALIGN */
    wp.scratch = aligned_alloc(SDFC_ALIGN, bytes);
    int status = wp.scratch ? RENDER_OK : RENDER_NO_MEMORY;
    if (wp.scratch)
        memset(wp.scratch, 0, bytes);
    for (int w = 0; w < workers && status == RENDER_OK; w++)
        if (worker_scratch_alloc(&wp.scratch[w], job) != 0)
            status = RENDER_NO_MEMORY;

    if (status == RENDER_OK) {
        const int ran = pool_run(workers, run_worker, &wp);
        if (stats) {
            memset(stats, 0, sizeof *stats);
            for (int w = 0; w < ran; w++)
                add_stats(stats, &wp.scratch[w].f32.stats);
        }
    }
    for (int w = 0; wp.scratch && w < workers; w++)
        worker_scratch_free(&wp.scratch[w], job);
    free(wp.scratch);
    return status;
}

/* The one render: a region of the frame, stoppable by *cancel (both optional). */
int sdfc_render_region_cancellable(const sdfc_frame *frame, int x0, int y0, int w, int h, int threads,
                         float *rgb_out, sdfc_stats *stats, uint32_t *steps_out, uint8_t *lowlane_out,
                         const sdfc_aov_out *aov, const volatile int32_t *cancel) {
    if (!frame || !rgb_out || !frame_is_valid(frame))
        return RENDER_BAD_FRAME;
    if (x0 < 0 || y0 < 0 || w <= 0 || h <= 0 || x0 > frame->width - w || y0 > frame->height - h)
        return RENDER_BAD_FRAME;
    render_job job;
    memset(&job, 0, sizeof job);
    job.frame = frame;
    job.x0 = x0;
    job.y0 = y0;
    job.w = w;
    job.h = h;
    job.tile = tile_edge(frame);  /* the whole frame's tile edge, so its grid is the same */
    job.tx0 = x0 / job.tile;
    job.ty0 = y0 / job.tile;
    job.tiles_x = (x0 + w + job.tile - 1) / job.tile - job.tx0;
    job.tiles_y = (y0 + h + job.tile - 1) / job.tile - job.ty0;
    job.n_tiles = job.tiles_x * job.tiles_y;
    job.n_shadow_lights = (frame->effects & SDFC_FX_SHADOWS) ? count_shadow_lights(frame) : 0;
    job.rgb_out = rgb_out;
    job.steps_out = frame->collect ? steps_out : NULL;
    job.lowlane_out = frame->collect ? lowlane_out : NULL;
    job.aov = aov && (aov->depth || aov->normal || aov->object) ? aov : NULL;
    atomic_init(&job.next_tile, 0);
    job.cancel = cancel;
    if (frame->progress) {
        __atomic_store_n(&frame->progress[1], job.n_tiles, __ATOMIC_RELAXED);
        __atomic_store_n(&frame->progress[0], 0, __ATOMIC_RELAXED);
    }
    if (camera_setup(&job) != 0)
        return RENDER_NO_MEMORY;
    int status = render_tiles(&job, threads, stats);
    if (status == RENDER_OK && cancel && __atomic_load_n(cancel, __ATOMIC_RELAXED))
        status = RENDER_CANCELLED;
    camera_free(&job);
    return status;
}

int sdfc_render_region(const sdfc_frame *frame, int x0, int y0, int w, int h, int threads,
                       float *rgb_out, sdfc_stats *stats, uint32_t *steps_out,
                       uint8_t *lowlane_out, const sdfc_aov_out *aov) {
    return sdfc_render_region_cancellable(frame, x0, y0, w, h, threads, rgb_out, stats, steps_out, lowlane_out, aov, NULL);
}

int sdfc_render_cancellable(const sdfc_frame *frame, int threads, float *rgb_out, sdfc_stats *stats,
                            uint32_t *steps_out, uint8_t *lowlane_out, const sdfc_aov_out *aov,
                            const volatile int32_t *cancel) {
    if (!frame)
        return RENDER_BAD_FRAME;
    return sdfc_render_region_cancellable(frame, 0, 0, frame->width, frame->height, threads, rgb_out, stats, steps_out,
                         lowlane_out, aov, cancel);
}

int sdfc_render_aov(const sdfc_frame *frame, int threads, float *rgb_out, sdfc_stats *stats,
                    uint32_t *steps_out, uint8_t *lowlane_out, const sdfc_aov_out *aov) {
    return sdfc_render_cancellable(frame, threads, rgb_out, stats, steps_out, lowlane_out, aov, NULL);
}

int sdfc_render(const sdfc_frame *frame, int threads, float *rgb_out, sdfc_stats *stats,
                uint32_t *steps_out, uint8_t *lowlane_out) {
    return sdfc_render_cancellable(frame, threads, rgb_out, stats, steps_out, lowlane_out, NULL, NULL);
}

int sdfc_abi_version(void) { return SDFC_ABI_VERSION; }
