/* shade.h - one tile traced and shaded, in one variant per combination of effects. */
#ifndef SDFC_SHADE_H
#define SDFC_SHADE_H

#include "render.h"

/* Renders tile `tile` of job into job->rgb_out (and the collect outputs), using the
 * worker's scratch and adding to the worker's stats. */
typedef void (*trace_tile_fn)(const render_job *job, tile_scratch *sc, int tile,
                              sdfc_stats *stats);

/* Indexed by a mask of SDFC_FX_SHADOWS | SDFC_FX_SPECULAR | SDFC_FX_REFLECT. The code
 * of an effect that is not in the mask is absent from that variant. */
extern const trace_tile_fn trace_tile_variants[8];

#endif
