/* shade.h - one tile traced and shaded, in one variant per combination of effects.
 *
 * The variants of each real type are trace_tile_variants (f32 frames) and
 * trace_tile_variants_f64 (f64 frames), declared with the scratch they use in
 * render_real.h.
 */
#ifndef SDFC_SHADE_H
#define SDFC_SHADE_H

#include "render.h"

static inline int fx_consistent(int fx) {
    return !((fx & SDFC_FX_SOFT) && !(fx & SDFC_FX_SHADOWS)) && !((fx & SDFC_FX_AO) && !(fx & SDFC_FX_AMBIENT));
}

#endif
