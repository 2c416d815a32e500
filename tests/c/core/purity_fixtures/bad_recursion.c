/* Guardrail fixture: test-core-purity must reject this (mutual recursion). */
int bad_odd(int n);
int bad_even(int n) { return n == 0 ? 1 : bad_odd(n - 1); }
int bad_odd(int n) { return n == 0 ? 0 : bad_even(n - 1); }
