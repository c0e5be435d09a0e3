/* The generated KR 16-2 kernels called from C, without Python: forward kinematics of the axis
 * values given on the command line, optionally moved by a displacement of the tool, then every
 * inverse kinematics solution of that pose.
 *
 * Build from the repository root (C99 and the C library's libm only):
 *
 *     cc -std=c99 -O2 -Igenerated/kr16 examples/c/kr16_ikine.c \
 *        generated/kr16/fkine_nominal.c generated/kr16/ikine_nominal.c -lm -o kr16_ikine
 *
 * On x86-64 Linux with glibc >= 2.35, add -DKERNEL_MATH_LIBMVEC and -lmvec (before -lm) for
 * the vectorised sin, cos and atan2 of kernel_math.h.
 *
 *     ./kr16_ikine 0.1 -1.2 1.4 0.3 0.9 -0.5            the pose of these axis values
 *     ./kr16_ikine 0.1 -1.2 1.4 0.3 0.9 -0.5 0.6 0 0    the same pose moved 0.6 m along x
 *
 * prints the pose T (4 rows) and one line per branch: its index, valid (1 or 0), the KUKA
 * Status bits and the six axis values (rad), in the order of the kernel's outputs. A branch
 * without a solution (the pose beyond its reach) has valid 0, Status -1 and NaN axis values:
 * a caller that forgets to look at valid gets NaN, never a plausible configuration. The
 * kernel does not apply the joint limits (the Python API does). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "kr16.h"

/* Parse argv[index] as a number into *value; 0 on success, else a message and 2. */
static int parse(char **argv, int index, const char *name, double *value)
{
    char *end;
    *value = strtod(argv[index], &end);
    if (end == argv[index] || *end != '\0') {
        fprintf(stderr, "%s: not a number: %s\n", name, argv[index]);
        return 2;
    }
    return 0;
}

int main(int argc, char **argv)
{
    static const char *names[9] = {"A1", "A2", "A3", "A4", "A5", "A6", "dx", "dy", "dz"};
    double q[6], displacement[3] = {0.0, 0.0, 0.0}, T[16], solutions[48], valid[8], status[8];
    if (argc != 7 && argc != 10) {
        fprintf(stderr, "usage: %s A1 A2 A3 A4 A5 A6 [dx dy dz] (axis values, rad; "
                "displacement of the tool, m)\n", argv[0]);
        return 2;
    }
    for (int i = 0; i < argc - 1; ++i)
        if (parse(argv, i + 1, names[i], i < 6 ? &q[i] : &displacement[i - 6]))
            return 2;
    kr16_fkine_nominal(q, T);
    for (int i = 0; i < 3; ++i)
        T[4 * i + 3] += displacement[i];   /* row-major: the translation is column 4 */
    /* q itself is the reference of the singular branches (shoulder, wrist). */
    kr16_ikine_nominal(T, q, solutions, valid, status);
    for (int row = 0; row < 4; ++row)
        printf("%.17g %.17g %.17g %.17g\n", T[4 * row], T[4 * row + 1], T[4 * row + 2],
               T[4 * row + 3]);
    for (int b = 0; b < 8; ++b) {
        printf("%d %d %d", b, (int)valid[b], (int)status[b]);
        for (int j = 0; j < 6; ++j) {
            /* printf's spelling of NaN varies ("nan", "-nan"): print one. */
            if (isnan(solutions[6 * b + j]))
                printf(" nan");
            else
                printf(" %.17g", solutions[6 * b + j]);
        }
        printf("\n");
    }
    return 0;
}
