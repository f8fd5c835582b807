/* sdfc_scene.h - entry points of a scene compiled by `sdfc compile OUT.o`.
 *
 * OUT.o holds the scene's kernels (sdfc_march, sdfc_normal and, when a light casts
 * shadows, sdfc_shadow) and its frame description; link it with the sdfc runtime
 * (the C sources beside this header, or OUT.so). `sdfc compile` writes this file as
 * OUT.h, after a first comment line naming the scene and its size.
 */
#ifndef SDFC_SCENE_H
#define SDFC_SCENE_H

#include "sdfc_abi.h"

/* Fills *frame with the compiled scene's frame (camera, lights, materials, samples,
 * kernels) at width x height; 0 keeps the scene's own size.
 * The arrays it points to are constant and live as long as the program. Returns 0. */
int sdfc_scene_frame(sdfc_frame *frame, int width, int height);

/* Renders the scene with sdfc_render: rgb_out receives width*height*3 floats (linear,
 * unclamped, row-major from the top-left); 0 for width or height keeps the scene's
 * size. threads <= 0 uses every core. Returns sdfc_render's status (0 = success). */
int sdfc_scene_render(int width, int height, int threads, float *rgb_out);

#endif
