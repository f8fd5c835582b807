/* camera.h - primary rays of one tile, in the paper's pinhole model (see sdfc_abi.h). */
#ifndef SDFC_CAMERA_H
#define SDFC_CAMERA_H

#include "render.h"

/* Derives the camera constants and the tile's Z-order table into job; the table is
 * allocated (free with camera_free). Returns 0, or -1 on allocation failure. */
int camera_setup(render_job *job);
void camera_free(render_job *job);

/* Writes the primary rays of tile `tile` into out (pixels in Z order, a pixel's samples
 * consecutive, slot = ray index, weight 1) and each tile pixel's image index into pix.
 * Returns the number of tile pixels. */
int camera_tile_rays(const render_job *job, int tile, ray_batch *out, int32_t *pix);

#endif
