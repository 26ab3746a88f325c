/* The DDPG update of agents/ddpg.py's `learn`, for M members, in one call (C, no Python API;
 * loaded with ctypes by agents/native.py). The same arithmetic as `learn` in float32, member
 * by member, so that one member's activations (B x width) stay in the core's caches.
 *
 * Layout (as the torch tensors of agents/networks.py, all C-contiguous):
 *   W_l (M, in_l, out_l), b_l (M, 1, out_l); Adam moments the same; steps (M, 2L).
 * `p` holds 16 L pointers: for each of actor, critic, actor target, critic target, then the
 * actor's exp_avg, exp_avg_sq, the critic's exp_avg, exp_avg_sq: W_0..W_{L-1}, b_0..b_{L-1}.
 * The actor's sizes are asz[0..L] (obs .. action), the critic's csz[0..L] (obs + action .. 1).
 * A member whose mask is 0 is left exactly as it was; its losses are reported as 0.
 *
 * Every product is one of two register-blocked kernels: `rows` (N output rows at once, each
 * accumulated in registers over the reduction, a row of the right operand read once for the
 * N) and `dots4` (four dot products sharing one operand), written with GCC/Clang vector
 * extensions so that -march=native picks the SIMD width (docs/PERFORMANCE.md).
 *
 * The update runs with subnormal floats flushed to zero (and read as zero), the caller's mode
 * restored on return. Adam's moments of units whose gradient is zero decay through the
 * subnormal range, and every vector operation that meets one takes a microcode assist: a third
 * of the update's time on the full protocol's trained members. What the flush changes is
 * moments below 1.2e-38, which move no weight (docs/PERFORMANCE.md, session 6).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#define MAXL 8
#define SMALL 8 /* a layer with fewer outputs than this works on W transposed */

typedef struct {
    float *W[MAXL], *b[MAXL];
} Net;

/* VL: floats in a vector register, 16 with AVX-512 and 8 otherwise. GCC lowers a vector
 * wider than the machine's into slow code: 16-float vectors made the update about 6 times
 * slower on AVX2 (docs/PERFORMANCE.md, session 18). Every kernel's lanes are independent
 * output elements, except the dot products', which keep 16 partial sums whatever VL and add
 * them in one order (`hsum`); and a product's columns left over after the vectors are summed
 * with MADD, fused as the vectors' lanes are where the machine fuses (native.py has GCC fuse
 * every a += b * c), so that VL changes no bit of the result. */
#if defined(ARM_REACH_VL) /* set by a test, to compare the two */
#define VL ARM_REACH_VL
#elif defined(__AVX512F__)
#define VL 16
#else
#define VL 8
#endif
#if VL != 8 && VL != 16
#error "VL must be 8 or 16"
#endif
#if defined(__FMA__) || defined(__aarch64__)
#define MADD(a, b, c) fmaf(a, b, c)
#else /* no fused multiply-add: the vectors' lanes round the product, and so does this */
#define MADD(a, b, c) ((c) + (a) * (b))
#endif
#define DL 16        /* the partial sums of a dot product */
#define NV (DL / VL) /* vectors that hold them */
typedef float vf __attribute__((vector_size(VL * sizeof(float))));
typedef float vfu __attribute__((vector_size(VL * sizeof(float)), aligned(4)));
typedef int vi __attribute__((vector_size(VL * sizeof(int))));
typedef float v8 __attribute__((vector_size(8 * sizeof(float))));
typedef float v4 __attribute__((vector_size(4 * sizeof(float))));

static inline vf vload(const float *p) { return *(const vfu *)p; }
static inline void vstore(float *p, vf v) { *(vfu *)p = v; }

/* the sum of 16 partial sums (lanes 0-7 of v0 then 8-15, or v0 then v1), in log depth: halves,
 * then quarters, then (0 + 2) + (1 + 3); by value and by shuffles, since taking a vector's
 * address would keep every accumulator that reaches here in memory */
static inline float hsum(vf v0, vf v1) {
#if VL == 16
    (void)v1;
    v8 a = __builtin_shufflevector(v0, v0, 0, 1, 2, 3, 4, 5, 6, 7) +
           __builtin_shufflevector(v0, v0, 8, 9, 10, 11, 12, 13, 14, 15);
#else
    v8 a = v0 + v1;
#endif
    v4 c = __builtin_shufflevector(a, a, 0, 1, 2, 3) + __builtin_shufflevector(a, a, 4, 5, 6, 7);
    return (c[0] + c[2]) + (c[1] + c[3]);
}

/* the post-operation of a stored output: none, ReLU, or "kept where ref > 0" (the ReLU's
 * gradient, ref the ReLU's output, laid out as the output) */
enum { POST_NONE, POST_RELU, POST_MASK };

static inline vf post(vf s, int op, const float *ref) {
    if (op == POST_RELU) return (vf)((vi)s & (s > (vf){0}));
    if (op == POST_MASK) return (vf)((vi)s & (vload(ref) > (vf){0}));
    return s;
}

static inline float post1(float s, int op, const float *ref) {
    if (op == POST_RELU) return s > 0.0f ? s : 0.0f;
    if (op == POST_MASK) return *ref > 0.0f ? s : 0.0f;
    return s;
}

/* N rows at once: out_i[j] = post(bias[j] + sum_k x_i[k * xs] W[k, j]) (W: K x O), row i of x
 * at x + i * xr, of out (and of ref) at out + i * orow; csum, when given, gets
 * sum_k W[k, j] (a bias gradient when W is the output gradient) */
#define DEFINE_ROWS(N)                                                                        \
    static inline void rows##N(int K, int O, const float *restrict x, int xr, int xs,        \
                               const float *restrict W, const float *restrict bias,          \
                               float *restrict out, int orow, int op, const float *ref,      \
                               float *restrict csum) {                                       \
        int j = 0;                                                                            \
        for (; j + VL <= O; j += VL) {                                                        \
            vf b0 = bias ? vload(bias + j) : (vf){0}, s[N], c = {0};                          \
            _Pragma("GCC unroll 16") for (int i = 0; i < N; i++) s[i] = b0;                   \
            const float *w = W + j;                                                           \
            if (csum) {                                                                       \
                for (int k = 0; k < K; k++, w += O) {                                         \
                    vf wk = vload(w);                                                         \
                    c += wk;                                                                  \
                    _Pragma("GCC unroll 16") for (int i = 0; i < N; i++)                      \
                        s[i] += x[i * xr + k * xs] * wk;                                      \
                }                                                                             \
                vstore(csum + j, c);                                                          \
            } else {                                                                          \
                for (int k = 0; k < K; k++, w += O) {                                         \
                    vf wk = vload(w);                                                         \
                    _Pragma("GCC unroll 16") for (int i = 0; i < N; i++)                      \
                        s[i] += x[i * xr + k * xs] * wk;                                      \
                }                                                                             \
            }                                                                                 \
            _Pragma("GCC unroll 16") for (int i = 0; i < N; i++)                              \
                vstore(out + i * orow + j, post(s[i], op, ref + i * orow + j));               \
        }                                                                                     \
        for (; j < O; j++) {                                                                  \
            float s[N], c = 0.0f;                                                             \
            for (int i = 0; i < N; i++) s[i] = bias ? bias[j] : 0.0f;                         \
            for (int k = 0; k < K; k++) {                                                     \
                float wk = W[(size_t)k * O + j];                                              \
                c += wk;                                                                      \
                for (int i = 0; i < N; i++) s[i] = MADD(x[i * xr + k * xs], wk, s[i]);        \
            }                                                                                 \
            for (int i = 0; i < N; i++)                                                       \
                out[i * orow + j] = post1(s[i], op, ref + i * orow + j);                      \
            if (csum) csum[j] = c;                                                            \
        }                                                                                     \
    }
DEFINE_ROWS(8)
DEFINE_ROWS(4)
DEFINE_ROWS(2)
DEFINE_ROWS(1)

/* R rows (blocks of 8, then 4, 2, 1) */
static void rows(int R, int K, int O, const float *x, int xr, int xs, const float *W,
                 const float *bias, float *out, int orow, int op, const float *ref,
                 float *csum) {
    int i = 0;
    for (; i + 8 <= R; i += 8, csum = NULL)
        rows8(K, O, x + (size_t)i * xr, xr, xs, W, bias, out + (size_t)i * orow, orow, op,
              ref + (size_t)i * orow, csum);
    for (; i + 4 <= R; i += 4, csum = NULL)
        rows4(K, O, x + (size_t)i * xr, xr, xs, W, bias, out + (size_t)i * orow, orow, op,
              ref + (size_t)i * orow, csum);
    for (; i + 2 <= R; i += 2, csum = NULL)
        rows2(K, O, x + (size_t)i * xr, xr, xs, W, bias, out + (size_t)i * orow, orow, op,
              ref + (size_t)i * orow, csum);
    for (; i < R; i++, csum = NULL)
        rows1(K, O, x + (size_t)i * xr, xr, xs, W, bias, out + (size_t)i * orow, orow, op,
              ref + (size_t)i * orow, csum);
}

/* one row over a long reduction: out[j] = sum_k x[k * xs] W[k, j], four column blocks at once
 * (independent accumulators) */
static void row_wide(int K, int O, const float *restrict x, int xs, const float *restrict W,
                     float *restrict out) {
    int j = 0;
    for (; j + 4 * VL <= O; j += 4 * VL) {
        vf s0 = {0}, s1 = {0}, s2 = {0}, s3 = {0};
        const float *w = W + j;
        for (int k = 0; k < K; k++, w += O) {
            float xk = x[k * xs];
            s0 += xk * vload(w);
            s1 += xk * vload(w + VL);
            s2 += xk * vload(w + 2 * VL);
            s3 += xk * vload(w + 3 * VL);
        }
        vstore(out + j, s0);
        vstore(out + j + VL, s1);
        vstore(out + j + 2 * VL, s2);
        vstore(out + j + 3 * VL, s3);
    }
    /* the columns left (W's rows are still O apart) */
    for (; j + VL <= O; j += VL) {
        vf s = {0};
        const float *w = W + j;
        for (int k = 0; k < K; k++, w += O) {
            float xk = x[k * xs];
            s += xk * vload(w);
        }
        vstore(out + j, s);
    }
    for (; j < O; j++) {
        float s = 0.0f;
        for (int k = 0; k < K; k++) s = MADD(x[k * xs], W[(size_t)k * O + j], s);
        out[j] = s;
    }
}

/* out[i] = a . b_i for four vectors b_i of length n */
static inline void dots4(int n, const float *restrict a, const float *restrict b0,
                         const float *restrict b1, const float *restrict b2,
                         const float *restrict b3, float *restrict out) {
    vf s0[NV] = {{0}}, s1[NV] = {{0}}, s2[NV] = {{0}}, s3[NV] = {{0}};
    int k = 0;
    for (; k + DL <= n; k += DL) {
        _Pragma("GCC unroll 2") for (int h = 0; h < NV; h++) {
            int o = k + h * VL;
            vf x = vload(a + o);
            s0[h] += x * vload(b0 + o);
            s1[h] += x * vload(b1 + o);
            s2[h] += x * vload(b2 + o);
            s3[h] += x * vload(b3 + o);
        }
    }
    float t0 = hsum(s0[0], s0[NV - 1]), t1 = hsum(s1[0], s1[NV - 1]);
    float t2 = hsum(s2[0], s2[NV - 1]), t3 = hsum(s3[0], s3[NV - 1]);
    for (; k < n; k++) {
        t0 += a[k] * b0[k];
        t1 += a[k] * b1[k];
        t2 += a[k] * b2[k];
        t3 += a[k] * b3[k];
    }
    out[0] = t0, out[1] = t1, out[2] = t2, out[3] = t3;
}

static inline float dot(int n, const float *restrict a, const float *restrict b) {
    vf s[NV] = {{0}};
    int k = 0;
    for (; k + DL <= n; k += DL) {
        _Pragma("GCC unroll 2") for (int h = 0; h < NV; h++)
            s[h] += vload(a + k + h * VL) * vload(b + k + h * VL);
    }
    float t = hsum(s[0], s[NV - 1]);
    for (; k < n; k++) t += a[k] * b[k];
    return t;
}

/* out[r * ostride] = m[r, :] . w for the B rows of m (row stride mrow), four rows at a time */
static void dots_rows(int B, int n, const float *m, int mrow, const float *w, float *out,
                      int ostride) {
    int r = 0;
    for (; r + 4 <= B; r += 4) {
        const float *x = m + (size_t)r * mrow;
        float d[4];
        dots4(n, w, x, x + mrow, x + 2 * mrow, x + 3 * mrow, d);
        for (int i = 0; i < 4; i++) out[(size_t)(r + i) * ostride] = d[i];
    }
    for (; r < B; r++) out[(size_t)r * ostride] = dot(n, w, m + (size_t)r * mrow);
}

static void transpose(int K, int O, const float *restrict W, float *restrict wt) {
    for (int k = 0; k < K; k++)
        for (int j = 0; j < O; j++) wt[j * K + k] = W[k * O + j];
}

/* out (B x O) = in (B x K) W (K x O) + b, then act: 0 none, 1 relu, 2 tanh */
static void fwd(int B, int K, int O, const float *restrict in, const float *restrict W,
                const float *restrict b, float *restrict out, int act, float *restrict wt) {
    if (O < SMALL) { /* out[:, j] = in . W^T[j, :] */
        transpose(K, O, W, wt);
        for (int j = 0; j < O; j++) dots_rows(B, K, in, K, wt + (size_t)j * K, out + j, O);
        for (int r = 0; r < B; r++)
            for (int j = 0; j < O; j++) {
                float v = out[r * O + j] + b[j];
                out[r * O + j] = act == 1 ? (v > 0.0f ? v : 0.0f) : act == 2 ? tanhf(v) : v;
            }
        return;
    }
    rows(B, K, O, in, K, 1, W, b, out, O, act == 1 ? POST_RELU : POST_NONE, out, NULL);
    if (act == 2)
        for (size_t i = 0; i < (size_t)B * O; i++) out[i] = tanhf(out[i]);
}

/* dW (K x O) = in^T dz, db (O) = sum over rows of dz */
static void bwd_params(int B, int K, int O, const float *restrict in, const float *restrict dz,
                       float *restrict dW, float *restrict db, float *restrict wt) {
    if (O < SMALL) { /* row j of dW^T = sum over r of dz[r, j] in[r, :] */
        for (int j = 0; j < O; j++) {
            row_wide(B, K, dz + j, O, in, wt + (size_t)j * K);
            float s = 0.0f;
            for (int r = 0; r < B; r++) s += dz[r * O + j];
            db[j] = s;
        }
        for (int k = 0; k < K; k++)
            for (int j = 0; j < O; j++) dW[k * O + j] = wt[j * K + k];
    } else { /* row k of dW = sum over r of in[r, k] dz[r, :]; db with the first block */
        rows(K, B, O, in, 1, K, dz, NULL, dW, O, POST_NONE, NULL, db);
    }
}

/* dh (B x K) = dz (B x O) W^T, columns k0.. only (those before are left as they are); where
 * relu_out is given, times (relu_out > 0) */
static void bwd_input(int B, int K, int O, const float *restrict dz, const float *restrict W,
                      float *restrict dh, const float *restrict relu_out, float *restrict wt,
                      int k0) {
    if (O < SMALL && k0 == 0) { /* row r of dh = sum over j of dz[r, j] W^T[j, :] */
        transpose(K, O, W, wt);
        rows(B, O, K, dz, O, 1, wt, NULL, dh, K, relu_out ? POST_MASK : POST_NONE, relu_out,
             NULL);
        return;
    }
    if (K - k0 < 8) { /* few columns: dh[:, k] = dz . W[k, :], four rows at once */
        for (int k = k0; k < K; k++) dots_rows(B, O, dz, O, W + (size_t)k * O, dh + k, K);
    } else {
        for (int r = 0; r < B; r++) {
            const float *d = dz + (size_t)r * O; /* dh[r, k] = dz[r, :] . W[k, :] */
            float *h = dh + (size_t)r * K;
            int k = k0;
            for (; k + 4 <= K; k += 4) {
                const float *w = W + (size_t)k * O;
                dots4(O, d, w, w + O, w + 2 * O, w + 3 * O, h + k);
            }
            for (; k < K; k++) h[k] = dot(O, d, W + (size_t)k * O);
        }
    }
    if (relu_out)
        for (int r = 0; r < B; r++)
            for (int k = k0; k < K; k++)
                if (!(relu_out[(size_t)r * K + k] > 0.0f)) dh[(size_t)r * K + k] = 0.0f;
}

static void adam(size_t n, float *restrict p, const float *restrict g, float *restrict m,
                 float *restrict v, float lr, float t) {
    const float b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
    float step = lr / (1.0f - powf(b1, t));
    float c2 = sqrtf(1.0f - powf(b2, t));
#pragma omp simd
    for (size_t i = 0; i < n; i++) {
        float gi = g[i];
        float mi = m[i] + (1.0f - b1) * (gi - m[i]);
        float vi = v[i] * (1.0f - (1.0f - b2)) + (1.0f - b2) * (gi * gi);
        m[i] = mi;
        v[i] = vi;
        p[i] -= step * mi / (sqrtf(vi) / c2 + eps);
    }
}

static void lerp(size_t n, float *restrict t, const float *restrict s, float w) {
#pragma omp simd
    for (size_t i = 0; i < n; i++) t[i] += w * (s[i] - t[i]);
}

/* member m's view of the stacked networks */
static Net member(float **p, int L, const int *sz, int m) {
    Net n;
    for (int l = 0; l < L; l++) {
        n.W[l] = p[l] + (size_t)m * sz[l] * sz[l + 1];
        n.b[l] = p[L + l] + (size_t)m * sz[l + 1];
    }
    return n;
}

static size_t nparams(int L, const int *sz) {
    size_t n = 0;
    for (int l = 0; l < L; l++) n += (size_t)sz[l] * sz[l + 1] + sz[l + 1];
    return n;
}

/* forward through net, keeping each layer's input in cache[l] (cache[L]: the output) */
static void forward(int B, int L, const int *sz, Net *n, float **cache, int tanh_out,
                    float *wt) {
    for (int l = 0; l < L; l++)
        fwd(B, sz[l], sz[l + 1], cache[l], n->W[l], n->b[l], cache[l + 1],
            l < L - 1 ? 1 : (tanh_out ? 2 : 0), wt);
}

/* gradients of sum(dz * output) (dz: B x sz[L], overwritten) into g when given; the input's
 * gradient, columns dx_from.. of it, into dx when given */
static void backward(int B, int L, const int *sz, Net *n, float **cache, float *dz,
                     float *tmp, Net *g, float *dx, int dx_from, float *wt) {
    for (int l = L - 1; l >= 0; l--) {
        if (g) bwd_params(B, sz[l], sz[l + 1], cache[l], dz, g->W[l], g->b[l], wt);
        if (l > 0) {
            bwd_input(B, sz[l], sz[l + 1], dz, n->W[l], tmp, cache[l], wt, 0);
            memcpy(dz, tmp, sizeof(float) * B * sz[l]);
        } else if (dx) {
            bwd_input(B, sz[0], sz[1], dz, n->W[0], dx, NULL, wt, dx_from);
        }
    }
}

static void adam_net(int L, const int *sz, Net *p, Net *g, Net *m, Net *v, float *steps,
                     float lr) {
    for (int l = 0; l < L; l++) {
        steps[l] += 1.0f;
        steps[L + l] += 1.0f;
    }
    for (int l = 0; l < L; l++) {
        adam((size_t)sz[l] * sz[l + 1], p->W[l], g->W[l], m->W[l], v->W[l], lr, steps[l]);
    }
    for (int l = 0; l < L; l++) {
        adam((size_t)sz[l + 1], p->b[l], g->b[l], m->b[l], v->b[l], lr, steps[L + l]);
    }
}

static void lerp_net(int L, const int *sz, Net *t, Net *s, float tau) {
    for (int l = 0; l < L; l++) {
        lerp((size_t)sz[l] * sz[l + 1], t->W[l], s->W[l], tau);
        lerp((size_t)sz[l + 1], t->b[l], s->b[l], tau);
    }
}

static Net carve(int L, const int *sz, float **cursor) {
    Net n;
    for (int l = 0; l < L; l++) {
        n.W[l] = *cursor;
        *cursor += (size_t)sz[l] * sz[l + 1];
        n.b[l] = *cursor;
        *cursor += sz[l + 1];
    }
    return n;
}

static int widest(int L, const int *asz, const int *csz) {
    int w = 0;
    for (int l = 0; l <= L; l++) {
        if (asz[l] > w) w = asz[l];
        if (csz[l] > w) w = csz[l];
    }
    return w;
}

/* the critic's input: rows [s, a] of B states (D wide) and actions (A wide) */
static void concat(int B, int D, int A, const float *s, const float *a, float *out) {
    for (int i = 0; i < B; i++) {
        memcpy(out + (size_t)i * (D + A), s + (size_t)i * D, sizeof(float) * D);
        memcpy(out + (size_t)i * (D + A) + D, a + (size_t)i * A, sizeof(float) * A);
    }
}

/* floats of workspace that `arm_reach_ddpg_update` needs for batch size B */
size_t arm_reach_ddpg_workspace(int B, int L, const int *asz, const int *csz) {
    size_t acts = 0, wmax = widest(L, asz, csz);
    for (int l = 0; l <= L; l++) acts += (size_t)B * (asz[l] + csz[l]);
    return acts + 3 * (size_t)B * wmax + nparams(L, asz) + nparams(L, csz) + wmax * SMALL + B;
}

/* flush subnormals to zero and read them as zero; returns the mode to restore */
static inline unsigned long flush_subnormals(void) {
#if defined(__SSE__)
    unsigned long mode = _mm_getcsr();
    _mm_setcsr(mode | 0x8040); /* FTZ | DAZ */
    return mode;
#elif defined(__aarch64__)
    unsigned long mode;
    __asm__ volatile("mrs %0, fpcr" : "=r"(mode));
    __asm__ volatile("msr fpcr, %0" ::"r"(mode | (1ul << 24))); /* FZ */
    return mode;
#else
    return 0;
#endif
}

/* the caller's flush bits back; exception flags the update raised stay raised */
static inline void restore_mode(unsigned long mode) {
#if defined(__SSE__)
    _mm_setcsr((_mm_getcsr() & ~0x8040u) | ((unsigned int)mode & 0x8040u));
#elif defined(__aarch64__)
    unsigned long now;
    __asm__ volatile("mrs %0, fpcr" : "=r"(now));
    __asm__ volatile("msr fpcr, %0" ::"r"((now & ~(1ul << 24)) | (mode & (1ul << 24))));
#else
    (void)mode;
#endif
}

/* the update itself, in whatever floating-point mode the caller set (not inlined, so that none
 * of its arithmetic is moved across the mode's change) */
__attribute__((noinline)) static int update(int M, int B, int L, const int *asz, const int *csz, float **p,
                  float *a_steps, float *c_steps, const float *obs, const float *act,
                  const float *rew, const float *next_obs, const float *term, const float *mask,
                  float gamma, float tau, float alr, float clr, float *closs, float *aloss,
                  float *work) {
    if (L < 1 || L > MAXL) return 1;
    const int D = asz[0], A = asz[L], C = csz[0];
    if (C != D + A || csz[L] != 1) return 2;
    const int wmax = widest(L, asz, csz);
    float *cur = work, *ac[MAXL + 1], *cc[MAXL + 1];
    for (int l = 0; l <= L; l++) {
        ac[l] = cur;
        cur += (size_t)B * asz[l];
    }
    for (int l = 0; l <= L; l++) {
        cc[l] = cur;
        cur += (size_t)B * csz[l];
    }
    float *dz = cur, *tmp = cur + (size_t)B * wmax, *dx = cur + 2 * (size_t)B * wmax;
    cur += 3 * (size_t)B * wmax;
    Net ga = carve(L, asz, &cur), gc = carve(L, csz, &cur);
    float *wt = cur, *y = cur + (size_t)wmax * SMALL;

    for (int m = 0; m < M; m++) {
        closs[m] = aloss[m] = 0.0f;
        if (mask && !(mask[m] > 0.0f)) continue;
        Net a = member(p, L, asz, m), c = member(p + 2 * L, L, csz, m);
        Net at = member(p + 4 * L, L, asz, m), ct = member(p + 6 * L, L, csz, m);
        Net am = member(p + 8 * L, L, asz, m), av = member(p + 10 * L, L, asz, m);
        Net cm = member(p + 12 * L, L, csz, m), cv = member(p + 14 * L, L, csz, m);
        const float *o = obs + (size_t)m * B * D, *u = act + (size_t)m * B * A;
        const float *no = next_obs + (size_t)m * B * D;
        const float *r = rew + (size_t)m * B, *te = term + (size_t)m * B;

        /* critic: y = r + gamma (1 - terminal) Q'(s', mu'(s')) */
        memcpy(ac[0], no, sizeof(float) * B * D);
        forward(B, L, asz, &at, ac, 1, wt);
        concat(B, D, A, no, ac[L], cc[0]);
        forward(B, L, csz, &ct, cc, 0, wt);
        for (int i = 0; i < B; i++) y[i] = r[i] + gamma * (1.0f - te[i]) * cc[L][i];
        concat(B, D, A, o, u, cc[0]);
        forward(B, L, csz, &c, cc, 0, wt);
        float sq = 0.0f;
        for (int i = 0; i < B; i++) {
            float e = cc[L][i] - y[i];
            sq += e * e;
            dz[i] = (2.0f / B) * e;
        }
        closs[m] = sq / B;
        backward(B, L, csz, &c, cc, dz, tmp, &gc, NULL, 0, wt);
        adam_net(L, csz, &c, &gc, &cm, &cv, c_steps + (size_t)m * 2 * L, clr);

        /* actor: ascend Q(s, mu(s)) through the updated critic */
        memcpy(ac[0], o, sizeof(float) * B * D);
        forward(B, L, asz, &a, ac, 1, wt);
        concat(B, D, A, o, ac[L], cc[0]);
        forward(B, L, csz, &c, cc, 0, wt);
        float qs = 0.0f;
        for (int i = 0; i < B; i++) {
            qs += cc[L][i];
            dz[i] = -1.0f / B;
        }
        aloss[m] = -qs / B;
        backward(B, L, csz, &c, cc, dz, tmp, NULL, dx, D, wt); /* the action's columns */
        for (int i = 0; i < B; i++)
            for (int j = 0; j < A; j++) {
                float aj = ac[L][i * A + j];
                dz[i * A + j] = dx[(size_t)i * C + D + j] * (1.0f - aj * aj);
            }
        backward(B, L, asz, &a, ac, dz, tmp, &ga, NULL, 0, wt);
        adam_net(L, asz, &a, &ga, &am, &av, a_steps + (size_t)m * 2 * L, alr);

        lerp_net(L, asz, &at, &a, tau);
        lerp_net(L, csz, &ct, &c, tau);
    }
    return 0;
}

/* `work`: arm_reach_ddpg_workspace(...) floats, kept by the caller between calls (a fresh
 * allocation each call would cost its page faults every time) */
int arm_reach_ddpg_update(int M, int B, int L, const int *asz, const int *csz, float **p,
                          float *a_steps, float *c_steps, const float *obs, const float *act,
                          const float *rew, const float *next_obs, const float *term,
                          const float *mask, float gamma, float tau, float alr, float clr,
                          float *closs, float *aloss, float *work) {
    unsigned long mode = flush_subnormals();
    int rc = update(M, B, L, asz, csz, p, a_steps, c_steps, obs, act, rew, next_obs, term, mask,
                    gamma, tau, alr, clr, closs, aloss, work);
    restore_mode(mode);
    return rc;
}
