/* libmvec's four-lane atan2 (_ZGVdN4vv_atan2, the function the kernels call through
 * kernel_math.h), timed alone: the part of the inverse kinematics that a vector lane cannot
 * speed up, since the one-state kernel calls it on four values at a time too.
 *
 * Usage: atan2_calls CALLS REPEATS. Prints the best seconds per call over REPEATS passes of
 * CALLS independent calls (arguments in [-1, 1], as the kernel's sines and cosines are).
 * Built by benchmarks/libmvec_floor.py, run by benchmarks/bench.py. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef double v4 __attribute__((vector_size(32)));
__attribute__((target("avx2"))) v4 _ZGVdN4vv_atan2(v4 y, v4 x);

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

__attribute__((target("avx2"))) static double pass(long calls, const v4 *y, const v4 *x, v4 *r)
{
    double start = now();
    for (long i = 0; i < calls; ++i)
        r[i] = _ZGVdN4vv_atan2(y[i], x[i]);
    return now() - start;
}

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: %s CALLS REPEATS\n", argv[0]);
        return 2;
    }
    long calls = atol(argv[1]), repeats = atol(argv[2]);
    if (calls <= 0 || repeats <= 0) {
        fprintf(stderr, "CALLS and REPEATS must be positive\n");
        return 2;
    }
    v4 *y = aligned_alloc(32, (size_t)calls * sizeof(v4));
    v4 *x = aligned_alloc(32, (size_t)calls * sizeof(v4));
    v4 *r = aligned_alloc(32, (size_t)calls * sizeof(v4));
    if (!y || !x || !r) {
        fprintf(stderr, "out of memory\n");
        return 1;
    }
    srand(7);
    for (long i = 0; i < calls; ++i)
        for (int k = 0; k < 4; ++k) {
            y[i][k] = 2.0 * rand() / RAND_MAX - 1.0;
            x[i][k] = 2.0 * rand() / RAND_MAX - 1.0;
        }
    double best = pass(calls, y, x, r);  /* also the warm-up */
    for (long k = 1; k < repeats; ++k) {
        double t = pass(calls, y, x, r);
        if (t < best)
            best = t;
    }
    double sum = 0.0;  /* the results used, so that no call is left out */
    for (long i = 0; i < calls; ++i)
        sum += r[i][0] + r[i][1] + r[i][2] + r[i][3];
    printf("%.6e %.17g\n", best / (double)calls, sum);
    free(y);
    free(x);
    free(r);
    return 0;
}
