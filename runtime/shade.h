/* shade.h - one tile traced and shaded, in one variant per combination of effects. */
#ifndef SDFC_SHADE_H
#define SDFC_SHADE_H

#include "render.h"

/* Renders tile `tile` of job into job->rgb_out (and the collect outputs), using the
 * worker's scratch and adding to the worker's stats. */
typedef void (*trace_tile_fn)(const render_job *job, tile_scratch *sc, int tile,
                              sdfc_stats *stats);

/* Indexed by a mask of SDFC_FX_*. The code of an effect that is not in the mask is
 * absent from that variant. Only consistent masks have a variant (FX_SOFT with
 * FX_SHADOWS, FX_AO with FX_AMBIENT); the others are NULL (fx_consistent says which). */
extern const trace_tile_fn trace_tile_variants[SDFC_FX_ALL + 1];

static inline int fx_consistent(int fx) {
    return !((fx & SDFC_FX_SOFT) && !(fx & SDFC_FX_SHADOWS)) && !((fx & SDFC_FX_AO) && !(fx & SDFC_FX_AMBIENT));
}

#endif
