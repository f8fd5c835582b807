/* camera.c - primary rays: the paper's pinhole camera, no half-pixel offset.
 *
 * Rays are ordered so that packets are coherent: tile pixels in Z (Morton) order and a
 * pixel's samples next to each other, so with 2x2 samples every aligned group of 8 rays
 * covers 2x1 pixels and every group of 16 covers 2x2.
 *
 * The rays are computed in REAL (real.h): float from the frame's float camera for f32
 * frames, double from camera_f64 and tan_half_fov_f64 for f64 frames (camera_f64.c),
 * so neighbouring primary directions of a narrow field of view are not a few float
 * steps apart. camera_setup and camera_free are the f32 unit's only.
 */
#include <math.h>
#include <stdlib.h>

#include "camera.h"

#if !REAL_IS_F64
/* Gathers the even bits of v (bit 0, 2, ..., 14) into the low 8 bits. */
static unsigned even_bits(unsigned v) {
    unsigned r = 0;
    for (int b = 0; b < 8; b++)
        r |= ((v >> (2 * b)) & 1u) << b;
    return r;
}

int camera_setup(render_job *job) {
    const sdfc_frame *f = job->frame;
    int span = 1;
    while (span < job->tile)
        span *= 2;
    const size_t pixels = (size_t)job->tile * (size_t)job->tile, rays = pixels * (size_t)f->n_samples;
    uint16_t *ox = malloc(sizeof *ox * pixels);
    uint16_t *oy = malloc(sizeof *oy * pixels);
    int32_t *ru = malloc(sizeof *ru * rays), *rv = malloc(sizeof *rv * rays);
    float *su = malloc(sizeof *su * rays), *sv = malloc(sizeof *sv * rays);
    if (!ox || !oy || !ru || !rv || !su || !sv) {
        free(ox);
        free(oy);
        free(ru);
        free(rv);
        free(su);
        free(sv);
        return -1;
    }
    int n = 0;
    for (unsigned code = 0; code < (unsigned)span * (unsigned)span; code++) {
        unsigned x = even_bits(code), y = even_bits(code >> 1);
        if ((int)x < job->tile && (int)y < job->tile) {
            ox[n] = (uint16_t)x;
            oy[n] = (uint16_t)y;
            n++;
        }
    }
    job->order_x = ox;
    job->order_y = oy;
    job->order_n = n;
    const int S = f->samples, ns = f->n_samples;
    for (int k = 0; k < n; k++)
        for (int j = 0; j < ns; j++) {
            ru[k * ns + j] = S * ox[k];
            rv[k * ns + j] = S * oy[k];
            su[k * ns + j] = f->sample_u[j];
            sv[k * ns + j] = f->sample_v[j];
        }
    job->ray_u = ru;
    job->ray_v = rv;
    job->ray_su = su;
    job->ray_sv = sv;

    if (f->precision == SDFC_PRECISION_F64) {
        const double ratio = (double)f->width / (double)f->height, angle = f->tan_half_fov_f64;
        job->cam_angle_f64 = angle;
        job->cam_ra_f64 = ratio * angle;
        job->cam_sx_f64 = 2.0 * ratio * angle / (double)(f->samples * f->width);
        job->cam_sy_f64 = 2.0 * angle / (double)(f->samples * f->height);
        return 0;
    }
    float ratio = (float)f->width / (float)f->height;
    float angle = f->tan_half_fov;
    job->cam_angle = angle;
    job->cam_ra = ratio * angle;
    job->cam_sx = 2.0f * ratio * angle / (float)(f->samples * f->width);
    job->cam_sy = 2.0f * angle / (float)(f->samples * f->height);
    return 0;
}

void camera_free(render_job *job) {
    free((void *)job->order_x);
    free((void *)job->order_y);
    free((void *)job->ray_u);
    free((void *)job->ray_v);
    free((void *)job->ray_su);
    free((void *)job->ray_sv);
    job->order_x = job->order_y = NULL;
    job->ray_u = job->ray_v = NULL;
    job->ray_su = job->ray_sv = NULL;
}

#endif

int R_(camera_tile_rays)(const render_job *job, int tile, R_(ray_batch) *out, int32_t *pix) {
    const sdfc_frame *f = job->frame;
    const int W = f->width, S = f->samples, ns = f->n_samples;
    /* The tile on the full frame's grid, and the part of it inside the region. */
    const int x0 = (job->tx0 + tile % job->tiles_x) * job->tile;
    const int y0 = (job->ty0 + tile / job->tiles_x) * job->tile;
    const int rx1 = job->x0 + job->w, ry1 = job->y0 + job->h;
    const int lo_x = job->x0 > x0 ? job->x0 - x0 : 0, lo_y = job->y0 > y0 ? job->y0 - y0 : 0;
    const int w = rx1 - x0 < job->tile ? rx1 - x0 : job->tile;
    const int h = ry1 - y0 < job->tile ? ry1 - y0 : job->tile;

    RAYS_T *r = &out->k;
    REAL *restrict dx = r->dx, *restrict dy = r->dy, *restrict dz = r->dz;
    const int whole = lo_x == 0 && lo_y == 0 && w == job->tile && h == job->tile;
    int np = 0;
    if (whole) {
        /* A whole tile (every tile of a whole-frame render but the last column and row):
         * every pixel of the order, its rays' grid coordinates from the job's tables. */
        const uint16_t *restrict tx = job->order_x, *restrict ty = job->order_y;
        np = job->order_n;
        PER_RAY
        for (int k = 0; k < np; k++)
            pix[k] = (y0 + ty[k]) * W + x0 + tx[k];
        const int32_t *restrict ru = job->ray_u, *restrict rv = job->ray_v;
        const float *restrict su = job->ray_su, *restrict sv = job->ray_sv;
        const int u0 = S * x0, v0 = S * y0;
        /* S (x0 + x) + offset: the integer first (exact), then one rounding, as below */
        PER_RAY
        for (int i = 0; i < np * ns; i++) {
            dx[i] = (REAL)(u0 + ru[i]) + su[i];
            dy[i] = (REAL)(v0 + rv[i]) + sv[i];
        }
    } else {
        /* Each tile pixel inside the region: its image index, and its sample-grid
         * coordinates (u, v) staged in dx, dy: S x (its column, row) plus each sample's
         * offset. */
        const float *restrict su = f->sample_u, *restrict sv = f->sample_v;
        for (int k = 0; k < job->order_n; k++) {
            const int x = job->order_x[k], y = job->order_y[k];
            if (!(x >= lo_x && x < w && y >= lo_y && y < h))
                continue;
            pix[np] = (y0 + y) * W + x0 + x;
            const REAL u0 = (REAL)(S * (x0 + x)), v0 = (REAL)(S * (y0 + y));
            for (int j = 0; j < ns; j++) {
                dx[np * ns + j] = u0 + su[j];
                dy[np * ns + j] = v0 + sv[j];
            }
            np++;
        }
    }
    const int n = np * ns;
    const REAL sx = job->R_(cam_sx), sy = job->R_(cam_sy), ra = job->R_(cam_ra), angle = job->R_(cam_angle);
#if REAL_IS_F64
    const double *m = f->camera_f64;
#else
    const float *m = f->camera;
#endif
    const REAL m0 = m[0], m1 = m[1], m2 = m[2], m3 = m[3], m4 = m[4], m5 = m[5];
    const REAL m6 = m[6], m7 = m[7], m8 = m[8];
    const REAL t0 = f->t_start, tmax = f->max_distance;
    REAL *restrict ox = r->ox, *restrict oy = r->oy, *restrict oz = r->oz;
    REAL *restrict t = r->t, *restrict tm = r->tmax;
    float *restrict wt = out->weight;
    int32_t *restrict slot = out->slot;
    PER_RAY
    for (int i = 0; i < n; i++) {
        const REAL x = dx[i] * sx - ra;
        const REAL y = angle - dy[i] * sy;
        const REAL len = SQRT_R(x * x + y * y + (REAL)1);
        const REAL cx = x / len, cy = y / len, cz = (REAL)-1 / len;
        dx[i] = m0 * cx + m1 * cy + m2 * cz;
        dy[i] = m3 * cx + m4 * cy + m5 * cz;
        dz[i] = m6 * cx + m7 * cy + m8 * cz;
        ox[i] = oy[i] = oz[i] = 0.0f;
        t[i] = t0;
        tm[i] = tmax;
        wt[i] = 1.0f;
        slot[i] = i;
    }
    r->n = n;
    return np;
}
