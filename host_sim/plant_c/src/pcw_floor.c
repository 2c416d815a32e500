/*
 * pcw_floor.c - the floor under the wheels: per-wheel base mu, overridden by world patches.
 *
 * The one place that decides a wheel's friction coefficient, so a richer floor (a friction map
 * on a grid, wet/dry transitions) changes only this file.
 */
#include <math.h>
#include <string.h>

#include "pcw_plant_internal.h"

bool plant_floor_update(pcw_plant_t *p)
{
    bool changed = false;
    const double c = cos(p->th), s = sin(p->th);
    for (size_t i = 0; i < 4u; ++i) {
        double mu = p->mu_base[i];
        if (p->n_patches != 0u) {
            const double x = p->x + c * p->pwx[i] - s * p->pwy[i];
            const double y = p->y + s * p->pwx[i] + c * p->pwy[i];
            for (uint32_t k = 0; k < p->n_patches; ++k) {
                const pcw_plant_patch_t *q = &p->patch[k];
                if (x >= q->x0 && x < q->x1 && y >= q->y0 && y < q->y1) {
                    mu = q->mu;
                }
            }
        }
        if (mu != p->mu[i]) {
            p->mu[i] = mu;
            changed = true;
        }
    }
    return changed;
}

pcw_status_t pcw_plant_set_floor(pcw_plant_t *p, const pcw_plant_patch_t *patches, uint32_t n)
{
    if (p == NULL || n > PCW_PLANT_MAX_PATCHES || (n != 0u && patches == NULL)) {
        return PCW_ERR_ARG;
    }
    for (uint32_t k = 0; k < n; ++k) {
        const pcw_plant_patch_t *q = &patches[k];
        if (!isfinite(q->x0) || !isfinite(q->x1) || !isfinite(q->y0) || !isfinite(q->y1) ||
            !isfinite(q->mu)) {
            return PCW_ERR_NONFINITE;
        }
        if (!(q->x0 < q->x1) || !(q->y0 < q->y1) || q->mu < 0.0) {
            return PCW_ERR_RANGE;
        }
    }
    if (n != 0u) {
        memcpy(p->patch, patches, (size_t)n * sizeof patches[0]);
    }
    p->n_patches = n;
    (void)plant_floor_update(p);
    plant_ground_changed(p);
    return PCW_OK;
}
