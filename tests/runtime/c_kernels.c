/* c_kernels.c - scalar stand-ins for generated kernels: easy_scene, per sdfc_abi.h.
 *
 * ../shared/seed-scenes/scenes/easy_scene.json (and its _no_reflections twin, same
 * geometry): a plane and two spheres, every constant camera-relative (minus the camera
 * position (0, 1, 9)). The march follows the paper's model (hit when the nearest
 * distance <= 1e-5 t, first object within the threshold wins) with a 10000-step cap,
 * and emulates 8-wide packets of consecutive rays for the lane statistics, so the
 * runtime's stats and collect paths can be tested without the code generator.
 *
 * sdfc_march_record is sdfc_march that also keeps the first batch it sees (directions
 * and whether every array is 64-byte aligned), for the ray-order test.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "sdfc_abi.h"

#define N_OBJECTS 3
#define HIT_EPSILON 1e-5f
#define SHADOW_EPSILON 1e-4f
#define MAX_STEPS 10000
#define NORMAL_H 1e-4f
#define PACKET 8

/* Exact distance; the plane's normal is unit here. */
static float sd_plane(float x, float y, float z, float nx, float ny, float nz, float ox, float oy, float oz) {
    return nx * (x - ox) + ny * (y - oy) + nz * (z - oz);
}

/* Exact distance. */
static float sd_sphere(float x, float y, float z, float cx, float cy, float cz, float r) {
    const float dx = x - cx, dy = y - cy, dz = z - cz;
    return sqrtf(dx * dx + dy * dy + dz * dz) - r;
}

static float object_distance(int obj, float x, float y, float z) {
    switch (obj) {
    case 0: return sd_plane(x, y, z, 0.0f, 1.0f, 0.0f, 0.0f, -1.0f, -9.0f);
    case 1: return sd_sphere(x, y, z, 0.0f, 1.0f, -9.0f, 3.0f);
    default: return sd_sphere(x, y, z, 5.0f, 1.0f, -9.0f, 2.0f);
    }
}

/* Sphere-traces ray i; returns its iterations. Out: t, obj (-1: reached tmax). */
static int trace_ray(sdfc_rays *r, int i, float eps, sdfc_stats *stats) {
    float t = r->t[i];
    const float tmax = r->tmax[i];
    int steps = 0, obj = -1, nearest = 0;
    while (t < tmax) {
        if (steps == MAX_STEPS) {
            obj = nearest;
            stats->exhausted++;
            break;
        }
        const float x = r->ox[i] + t * r->dx[i];
        const float y = r->oy[i] + t * r->dy[i];
        const float z = r->oz[i] + t * r->dz[i];
        float dmin = INFINITY;
        int hit = -1;
        for (int k = 0; k < N_OBJECTS; k++) {
            const float d = object_distance(k, x, y, z);
            if (d < dmin) {
                dmin = d;
                nearest = k;
            }
            if (hit < 0 && d <= eps * t)
                hit = k;
        }
        stats->evals += N_OBJECTS;
        steps++;
        if (hit >= 0) {
            obj = hit;
            break;
        }
        t += dmin;
    }
    r->t[i] = t;
    r->obj[i] = obj;
    return steps;
}

/* Traces every ray, then books the iterations as 8-wide packets of consecutive rays
 * would have run them: a packet runs until its longest ray is done. */
static void trace_batch(sdfc_rays *r, float eps, sdfc_stats *stats) {
    for (int base = 0; base < r->n; base += PACKET) {
        const int end = base + PACKET < r->n ? base + PACKET : r->n;
        int steps[PACKET], longest = 0;
        for (int i = base; i < end; i++) {
            steps[i - base] = trace_ray(r, i, eps, stats);
            stats->steps += (uint64_t)steps[i - base];
            longest = steps[i - base] > longest ? steps[i - base] : longest;
        }
        for (int it = 0; it < longest; it++) {
            int live = 0;
            for (int j = 0; j < end - base; j++)
                live += steps[j] > it;
            stats->lanes[live]++;
            stats->packet_iters++;
        }
        for (int i = base; i < end; i++) {
            const int s = steps[i - base];
            int live = 0;
            for (int j = 0; j < end - base && s > 0; j++)
                live += steps[j] > s - 1;
            if (r->steps)
                r->steps[i] = s;
            if (r->lowlane)
                r->lowlane[i] = s > 0 && live * 4 <= PACKET;
        }
    }
}

void sdfc_march(sdfc_rays *rays, sdfc_stats *stats) { trace_batch(rays, HIT_EPSILON, stats); }

void sdfc_shadow(sdfc_rays *rays, sdfc_stats *stats) { trace_batch(rays, SHADOW_EPSILON, stats); }

void sdfc_normal(sdfc_points *pts) {
    const float h = NORMAL_H;
    for (int i = 0; i < pts->n; i++) {
        const int o = pts->obj[i];
        const float x = pts->px[i], y = pts->py[i], z = pts->pz[i];
        const float gx = object_distance(o, x + h, y, z) - object_distance(o, x - h, y, z);
        const float gy = object_distance(o, x, y + h, z) - object_distance(o, x, y - h, z);
        const float gz = object_distance(o, x, y, z + h) - object_distance(o, x, y, z - h);
        const float len = sqrtf(gx * gx + gy * gy + gz * gz);
        if (len > 0.0f) {
            pts->nx[i] = gx / len;
            pts->ny[i] = gy / len;
            pts->nz[i] = gz / len;
        } else {
            pts->nx[i] = 0.0f;
            pts->ny[i] = 1.0f;
            pts->nz[i] = 0.0f;
        }
    }
}

#define RECORD_CAP 4096
float recorded_dx[RECORD_CAP], recorded_dy[RECORD_CAP], recorded_dz[RECORD_CAP];
int recorded_n = -1;
int recorded_aligned = 0;

static int aligned64(const void *p) { return ((uintptr_t)p & 63u) == 0; }

void sdfc_march_record(sdfc_rays *rays, sdfc_stats *stats) {
    if (recorded_n < 0 && rays->n <= RECORD_CAP) {
        recorded_n = rays->n;
        memcpy(recorded_dx, rays->dx, sizeof(float) * (size_t)rays->n);
        memcpy(recorded_dy, rays->dy, sizeof(float) * (size_t)rays->n);
        memcpy(recorded_dz, rays->dz, sizeof(float) * (size_t)rays->n);
        const void *arrays[] = {rays->ox, rays->oy, rays->oz, rays->dx, rays->dy, rays->dz,
                                rays->t, rays->tmax, rays->obj, rays->steps, rays->lowlane};
        recorded_aligned = 1;
        for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; k++)
            recorded_aligned &= aligned64(arrays[k]);
    }
    sdfc_march(rays, stats);
}
