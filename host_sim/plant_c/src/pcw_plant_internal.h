/*
 * pcw_plant_internal.h - what the plant's source files share (not part of the API).
 */
#ifndef PCW_PLANT_INTERNAL_H
#define PCW_PLANT_INTERNAL_H

#include "pcw_plant.h"

/* Set p->mu from the base mu and the floor patches at the current contact points; true if any
 * wheel's mu changed. */
bool plant_floor_update(pcw_plant_t *p);

/* The Coulomb magnitudes and the IRLS warm start after p->mu or p->q changed. */
void plant_ground_changed(pcw_plant_t *p);

#endif /* PCW_PLANT_INTERNAL_H */
