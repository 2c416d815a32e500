/*
 * pcw_types.h - fixed-size vector/matrix types of the control core (and pcw_status.h).
 *
 * All matrices are row-major C arrays inside structs so they can be copied by assignment and
 * passed by pointer without decay surprises. Dimensions are in the type name:
 * pcw_mat8x3_t is 8 rows by 3 columns. The 8-dimension is always the actuated joint vector in
 * MATH.md order qa = [rho_1, phi_1, rho_2, phi_2, rho_3, phi_3, rho_4, phi_4].
 */
#ifndef PCW_TYPES_H
#define PCW_TYPES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "pcw/pcw_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* pcw_status_t and PCW_STATUS_COUNT: firmware/base (shared with the protocol layer). */

/* Short constant name of a status ("PCW_OK", "PCW_ERR_RANGE", ...); "PCW_ERR_?" if unknown. */
const char *pcw_status_str(pcw_status_t status);

#define PCW_NUM_WHEELS 4
#define PCW_NUM_JOINTS 8

typedef struct {
    float v[3];
} pcw_vec3_t;

typedef struct {
    float v[8];
} pcw_vec8_t;

typedef struct {
    float m[3][3];
} pcw_mat3_t;

typedef struct {
    float m[8][3];
} pcw_mat8x3_t;

typedef struct {
    float m[3][8];
} pcw_mat3x8_t;

typedef struct {
    float m[8][8];
} pcw_mat8_t;

/* Block-diagonal 8x8 made of four 2x2 blocks, block i acting on joints (2i, 2i+1) = (rho_i, phi_i). */
typedef struct {
    float b[4][2][2];
} pcw_blk8_t;

#ifdef __cplusplus
}
#endif

#endif /* PCW_TYPES_H */
