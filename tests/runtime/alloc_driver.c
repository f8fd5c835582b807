/* alloc_driver.c - renders easy_scene with the runtime linked in, allocator and
 * pthread_create wrapped (-Wl,--wrap=malloc,--wrap=calloc,--wrap=aligned_alloc,
 * --wrap=pthread_create).
 *
 * First the allocation numbered `fail_at` (from 0, within one render) and every later
 * one fail, for fail_at = 0, 1, ... until a render succeeds: each failure must return
 * -1 cleanly (sanitizers catch leaks and bad accesses). Prints "fail_at status
 * allocations" per render. Then every pthread_create fails: the render must still
 * succeed, on the calling thread, with the same image; prints "threads status same".
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sdfc_abi.h"

void sdfc_march(sdfc_rays *rays, sdfc_stats *stats);
void sdfc_shadow(sdfc_rays *rays, sdfc_stats *stats);
void sdfc_normal(sdfc_points *pts);

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_aligned_alloc(size_t align, size_t n);

static long calls, fail_at = -1;

static int should_fail(void) { return fail_at >= 0 && calls++ >= fail_at; }

int __real_pthread_create(pthread_t *t, const pthread_attr_t *a, void *(*fn)(void *), void *arg);

static int fail_threads;

int __wrap_pthread_create(pthread_t *t, const pthread_attr_t *a, void *(*fn)(void *), void *arg) {
    return fail_threads ? 11 /* EAGAIN */ : __real_pthread_create(t, a, fn, arg);
}

void *__wrap_malloc(size_t n) { return should_fail() ? NULL : __real_malloc(n); }
void *__wrap_calloc(size_t n, size_t size) { return should_fail() ? NULL : __real_calloc(n, size); }
void *__wrap_aligned_alloc(size_t align, size_t n) {
    return should_fail() ? NULL : __real_aligned_alloc(align, n);
}

int main(int argc, char **argv) {
    const int threads = argc > 1 ? atoi(argv[1]) : 2;
    const int W = 37, H = 23;
    static const float su[4] = {0, 1, 0, 1}, sv[4] = {0, 0, 1, 1};
    const sdfc_light light = {{20, 29, 11}, {10000, 10000, 10000}, 1, 0};
    const sdfc_material mats[3] = {
        {{1, 1, 1}, 1, 0, 15}, {{1, 0, 1}, 0, 1, 15}, {{1, 1, 0}, 1, 0, 15}};
    sdfc_frame f;
    memset(&f, 0, sizeof f);
    f.width = W, f.height = H, f.samples = 2, f.n_samples = 4;
    f.sample_u = su, f.sample_v = sv;
    const float cam[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(f.camera, cam, sizeof cam);
    f.tan_half_fov = 0.57735026f, f.max_distance = 100, f.t_start = 1e-5f, f.shadow_t_start = 1e-4f;
    f.reflection_depth = 3, f.effects = 7, f.n_lights = 1, f.n_objects = 3;
    f.lights = &light, f.materials = mats;
    f.march = sdfc_march, f.shadow = sdfc_shadow, f.normal = sdfc_normal;
    f.tile = 8, f.collect = 1;

    float *rgb = __real_malloc(sizeof(float) * W * H * 3);
    uint32_t *steps = __real_malloc(sizeof(uint32_t) * W * H);
    uint8_t *low = __real_malloc((size_t)W * H);
    for (fail_at = 0;; fail_at++) {
        sdfc_stats st;
        calls = 0;
        const int status = sdfc_render(&f, threads, rgb, &st, steps, low);
        printf("%ld %d %ld\n", fail_at, status, calls);
        if (status == 0)
            break;
    }
    fail_at = -1;
    fail_threads = 1;
    float *again = __real_malloc(sizeof(float) * W * H * 3);
    sdfc_stats st;
    const int status = sdfc_render(&f, threads, again, &st, steps, low);
    printf("threads %d %d\n", status, memcmp(rgb, again, sizeof(float) * W * H * 3) == 0);
    free(again);
    free(rgb);
    free(steps);
    free(low);
    return 0;
}
