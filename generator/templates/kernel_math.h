/* Elementary functions of the generated kernels, four arguments per call.
 * The generator copies it into every generated folder, after its banner, from
 * generator/templates/kernel_math.h.
 *
 *   kernel_sin4(n, a, b, c, d, r):  r[i] = sin of the i-th of a, b, c, d
 *   kernel_cos4(n, a, b, c, d, r):  r[i] = cos of the i-th of a, b, c, d
 *   kernel_atan2_4(n, y0, y1, y2, y3, x0, x1, x2, x3, r):  r[i] = atan2(y_i, x_i)
 *
 * for i < n (1 <= n <= 4); the vector path writes all four entries of r, so r has four. A
 * kernel gathers its calls of each function that do not depend on one another and makes them
 * four at a time: the sines and cosines of the joint angles, the 19 atan2 of the inverse
 * kinematics (the unused arguments of a last call are zeros: sin, cos and atan2 of zeros are
 * finite). The arguments are passed in registers, so the vector of four is assembled there:
 * an array of arguments written value by value and read back as one vector would wait for
 * the store to reach the cache (a failed store-to-load forwarding) at every call.
 * Built with KERNEL_MATH_LIBMVEC defined (x86-64, glibc >= 2.35, linked with -lmvec) and run on
 * a CPU with AVX2, they take four values per call of glibc's vector functions (libmvec's
 * _ZGVdN4v_sin, _ZGVdN4v_cos, _ZGVdN4vv_atan2: within 4 ulp of the scalar functions);
 * otherwise they call the scalar functions of <math.h> value by value.
 *
 * The same build gives the batch kernels their vector path: the kernel_v4_* helpers below
 * evaluate a kernel's statements for four states at once, one state per lane, and the
 * kernel_v8_* helpers for eight, on a CPU with AVX-512 (see the generic names kernel_vec_*
 * and the kernels' _lanes4 and _lanes8 functions); and the single-state kernels an AVX2
 * compilation of their statements (the _one_avx2 functions), which rounds every operation as
 * the portable one. Two environment variables, read when the kernels are loaded, select
 * other paths: KERNEL_MATH_PORTABLE=1 the portable one (the scalar functions of <math.h>, the
 * portable compilation, batches one state at a time), as on a CPU without AVX2;
 * KERNEL_MATH_LANES=1 batches one state at a time with the vector functions above (the
 * single-state kernel in a loop), KERNEL_MATH_LANES=4 four states per vector on a CPU with
 * AVX-512 too. */
#ifndef KERNEL_MATH_H
#define KERNEL_MATH_H

/* Every path rounds each operation as written: no multiply and add fused into one (FMA),
 * whatever the dialect or the flags of the build. GNU C (GCC's default dialect) fuses them
 * where the target has FMA, as the AVX-512 functions below do, and clang does in any dialect;
 * a batch would then differ from the single-state calls in the last bits. So the kernels
 * that include this header are compiled with contraction off, as GCC compiles ISO C. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

#include <math.h>

/* One input value of a kernel, read once into a register of the kernel: every kernel reads
 * its inputs so (`const double q1 = kernel_read(q[0]);`). Knowing that an input array does
 * not change during the call, the compiler would otherwise reload a value it has no register
 * left for from the caller's array rather than keep it in the kernel's stack frame; those
 * loads, among the frame's own stores, are taken to depend on any store with the same low 12
 * address bits (a false dependence, "4K aliasing"), so the time of a call depended on where
 * the caller's arrays lay against the stack: the KR 16-2's general coriolis took 217 to 420 ns
 * over 64 stack depths, its inertia 93 to 171 ns, and 216 to 229 and 93 to 104 ns with its
 * inputs read so (gcc -O3, a C loop). The empty assembly statement claims to change the value
 * in its register, which ends what the compiler knows of where it came from; it emits no
 * instruction and leaves the value as it is. A plain read where GNU C's register constraints
 * for floating point are not known. */
#if defined(__GNUC__) && defined(__x86_64__)
#define KERNEL_MATH_FLOAT_REGISTER "+x"
#elif defined(__GNUC__) && defined(__aarch64__)
#define KERNEL_MATH_FLOAT_REGISTER "+w"
#endif
static inline double kernel_read(double x)
{
#ifdef KERNEL_MATH_FLOAT_REGISTER
    __asm__("" : KERNEL_MATH_FLOAT_REGISTER(x));
#endif
    return x;
}

/* The values per call of the helpers. */
#define KERNEL_MATH_LANES 4

#if defined(KERNEL_MATH_LIBMVEC) && defined(__x86_64__) && defined(__GNUC__)
#define KERNEL_MATH_AVX2 1

/* Four doubles in one AVX register (the layout of <immintrin.h>'s __m256d, without parsing
 * that header in every kernel); read from and written to double arrays, any alignment. */
typedef double kernel_math_v4 __attribute__((vector_size(32), aligned(8), may_alias));

/* AVX2 code whatever the flags of the build, run only where the CPU has AVX2; AVX-512 code
 * (the F and DQ subsets: 512-bit arithmetic, comparisons and conversions of 64-bit lanes) only
 * where it has AVX-512. Per width of the batch kernels' vector path, KERNEL_MATH_ABI_<width> for
 * inlined helpers and KERNEL_MATH_TARGET_<width> for the functions the batches call. */
#define KERNEL_MATH_AVX2_ABI __attribute__((target("avx2")))
#define KERNEL_MATH_TARGET __attribute__((target("avx2"), noinline))
#define KERNEL_MATH_ABI_4 KERNEL_MATH_AVX2_ABI
#define KERNEL_MATH_TARGET_4 KERNEL_MATH_TARGET
#define KERNEL_MATH_ABI_8 __attribute__((target("avx512f,avx512dq")))
#define KERNEL_MATH_TARGET_8 __attribute__((target("avx512f,avx512dq"), noinline))
/* A kernel's single-state statements, inlined both into its portable function and into its
 * AVX2 one (KERNEL_MATH_TARGET), which the exported function calls where the CPU has AVX2. */
#define KERNEL_MATH_INLINE __attribute__((always_inline))

/* libmvec's AVX2 variants, as the vector function ABI names them. */
KERNEL_MATH_AVX2_ABI kernel_math_v4 _ZGVdN4v_sin(kernel_math_v4 x);
KERNEL_MATH_AVX2_ABI kernel_math_v4 _ZGVdN4v_cos(kernel_math_v4 x);
KERNEL_MATH_AVX2_ABI kernel_math_v4 _ZGVdN4vv_atan2(kernel_math_v4 y, kernel_math_v4 x);

KERNEL_MATH_TARGET static void kernel_sin4_avx2(double a, double b, double c, double d,
                                                double *r)
{
    const kernel_math_v4 x = {a, b, c, d};
    *(kernel_math_v4 *)r = _ZGVdN4v_sin(x);
}

KERNEL_MATH_TARGET static void kernel_cos4_avx2(double a, double b, double c, double d,
                                                double *r)
{
    const kernel_math_v4 x = {a, b, c, d};
    *(kernel_math_v4 *)r = _ZGVdN4v_cos(x);
}

KERNEL_MATH_TARGET static void kernel_atan2_4_avx2(double y0, double y1, double y2, double y3,
                                                   double x0, double x1, double x2, double x3,
                                                   double *r)
{
    const kernel_math_v4 y = {y0, y1, y2, y3}, x = {x0, x1, x2, x3};
    *(kernel_math_v4 *)r = _ZGVdN4vv_atan2(y, x);
}

#include <stdint.h>
#include <stdlib.h>

/* 1 where the helpers above take libmvec's vector functions: the CPU has AVX2 and
 * KERNEL_MATH_PORTABLE does not ask for the portable path; kernel_math_width: the states per
 * vector of the batch kernels, 8 where besides the CPU has AVX-512 (F and DQ), 4 where it has
 * AVX2 only or KERNEL_MATH_LANES=4 asks for four, 1 (one state at a time) without the vector
 * functions or with KERNEL_MATH_LANES=1. Set once, when the kernels are loaded (before any
 * call), and only read afterwards; every source file that includes this header has its copy. */
static int kernel_math_avx2_enabled;
static int kernel_math_width;

/* Whether the environment variable `name` is set to `value`. */
static int kernel_math_environment_is(const char *name, const char *value)
{
    const char *set = getenv(name);
    int i;
    if (set == NULL)
        return 0;
    for (i = 0; set[i] == value[i]; ++i)
        if (set[i] == '\0')
            return 1;
    return 0;
}

__attribute__((constructor)) static void kernel_math_choose_path(void)
{
    __builtin_cpu_init();
    kernel_math_avx2_enabled = __builtin_cpu_supports("avx2")
        && !kernel_math_environment_is("KERNEL_MATH_PORTABLE", "1");
    kernel_math_width = !kernel_math_avx2_enabled ? 1
        : kernel_math_environment_is("KERNEL_MATH_LANES", "1") ? 1
        : kernel_math_environment_is("KERNEL_MATH_LANES", "4") ? 4
        : __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") ? 8
        : 4;
}

/* In each helper: the vector path where the build and the CPU allow it (which returns), else
 * nothing, and the scalar loop that follows runs. */
#define KERNEL_MATH_VECTOR(call)              \
    if (kernel_math_avx2_enabled) {           \
        call;                                 \
        return;                               \
    }

/* Four states per vector: the types and operations of the batch kernels' vector path.
 *
 * A kernel_v4 holds one intermediate of four states (lane i: state i); a kernel_m4 the
 * outcome of a comparison (all bits set where it holds). The arithmetic of the kernels is
 * written with the operators of GCC's vector extension, which round each lane as the scalar
 * operation rounds it (no contraction into fused multiply-adds: see the top of this file),
 * so each lane equals the scalar kernel on its state bit for bit. sqrt is correctly rounded
 * in both; sin, cos and atan2 are libmvec's, as in the helpers above; any other function of
 * <math.h> is called lane by lane. */
typedef double kernel_v4 __attribute__((vector_size(32)));
typedef long long kernel_m4 __attribute__((vector_size(32)));

/* The lanes of the batch kernels: 8 or 4 where the vector path runs, else 1. */
static inline int kernel_math_lanes(void)
{
    return kernel_math_width;
}

/* Entry `offset` of four consecutive states of `stride` values each, and back. */
KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_load(const double *p, size_t stride)
{
    const kernel_v4 v = {p[0], p[stride], p[2 * stride], p[3 * stride]};
    return v;
}

KERNEL_MATH_AVX2_ABI static inline void kernel_v4_store(double *p, size_t stride, kernel_v4 v)
{
    p[0] = v[0];
    p[stride] = v[1];
    p[2 * stride] = v[2];
    p[3 * stride] = v[3];
}

/* Entries offset .. offset + 3 (the vectors a, b, c, d) of four consecutive states, stored
 * state by state: a 4x4 transpose and four 256-bit stores instead of sixteen 64-bit ones. */
KERNEL_MATH_AVX2_ABI static inline void kernel_v4_store4(double *p, size_t stride, kernel_v4 a,
                                                         kernel_v4 b, kernel_v4 c, kernel_v4 d)
{
#if defined(__clang__)
    kernel_v4_store(p, stride, a);
    kernel_v4_store(p + 1, stride, b);
    kernel_v4_store(p + 2, stride, c);
    kernel_v4_store(p + 3, stride, d);
#else
    const kernel_m4 even = {0, 4, 2, 6}, odd = {1, 5, 3, 7}, low = {0, 1, 4, 5},
                    high = {2, 3, 6, 7};
    const kernel_v4 ab_even = __builtin_shuffle(a, b, even), ab_odd = __builtin_shuffle(a, b, odd);
    const kernel_v4 cd_even = __builtin_shuffle(c, d, even), cd_odd = __builtin_shuffle(c, d, odd);
    *(kernel_math_v4 *)p = __builtin_shuffle(ab_even, cd_even, low);
    *(kernel_math_v4 *)(p + stride) = __builtin_shuffle(ab_odd, cd_odd, low);
    *(kernel_math_v4 *)(p + 2 * stride) = __builtin_shuffle(ab_even, cd_even, high);
    *(kernel_math_v4 *)(p + 3 * stride) = __builtin_shuffle(ab_odd, cd_odd, high);
#endif
}

#if !defined(__clang__)
/* The four doubles of `v` at p .. p + 3 (16-byte aligned) by two non-temporal 16-byte stores:
 * a large result from numpy's allocator is 16-byte aligned, not always 32. */
typedef double kernel_math_v2 __attribute__((vector_size(16)));

KERNEL_MATH_AVX2_ABI static inline void kernel_stream2(double *p, kernel_v4 v)
{
    const kernel_math_v2 low = {v[0], v[1]}, high = {v[2], v[3]};
    __builtin_ia32_movntpd(p, low);
    __builtin_ia32_movntpd(p + 2, high);
}
#endif

/* kernel_v4_store4 with non-temporal stores, which write the lines around the caches instead
 * of reading each into them first: for a batch whose result outgrows the caches (a regressor
 * of 10^4 states is 40 MB), that read is half the memory traffic. `p` and `stride` must keep
 * every store 16-byte aligned; the batch calls it only then (see kernel_math_streams), and
 * ends with kernel_math_stream_fence. The values stored are those of kernel_v4_store4. */
KERNEL_MATH_AVX2_ABI static inline void kernel_v4_stream4(double *p, size_t stride, kernel_v4 a,
                                                          kernel_v4 b, kernel_v4 c, kernel_v4 d)
{
#if defined(__clang__)
    kernel_v4_store4(p, stride, a, b, c, d);
#else
    const kernel_m4 even = {0, 4, 2, 6}, odd = {1, 5, 3, 7}, low = {0, 1, 4, 5},
                    high = {2, 3, 6, 7};
    const kernel_v4 ab_even = __builtin_shuffle(a, b, even), ab_odd = __builtin_shuffle(a, b, odd);
    const kernel_v4 cd_even = __builtin_shuffle(c, d, even), cd_odd = __builtin_shuffle(c, d, odd);
    kernel_stream2(p, __builtin_shuffle(ab_even, cd_even, low));
    kernel_stream2(p + stride, __builtin_shuffle(ab_odd, cd_odd, low));
    kernel_stream2(p + 2 * stride, __builtin_shuffle(ab_even, cd_even, high));
    kernel_stream2(p + 3 * stride, __builtin_shuffle(ab_odd, cd_odd, high));
#endif
}

/* kernel_v4_stream4 where `stream` is set, else kernel_v4_store4. */
KERNEL_MATH_AVX2_ABI static inline void kernel_v4_put4(int stream, double *p, size_t stride,
                                                       kernel_v4 a, kernel_v4 b, kernel_v4 c,
                                                       kernel_v4 d)
{
    if (stream)
        kernel_v4_stream4(p, stride, a, b, c, d);
    else
        kernel_v4_store4(p, stride, a, b, c, d);
}

/* Results of at least this many bytes per batch are streamed where they can be: about the
 * size of the last-level cache of one core's share, above which the result would not stay in
 * the caches for its reader anyway. */
#define KERNEL_MATH_STREAM_BYTES ((size_t)8 << 20)

/* Whether a batch's result of `values` doubles outgrows the caches
 * (KERNEL_MATH_STREAM_BYTES): it streams where it can (kernel_math_streams), and is asked for
 * ahead of its stores where it goes through the caches (kernel_prefetch_ahead). */
static inline int kernel_math_outgrows_caches(size_t values)
{
    return values * sizeof(double) >= KERNEL_MATH_STREAM_BYTES;
}

/* Whether a batch writes an output of `values` doubles (a multiple of 4 per state) at `p`
 * with streaming stores: large enough, and 16-byte aligned. */
static inline int kernel_math_streams(const double *p, size_t values)
{
    return kernel_math_outgrows_caches(values) && ((size_t)p & 15) == 0;
}

/* How far ahead (bytes) of its stores a batch asks for the lines of a large result that it
 * writes through the caches (kernel_prefetch_ahead). */
#define KERNEL_MATH_WRITE_AHEAD 4096

/* Asks the caches, for writing, for the lines of the `values` doubles from `p` moved
 * KERNEL_MATH_WRITE_AHEAD bytes on, those that lie before `end` (one past the result's last
 * double). A request is a hint: it changes no value, and the addresses are computed as
 * integers, so none points past `end`. A batch whose result goes through the caches and
 * outgrows them (kernel_math_outgrows_caches) asks so before each vector of states: each
 * vector stores into rows of several states at once (kernel_v4_store4), and where those lines
 * are not in the caches the stores wait for them. The KR 16-2's specialised kernels, ns per
 * state at 10^4 / 2 x 10^5 states without the requests, then with them (C loop, 8 lanes, the
 * two timed in turn, two runs): jacob0 14-16 / 42-43, then 14-16 / 20; M 21-24 / 43-49, then
 * 21-24 / 26-27; C 27-37 / 54-77, then 27-37 / 32-55. Below the threshold the requests would
 * cost about 3% for nothing (M at 10^4). */
static inline void kernel_prefetch_ahead(const double *p, size_t values, const double *end)
{
    const uintptr_t last = (uintptr_t)(p + values) + KERNEL_MATH_WRITE_AHEAD;
    const uintptr_t stop = last < (uintptr_t)end ? last : (uintptr_t)end;
    uintptr_t line = ((uintptr_t)p + KERNEL_MATH_WRITE_AHEAD) & ~(uintptr_t)63;
    for (; line < stop; line += 64)
        __builtin_prefetch((const void *)line, 1, 3);
}

/* Orders the streaming stores of a batch before whatever the caller does next (another thread
 * reading the result). */
KERNEL_MATH_AVX2_ABI static inline void kernel_math_stream_fence(void)
{
    __builtin_ia32_sfence();
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_set1(double x)
{
    const kernel_v4 v = {x, x, x, x};
    return v;
}

KERNEL_MATH_AVX2_ABI static inline kernel_m4 kernel_m4_set1(int condition)
{
    const long long bits = condition ? -1 : 0;
    const kernel_m4 m = {bits, bits, bits, bits};
    return m;
}

/* Lane by lane: mask ? a : b. */
KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_select(kernel_m4 mask, kernel_v4 a,
                                                              kernel_v4 b)
{
    return (kernel_v4)((mask & (kernel_m4)a) | (~mask & (kernel_m4)b));
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_sin(kernel_v4 x)
{
    return _ZGVdN4v_sin(x);
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_cos(kernel_v4 x)
{
    return _ZGVdN4v_cos(x);
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_atan2(kernel_v4 y, kernel_v4 x)
{
    return _ZGVdN4vv_atan2(y, x);
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_sqrt(kernel_v4 x)
{
#if defined(__clang__)
    const kernel_v4 r = {__builtin_sqrt(x[0]), __builtin_sqrt(x[1]), __builtin_sqrt(x[2]),
                         __builtin_sqrt(x[3])};
    return r;
#else
    return __builtin_ia32_sqrtpd256(x);
#endif
}

/* sign(x) as the scalar kernels compute it, ((x) > 0) - ((x) < 0): 1, -1, or 0 (also for
 * NaN). A true comparison is -1 in a kernel_m4, hence the order. */
KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_sign(kernel_v4 x)
{
    return __builtin_convertvector((x < 0.0) - (x > 0.0), kernel_v4);
}

/* The switch of Coulomb friction H(x) as the scalar kernels compute it, ((x) > 0 ? 1.0 : 0.0)
 * (also 0.0 for NaN); and ((x) < 0 ? 1.0 : 0.0), their H(-x). A true comparison is -1. */
KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_positive(kernel_v4 x)
{
    return __builtin_convertvector(-(x > 0.0), kernel_v4);
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_negative(kernel_v4 x)
{
    return __builtin_convertvector(-(x < 0.0), kernel_v4);
}

/* Whether any lane of `mask` is set (one vptest). */
KERNEL_MATH_AVX2_ABI static inline int kernel_m4_any(kernel_m4 mask)
{
    return !__builtin_ia32_ptestz256(mask, mask);
}

/* A function of <math.h> lane by lane, on the lanes of `mask` (the others are 0): the value
 * of a branch is computed only for the states that take it, as the scalar kernel does. Such a
 * branch is the rare one (a singular pose), so no lane taking it costs one test, and the
 * calls stay off the path the four states usually take. */
KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_lanewise1(double (*function)(double),
                                                                 kernel_m4 mask, kernel_v4 x)
{
    kernel_v4 r = {0.0, 0.0, 0.0, 0.0};
    int i;
    if (__builtin_expect(!kernel_m4_any(mask), 1))
        return r;
    for (i = 0; i < 4; ++i)
        if (mask[i])
            r[i] = function(x[i]);
    return r;
}

KERNEL_MATH_AVX2_ABI static inline kernel_v4 kernel_v4_lanewise2(
    double (*function)(double, double), kernel_m4 mask, kernel_v4 x, kernel_v4 y)
{
    kernel_v4 r = {0.0, 0.0, 0.0, 0.0};
    int i;
    if (__builtin_expect(!kernel_m4_any(mask), 1))
        return r;
    for (i = 0; i < 4; ++i)
        if (mask[i])
            r[i] = function(x[i], y[i]);
    return r;
}

/* Eight states per vector: the operations of kernel_v4 on 512-bit vectors, for a CPU with
 * AVX-512, with the same rounding (each lane as the scalar operation; libmvec's _ZGVeN8v_sin,
 * _ZGVeN8v_cos and _ZGVeN8vv_atan2, whose values are those of its four-lane functions on the
 * CPUs measured: the tests compare a batch with the single-state calls bit for bit). The
 * stores go through the four-state ones, on each half. */
typedef double kernel_v8 __attribute__((vector_size(64)));
typedef long long kernel_m8 __attribute__((vector_size(64)));

KERNEL_MATH_ABI_8 kernel_v8 _ZGVeN8v_sin(kernel_v8 x);
KERNEL_MATH_ABI_8 kernel_v8 _ZGVeN8v_cos(kernel_v8 x);
KERNEL_MATH_ABI_8 kernel_v8 _ZGVeN8vv_atan2(kernel_v8 y, kernel_v8 x);

/* The states 0-3 (low) and 4-7 (high) of an eight-state vector, and the vector of two halves. */
KERNEL_MATH_ABI_8 static inline kernel_v4 kernel_v8_low(kernel_v8 v)
{
    const kernel_v4 r = {v[0], v[1], v[2], v[3]};
    return r;
}

KERNEL_MATH_ABI_8 static inline kernel_v4 kernel_v8_high(kernel_v8 v)
{
    const kernel_v4 r = {v[4], v[5], v[6], v[7]};
    return r;
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_join(kernel_v4 low, kernel_v4 high)
{
    const kernel_v8 r = {low[0], low[1], low[2], low[3], high[0], high[1], high[2], high[3]};
    return r;
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_load(const double *p, size_t stride)
{
    const kernel_v8 v = {p[0], p[stride], p[2 * stride], p[3 * stride],
                         p[4 * stride], p[5 * stride], p[6 * stride], p[7 * stride]};
    return v;
}

KERNEL_MATH_ABI_8 static inline void kernel_v8_store(double *p, size_t stride, kernel_v8 v)
{
    kernel_v4_store(p, stride, kernel_v8_low(v));
    kernel_v4_store(p + 4 * stride, stride, kernel_v8_high(v));
}

KERNEL_MATH_ABI_8 static inline void kernel_v8_store4(double *p, size_t stride, kernel_v8 a,
                                                     kernel_v8 b, kernel_v8 c, kernel_v8 d)
{
    kernel_v4_store4(p, stride, kernel_v8_low(a), kernel_v8_low(b), kernel_v8_low(c),
                     kernel_v8_low(d));
    kernel_v4_store4(p + 4 * stride, stride, kernel_v8_high(a), kernel_v8_high(b),
                     kernel_v8_high(c), kernel_v8_high(d));
}

KERNEL_MATH_ABI_8 static inline void kernel_v8_put4(int stream, double *p, size_t stride,
                                                   kernel_v8 a, kernel_v8 b, kernel_v8 c,
                                                   kernel_v8 d)
{
    kernel_v4_put4(stream, p, stride, kernel_v8_low(a), kernel_v8_low(b), kernel_v8_low(c),
                   kernel_v8_low(d));
    kernel_v4_put4(stream, p + 4 * stride, stride, kernel_v8_high(a), kernel_v8_high(b),
                   kernel_v8_high(c), kernel_v8_high(d));
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_set1(double x)
{
    const kernel_v8 v = {x, x, x, x, x, x, x, x};
    return v;
}

KERNEL_MATH_ABI_8 static inline kernel_m8 kernel_m8_set1(int condition)
{
    const long long bits = condition ? -1 : 0;
    const kernel_m8 m = {bits, bits, bits, bits, bits, bits, bits, bits};
    return m;
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_select(kernel_m8 mask, kernel_v8 a,
                                                          kernel_v8 b)
{
    return (kernel_v8)((mask & (kernel_m8)a) | (~mask & (kernel_m8)b));
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_sin(kernel_v8 x)
{
    return _ZGVeN8v_sin(x);
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_cos(kernel_v8 x)
{
    return _ZGVeN8v_cos(x);
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_atan2(kernel_v8 y, kernel_v8 x)
{
    return _ZGVeN8vv_atan2(y, x);
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_sqrt(kernel_v8 x)
{
    return kernel_v8_join(kernel_v4_sqrt(kernel_v8_low(x)), kernel_v4_sqrt(kernel_v8_high(x)));
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_sign(kernel_v8 x)
{
    return __builtin_convertvector((x < 0.0) - (x > 0.0), kernel_v8);
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_positive(kernel_v8 x)
{
    return __builtin_convertvector(-(x > 0.0), kernel_v8);
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_negative(kernel_v8 x)
{
    return __builtin_convertvector(-(x < 0.0), kernel_v8);
}

KERNEL_MATH_ABI_8 static inline int kernel_m8_any(kernel_m8 mask)
{
    const kernel_m4 low = {mask[0], mask[1], mask[2], mask[3]},
                    high = {mask[4], mask[5], mask[6], mask[7]};
    return kernel_m4_any(low | high);
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_lanewise1(double (*function)(double),
                                                             kernel_m8 mask, kernel_v8 x)
{
    kernel_v8 r = kernel_v8_set1(0.0);
    int i;
    if (__builtin_expect(!kernel_m8_any(mask), 1))
        return r;
    for (i = 0; i < 8; ++i)
        if (mask[i])
            r[i] = function(x[i]);
    return r;
}

KERNEL_MATH_ABI_8 static inline kernel_v8 kernel_v8_lanewise2(
    double (*function)(double, double), kernel_m8 mask, kernel_v8 x, kernel_v8 y)
{
    kernel_v8 r = kernel_v8_set1(0.0);
    int i;
    if (__builtin_expect(!kernel_m8_any(mask), 1))
        return r;
    for (i = 0; i < 8; ++i)
        if (mask[i])
            r[i] = function(x[i], y[i]);
    return r;
}

/* The generic names of a kernel's vector path, written once in its source and compiled once
 * per width: with KERNEL_VEC_WIDTH defined as 4 or 8 where they are used, kernel_vec is
 * kernel_v4 or kernel_v8, kernel_vec_load kernel_v4_load or kernel_v8_load, and so on;
 * KERNEL_VEC_NAME(f) is f_lanes4 or f_lanes8. */
#define KERNEL_VEC_PASTE_(prefix, width, suffix) prefix##width##suffix
#define KERNEL_VEC_PASTE(prefix, width, suffix) KERNEL_VEC_PASTE_(prefix, width, suffix)
#define KERNEL_VEC_NAME(name) KERNEL_VEC_PASTE(name, _lanes, KERNEL_VEC_WIDTH)
#define KERNEL_VEC_ABI KERNEL_VEC_PASTE(KERNEL_MATH_ABI_, KERNEL_VEC_WIDTH, )
#define KERNEL_VEC_TARGET KERNEL_VEC_PASTE(KERNEL_MATH_TARGET_, KERNEL_VEC_WIDTH, )
#define kernel_vec KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, )
#define kernel_mask KERNEL_VEC_PASTE(kernel_m, KERNEL_VEC_WIDTH, )
#define kernel_vec_load KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _load)
#define kernel_vec_store KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _store)
#define kernel_vec_store4 KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _store4)
#define kernel_vec_put4 KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _put4)
#define kernel_vec_set1 KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _set1)
#define kernel_vec_select KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _select)
#define kernel_vec_sin KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _sin)
#define kernel_vec_cos KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _cos)
#define kernel_vec_atan2 KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _atan2)
#define kernel_vec_sqrt KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _sqrt)
#define kernel_vec_sign KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _sign)
#define kernel_vec_positive KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _positive)
#define kernel_vec_negative KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _negative)
#define kernel_vec_lanewise1 KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _lanewise1)
#define kernel_vec_lanewise2 KERNEL_VEC_PASTE(kernel_v, KERNEL_VEC_WIDTH, _lanewise2)
#define kernel_mask_set1 KERNEL_VEC_PASTE(kernel_m, KERNEL_VEC_WIDTH, _set1)

/* The last `count` (< lanes) states of a batch, `stride` values each, padded to `lanes`
 * states with copies of the last one: the vector path computes a tail as it computes any
 * states, so a state's result does not depend on its place in the batch. */
static inline void kernel_pad_tail(size_t lanes, size_t count, size_t stride,
                                   const double *from, double *to)
{
    size_t i;
    for (i = 0; i < lanes * stride; ++i)
        to[i] = from[i < count * stride ? i : (count - 1) * stride + i % stride];
}

static inline void kernel_copy(size_t values, const double *from, double *to)
{
    size_t i;
    for (i = 0; i < values; ++i)
        to[i] = from[i];
}
#else
#define KERNEL_MATH_VECTOR(call)
#define KERNEL_MATH_INLINE

/* The lanes of the batch kernels: one state at a time in this build. */
static inline int kernel_math_lanes(void)
{
    return 1;
}
#endif

static inline void kernel_sin4(int n, double a, double b, double c, double d,
                               double *restrict r)
{
    KERNEL_MATH_VECTOR(kernel_sin4_avx2(a, b, c, d, r))
    const double x[4] = {a, b, c, d};
    for (int i = 0; i < n; ++i)
        r[i] = sin(x[i]);
}

static inline void kernel_cos4(int n, double a, double b, double c, double d,
                               double *restrict r)
{
    KERNEL_MATH_VECTOR(kernel_cos4_avx2(a, b, c, d, r))
    const double x[4] = {a, b, c, d};
    for (int i = 0; i < n; ++i)
        r[i] = cos(x[i]);
}

static inline void kernel_atan2_4(int n, double y0, double y1, double y2, double y3, double x0,
                                  double x1, double x2, double x3, double *restrict r)
{
    KERNEL_MATH_VECTOR(kernel_atan2_4_avx2(y0, y1, y2, y3, x0, x1, x2, x3, r))
    const double y[4] = {y0, y1, y2, y3}, x[4] = {x0, x1, x2, x3};
    for (int i = 0; i < n; ++i)
        r[i] = atan2(y[i], x[i]);
}

#endif /* KERNEL_MATH_H */
