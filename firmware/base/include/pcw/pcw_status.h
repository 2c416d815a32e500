/*
 * pcw_status.h - the status every fallible function of the firmware returns.
 *
 * The base of every layer: the control core (firmware/core), the protocol code (protocol/c), the
 * application (firmware/app) and the ports all include this header, so the protocol layer does
 * not need the core's headers. Values are stable (they go into CAN fault codes and logs: append,
 * never renumber).
 */
#ifndef PCW_STATUS_H
#define PCW_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

/* Result of every fallible function. PCW_OK is 0; every error is distinct and stable. */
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

#ifdef __cplusplus
}
#endif

#endif /* PCW_STATUS_H */
