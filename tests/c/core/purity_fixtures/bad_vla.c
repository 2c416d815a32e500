/* Guardrail fixture: test-core-purity must reject this (a VLA). */
float bad_vla(int n)
{
    float a[n];
    for (int i = 0; i < n; i++) {
        a[i] = (float)i;
    }
    return a[n - 1];
}
