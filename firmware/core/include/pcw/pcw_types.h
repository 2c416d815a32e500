/*
 * pcw_types.h - status codes and fixed-size vector/matrix types of the control core.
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

#ifdef __cplusplus
extern "C" {
#endif

/* Result of every fallible core function. PCW_OK is 0; every error is distinct and stable
 * (the values go into CAN fault codes and logs: append, never renumber). */
typedef enum {
    PCW_OK = 0,
    PCW_ERR_ARG = 1,        /* NULL pointer, unknown enum value, bad index */
    PCW_ERR_NONFINITE = 2,  /* NaN or infinity in an input */
    PCW_ERR_RANGE = 3,      /* a finite value outside its documented range */
    PCW_ERR_SINGULAR = 4,   /* a matrix is singular to the documented tolerance */
    PCW_ERR_INFEASIBLE = 5, /* no solution meets the constraints (e.g. planner limits) */
    PCW_ERR_BUSY = 6,       /* an iterative job is running; finish or abort it first */
    PCW_ERR_NOT_READY = 7,  /* a result was asked for before it exists */
    PCW_ERR_INVALID_PARAMS = 8 /* the parameter set fails pcw_params_validate() */
} pcw_status_t;

#define PCW_STATUS_COUNT 9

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
