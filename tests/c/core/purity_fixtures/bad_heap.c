/* Guardrail fixture: test-core-purity must reject this (heap and stdio references). */
#include <stdio.h>
#include <stdlib.h>

float *bad_heap(int n)
{
    float *p = malloc(sizeof(float) * (size_t)n);
    printf("%p\n", (void *)p);
    return p;
}
