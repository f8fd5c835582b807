/* camera.h - primary rays of one tile, in the paper's pinhole model (see sdfc_abi.h). */
#ifndef SDFC_CAMERA_H
#define SDFC_CAMERA_H

#include "render.h"

/* Derives the camera constants (float for an f32 frame, double for an f64 one) and the
 * tile's Z-order table into job; the table is allocated (free with camera_free).
 * Returns 0, or -1 on allocation failure. camera_tile_rays(_f64) is in render_real.h. */
int camera_setup(render_job *job);
void camera_free(render_job *job);

#endif
