/* tgt_check.h - minimal checks for the semihosted target tests (no stdio, no heap). */
#ifndef TGT_CHECK_H
#define TGT_CHECK_H

#include <stdbool.h>

#include "pcw/pcw_params.h"
#include "pcw/pcw_types.h"

void tgt_check_near(const char *what, float got, float want, float tol);
void tgt_check_true(const char *what, bool ok);
void tgt_check_status(const char *what, pcw_status_t rc);
/* Prints "<name>: N checks, M failed" and returns the exit code (failures, capped at 99). */
int tgt_check_summary(const char *name);
/* The reference's shared golden vectors, pcw_vectors.h (test_ref_vectors_m4.c). */
void tgt_run_ref_vectors(const pcw_params_t *p);

#endif /* TGT_CHECK_H */
