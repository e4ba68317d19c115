r"""C source for Taylor propagation of :math:`\dot x = f(x)` with tangents, for one system.

The generated code is straight-line over the operations of a :class:`~fblin.autodiff.tape.Tape`
(after CSE) inside a loop over the Taylor order ``k``; the convolutions are
small inline loops.  The formulas are those of :mod:`fblin.autodiff.taylor_rules`
(Griewank & Walther, *Evaluating Derivatives*, 2nd ed., ch. 13).

Entry points of the library (``KP = K + 1``; arrays row-major)::

    int fb_lie_batch(B, X[B*n], K, KT, LF[B*p*KP], LT[B*p*m*(KT+1)])   tangents seeded with g(x)
    int fb_shadow_batch(B, X, K, KT, LF, LS)                  magnitude shadows of the tangents
    void fb_g(x[n], g[n*m]), fb_g_batch(B, X, G)
    long fb_feedback(B, X[B*n], V, vstride, r[p], U[B*m])    u = D^{-1}(v - b)

``fb_feedback`` returns 0, or ``1 + b`` for the first state ``b`` whose
decoupling matrix is singular (a pivot below ``1e-14`` times its largest
entry); negative values mean that memory could not be allocated.
"""

from __future__ import annotations

import math

import sympy as sp

from .cexpr import emit_body
from .tape import Op, Tape

__all__ = ["emit_taylor_source"]

_PRELUDE = r"""
#include <math.h>
#include <stdlib.h>

/* sum_{j=lo}^{hi} a_j b_{k-j}; four accumulators break the dependency chain of the additions */
static __attribute__((noinline)) double conv(const double *a, const double *b, int lo, int hi, int k)
{
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int j = lo;
    for (; j + 3 <= hi; j += 4) {
        s0 += a[j] * b[k - j]; s1 += a[j + 1] * b[k - j - 1];
        s2 += a[j + 2] * b[k - j - 2]; s3 += a[j + 3] * b[k - j - 3];
    }
    for (; j <= hi; ++j) s0 += a[j] * b[k - j];
    return (s0 + s1) + (s2 + s3);
}
/* sum_{j=1}^{hi} j a_j b_{k-j} */
static inline double wconv(const double *a, const double *b, int hi, int k)
{ double s = 0.0; for (int j = 1; j <= hi; ++j) s += j * a[j] * b[k - j]; return s; }
/* coefficient k of a^2 */
static inline double sqrconv(const double *a, int k)
{ double s = 0.0; for (int j = 0; 2 * j < k; ++j) s += a[j] * a[k - j];
  s *= 2.0; if (k % 2 == 0) s += a[k / 2] * a[k / 2]; return s; }
/* sum_{j=1}^{k} (p j - (k - j)) a_j c_{k-j} */
static inline double powconv(const double *a, const double *c, double p, int k)
{ double s = 0.0; for (int j = 1; j <= k; ++j) s += (p * j - (k - j)) * a[j] * c[k - j]; return s; }
"""


def _num(x: float) -> str:
    if math.isfinite(x):
        return repr(float(x))
    return "(0.0/0.0)" if math.isnan(x) else ("(1.0/0.0)" if x > 0 else "(-1.0/0.0)")


def _value_code(op: Op) -> str:
    c, a = op.out, op.args[0]
    b = op.args[-1]
    k = op.kind
    if k == "axpby":
        return f"V({c})[k] = {_num(op.coef[0])} * V({a})[k] + {_num(op.coef[1])} * V({b})[k];"
    if k == "affine":
        return f"V({c})[k] = {_num(op.coef[0])} * V({a})[k] + (k == 0 ? {_num(op.coef[1])} : 0.0);"
    if k == "mul":
        return f"V({c})[k] = conv(V({a}), V({b}), 0, k, k);"
    if k == "sqr":
        return f"V({c})[k] = sqrconv(V({a}), k);"
    if k == "div":
        return f"V({c})[k] = (V({a})[k] - conv(V({b}), V({c}), 1, k, k)) / V({b})[0];"
    if k == "rdiv":
        return f"V({c})[k] = ((k == 0 ? {_num(op.coef[0])} : 0.0) - conv(V({b}), V({c}), 1, k, k)) / V({b})[0];"
    if k == "exp":
        return f"V({c})[k] = k == 0 ? exp(V({a})[0]) : wconv(V({a}), V({c}), k, k) / k;"
    if k == "log":
        return f"V({c})[k] = k == 0 ? log(V({a})[0]) : (V({a})[k] - wconv(V({c}), V({a}), k - 1, k) / k) / V({a})[0];"
    if k == "sqrt":
        return (f"V({c})[k] = k == 0 ? sqrt(V({a})[0]) : "
                f"(V({a})[k] - conv(V({c}), V({c}), 1, k - 1, k)) / (2.0 * V({c})[0]);")
    if k == "powr":
        p = _num(op.coef[0])
        return f"V({c})[k] = k == 0 ? pow(V({a})[0], {p}) : powconv(V({a}), V({c}), {p}, k) / (k * V({a})[0]);"
    if k == "sincos":
        return (f"if (k == 0) {{ V({c})[0] = sin(V({a})[0]); V({c + 1})[0] = cos(V({a})[0]); }} else {{ "
                f"V({c})[k] = wconv(V({a}), V({c + 1}), k, k) / k; V({c + 1})[k] = -wconv(V({a}), V({c}), k, k) / k; }}")
    if k == "tanh":
        return (f"if (k == 0) {{ V({c})[0] = tanh(V({a})[0]); V({c + 1})[0] = 1.0 - V({c})[0] * V({c})[0]; }} else {{ "
                f"V({c})[k] = wconv(V({a}), V({c + 1}), k, k) / k; V({c + 1})[k] = -conv(V({c}), V({c}), 0, k, k); }}")
    raise ValueError(f"unknown tape operation {k!r}")  # pragma: no cover


def _tangent_code(op: Op, shadow: bool) -> str:
    """Tangent rule; with ``shadow`` on absolute values (``A``) with every ``-`` made ``+``."""
    c, a = op.out, op.args[0]
    b = op.args[-1]
    k = op.kind
    m = "+" if shadow else "-"
    V = "A" if shadow else "V"
    q = [_num(abs(x) if shadow else x) for x in op.coef]
    if k == "axpby":
        return f"T({c})[k] = {q[0]} * T({a})[k] + {q[1]} * T({b})[k];"
    if k == "affine":
        return f"T({c})[k] = {q[0]} * T({a})[k];"
    if k == "mul":
        return f"T({c})[k] = conv(T({a}), {V}({b}), 0, k, k) + conv({V}({a}), T({b}), 0, k, k);"
    if k == "sqr":
        return f"T({c})[k] = 2.0 * conv({V}({a}), T({a}), 0, k, k);"
    if k in ("div", "rdiv"):
        top = f"T({a})[k]" if k == "div" else "0.0"
        return (f"T({c})[k] = ({top} {m} conv({V}({c}), T({b}), 0, k, k) "
                f"{m} conv({V}({b}), T({c}), 1, k, k)) / {V}({b})[0];")
    if k == "exp":
        return f"T({c})[k] = conv({V}({c}), T({a}), 0, k, k);"
    if k == "log":
        return f"T({c})[k] = (T({a})[k] {m} conv({V}({a}), T({c}), 1, k, k)) / {V}({a})[0];"
    if k == "sqrt":
        return f"T({c})[k] = (0.5 * T({a})[k] {m} conv({V}({c}), T({c}), 1, k, k)) / {V}({c})[0];"
    if k == "powr":
        return (f"T({c})[k] = ({q[0]} * conv({V}({c}), T({a}), 0, k, k) "
                f"{m} conv({V}({a}), T({c}), 1, k, k)) / {V}({a})[0];")
    if k == "sincos":
        return (f"T({c})[k] = conv({V}({c + 1}), T({a}), 0, k, k); "
                f"T({c + 1})[k] = {'' if shadow else '-'}conv({V}({c}), T({a}), 0, k, k);")
    if k == "tanh":
        return f"T({c})[k] = conv({V}({c + 1}), T({a}), 0, k, k);"
    raise ValueError(f"unknown tape operation {k!r}")  # pragma: no cover


def _kernel(name: str, tape: Tape, shadow: bool) -> str:
    """``static void name(x, seed, K, KT, lf, lt, w)`` with ``M`` tangent directions.

    With ``shadow`` the tangents are the magnitude shadows (absolute values
    ``A`` of the coefficients, additions only; pass ``|seed|``).
    """
    n = tape.n_states
    fout, hout = tape.outputs[:n], tape.outputs[n:]
    h_cone = tape.cone(range(n, len(tape.outputs)))
    h_ops = [op for i, op in enumerate(tape.ops) if i in h_cone]
    f_ops = [op for i, op in enumerate(tape.ops) if i not in h_cone]
    ind = "        "
    lines = [
        f"static void {name}(const double *x, const double *seed, int K, int KT, double *lf, double *lt, double *w)",
        "{",
        "    const int KP = K + 1;",
        "    const int NT = M;",
        "    double *Vb = w, *Db = w + NS * KP;",
        f"    double *Ab = {'Db + NS * NT * KP' if shadow else 'Vb'};",
        "#define V(i) (Vb + (i) * KP)",
        "#define A(i) (Ab + (i) * KP)",
        "#define T(i) (Db + ((i) * NT + d) * KP)",
        f"    for (int i = 0; i < {n}; ++i) {{",
        "        V(i)[0] = x[i];",
        "        for (int d = 0; d < NT; ++d) T(i)[0] = seed[i * NT + d];",
        "    }",
        "    for (int k = 0; k <= K; ++k) {",
    ]
    lines += [ind + _value_code(op) for op in h_ops]
    if f_ops:
        lines += ["        if (k < K) {"] + [ind + "    " + _value_code(op) for op in f_ops] + ["        }"]
    if shadow:
        lines += [f"        for (int i = 0; i < NS; ++i) A(i)[k] = fabs(V(i)[k]);"]
    lines += ["        if (k <= KT) for (int d = 0; d < NT; ++d) {"]
    lines += [ind + "    " + _tangent_code(op, shadow) for op in h_ops]
    if f_ops:
        lines += [ind + "    if (k < KT) {"] + [ind + "        " + _tangent_code(op, shadow) for op in f_ops]
        lines += [ind + "    }"]
    lines += ["        }", "        if (k < K) {"]
    for i, ref in enumerate(fout):
        src = f"(k == 0 ? {_num(ref.value)} : 0.0)" if ref.is_const else f"V({ref.slot})[k] / (k + 1)"
        lines.append(f"{ind}    V({i})[k + 1] = {src};")
    lines.append(f"{ind}    if (k < KT) for (int d = 0; d < NT; ++d) {{")
    for i, ref in enumerate(fout):
        src = "0.0" if ref.is_const else f"T({ref.slot})[k] / (k + 1)"
        lines.append(f"{ind}        T({i})[k + 1] = {src};")
    lines += [f"{ind}    }}", "        }", "    }"]
    # outputs, scaled by k!
    lines += ["    double fact = 1.0;", "    for (int k = 0; k <= K; ++k) {", "        if (k > 0) fact *= k;"]
    for i, ref in enumerate(hout):
        val = f"(k == 0 ? {_num(ref.value)} : 0.0)" if ref.is_const else f"fact * V({ref.slot})[k]"
        lines.append(f"        lf[{i} * KP + k] = {val};")
    lines.append("        if (k <= KT) for (int d = 0; d < NT; ++d) {")
    for i, ref in enumerate(hout):
        val = "0.0" if ref.is_const else f"fact * T({ref.slot})[k]"
        lines.append(f"            lt[({i} * NT + d) * (KT + 1) + k] = {val};")
    lines += ["        }", "    }", "#undef V", "#undef A", "#undef T", "}"]
    return "\n".join(lines) + "\n"


_ENTRIES = r"""
#define WORK(K) ((size_t)NS * (size_t)((K) + 1) * (size_t)(2 + 2 * M))

int fb_lie_batch(long B, const double *X, int K, int KT, double *LF, double *LT)
{
    double g[N * M];
    double *w = malloc(WORK(K) * sizeof(double));
    if (!w) return -1;
    for (long b = 0; b < B; ++b) {
        fb_g(X + b * N, g);
        kern_g(X + b * N, g, K, KT, LF + b * P * (K + 1), LT + b * P * M * (KT + 1), w);
    }
    free(w);
    return 0;
}

int fb_shadow_batch(long B, const double *X, int K, int KT, double *LF, double *LS)
{
    double g[N * M];
    double *w = malloc(WORK(K) * sizeof(double));
    if (!w) return -1;
    for (long b = 0; b < B; ++b) {
        fb_g(X + b * N, g);
        for (int i = 0; i < N * M; ++i) g[i] = fabs(g[i]);
        kern_s(X + b * N, g, K, KT, LF + b * P * (K + 1), LS + b * P * M * (KT + 1), w);
    }
    free(w);
    return 0;
}

/* solve A u = y (size M, A overwritten), partial pivoting; 1 if singular */
static int solve(double *A, double *y, double *u)
{
    double amax = 0.0;
    for (int i = 0; i < M * M; ++i) if (fabs(A[i]) > amax) amax = fabs(A[i]);
    if (!(amax > 0.0)) return 1;
    for (int c = 0; c < M; ++c) {
        int piv = c;
        for (int i = c + 1; i < M; ++i) if (fabs(A[i * M + c]) > fabs(A[piv * M + c])) piv = i;
        if (!(fabs(A[piv * M + c]) > 1e-14 * amax)) return 1;
        if (piv != c) {
            for (int j = 0; j < M; ++j) { double t = A[c * M + j]; A[c * M + j] = A[piv * M + j]; A[piv * M + j] = t; }
            double t = y[c]; y[c] = y[piv]; y[piv] = t;
        }
        for (int i = c + 1; i < M; ++i) {
            double f = A[i * M + c] / A[c * M + c];
            for (int j = c; j < M; ++j) A[i * M + j] -= f * A[c * M + j];
            y[i] -= f * y[c];
        }
    }
    for (int i = M - 1; i >= 0; --i) {
        double s = y[i];
        for (int j = i + 1; j < M; ++j) s -= A[i * M + j] * u[j];
        u[i] = s / A[i * M + i];
    }
    return 0;
}

long fb_feedback(long B, const double *X, const double *Vin, long vstride, const int *r, double *U)
{
    int K = 0;
    for (int i = 0; i < P; ++i) if (r[i] > K) K = r[i];
    const int KT = K - 1;
    double g[N * M], lf[P * (RMAX + 1)], lt[P * M * RMAX], A[M * M], y[M];
    if (K > RMAX) return -2;
    double *w = malloc(WORK(K) * sizeof(double));
    if (!w) return -1;
    long status = 0;
    for (long b = 0; b < B && !status; ++b) {
        const double *x = X + b * N, *v = Vin + b * vstride;
        fb_g(x, g);
        kern_g(x, g, K, KT, lf, lt, w);
        for (int i = 0; i < P; ++i) {
            y[i] = v[i] - lf[i * (K + 1) + r[i]];
            for (int j = 0; j < M; ++j) A[i * M + j] = lt[(i * M + j) * (KT + 1) + r[i] - 1];
        }
        if (M == 1) {
            if (A[0] == 0.0) status = b + 1; else U[b] = y[0] / A[0];
        } else if (solve(A, y, U + b * M)) {
            status = b + 1;
        }
    }
    free(w);
    return status;
}
"""


def emit_taylor_source(tape: Tape, g: sp.MatrixBase, states: tuple[sp.Symbol, ...]) -> str:
    """The C source of the Taylor kernels of one system.

    Parameters
    ----------
    tape : Tape
        Outputs ``f`` (``n`` entries) then ``h`` (``p`` entries).
    g : sympy.Matrix, shape (n, m)
        Input vector fields (evaluated plainly; they need no Taylor expansion).
    states : tuple of sympy.Symbol

    Returns
    -------
    str
    """
    n, m = g.shape
    p = len(tape.outputs) - n
    header = (
        f"#define N {n}\n#define M {m}\n#define P {p}\n#define NS {tape.n_slots}\n#define RMAX {n}\n"
    )
    gbody = emit_body("gbody", list(g), [states])
    parts = [
        _PRELUDE,
        header,
        gbody,
        "void fb_g(const double *x, double *g) { gbody(x, g); }\n"
        "void fb_g_batch(long B, const double *X, double *G)\n"
        "{ for (long b = 0; b < B; ++b) gbody(X + b * N, G + b * N * M); }\n",
        _kernel("kern_g", tape, False),
        _kernel("kern_s", tape, True),
        _ENTRIES,
    ]
    return "\n".join(parts)
