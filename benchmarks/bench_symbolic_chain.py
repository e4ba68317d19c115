r"""Symbolic analysis of the mass chain: plain SymPy differentiation against fblin.

For each ``N`` the chain of :func:`fblin.systems.examples.mass_chain` has
:math:`n = r = 2N`.  Timed is everything relative degree, normal form and the
linearising feedback need: :math:`L_f^k h` for :math:`k \le r` and
:math:`L_g L_f^k h` for :math:`k < r`.

* *plain SymPy*: ``sum(diff(phi, x_i) * f_i)`` iterated, no simplification —
  how symbtools' ``lie_deriv`` does it;
* *fblin*: :func:`fblin.symbolic.lie.lie_derivatives` and
  :func:`~fblin.symbolic.lie.lie_derivative` (sparse-polynomial fast path),
  with its caches emptied before each run.

Both results are checked to agree by exact evaluation at a random rational
point.  Usage::

    python benchmarks/bench_symbolic_chain.py            # N = 2..5 (plain N=5 takes ~60 s)
    python benchmarks/bench_symbolic_chain.py --quick    # plain SymPy only up to N = 4
    python benchmarks/bench_symbolic_chain.py --n-max 6  # fblin also at N = 6 (plain skipped)
"""

from __future__ import annotations

import argparse
import random
import time

import sympy as sp

from fblin.symbolic import _fastlie
from fblin.symbolic.lie import lie_derivative, lie_derivatives
from fblin.systems.examples import mass_chain

PLAIN_MAX = 5          # plain SymPy beyond this takes many minutes (and SymEngine builds 44e6 ops at N=6)


def plain_analysis(h: sp.Expr, f, g, states) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """L_f^k h (k <= r) and L_g L_f^k h (k < r) by plain ``sympy.diff``."""
    r = len(states)
    lf = [h]
    for _ in range(r):
        phi = lf[-1]
        lf.append(sum(sp.diff(phi, x) * fx for x, fx in zip(states, f)))
    lg = [sum(sp.diff(phi, x) * gx for x, gx in zip(states, g)) for phi in lf[:r]]
    return lf, lg


def fblin_analysis(h: sp.Expr, f, g, states) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """The same quantities through :mod:`fblin.symbolic.lie`."""
    r = len(states)
    lf = lie_derivatives(h, f, states, r)
    lg = [lie_derivative(phi, g, states) for phi in lf[:r]]
    return lf, lg


def _timed(fun, *args):
    t0 = time.perf_counter()
    out = fun(*args)
    return time.perf_counter() - t0, out


def _agree(a: sp.Expr, b: sp.Expr, symbols) -> bool:
    rng = random.Random(7)
    point = {s: sp.Rational(rng.randint(-19, 19), 10) for s in symbols}
    return sp.sympify(a).xreplace(point) == sp.sympify(b).xreplace(point)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="run plain SymPy only up to N = 4")
    parser.add_argument("--n-max", type=int, default=5, help="largest N (default 5)")
    parser.add_argument("--numeric", action="store_true",
                        help="numeric m = k = 1, kc = 1/10 instead of symbolic parameters")
    args = parser.parse_args(argv)
    plain_max = 4 if args.quick else PLAIN_MAX

    print(f"mass chain, {'numeric' if args.numeric else 'symbolic'} parameters; "
          "L_f^k h (k<=r) and L_g L_f^k h (k<r), r = 2N")
    header = f"{'N':>2} {'r':>3} | {'plain [s]':>10} {'ops L_f^r h':>12} | {'fblin [s]':>10} " \
             f"{'ops L_f^r h':>12} | {'speed-up':>8} {'agree':>6}"
    print(header)
    print("-" * len(header))
    for N in range(2, args.n_max + 1):
        sys = mass_chain(N, symbolic_parameters=not args.numeric)
        xs, h, f, g = sys.states, sys.h[0], list(sys.f), list(sys.g[:, 0])
        _fastlie.clear_caches()
        t_fast, (lf_fast, lg_fast) = _timed(fblin_analysis, h, f, g, xs)
        ops_fast = sp.count_ops(lf_fast[-1])
        if N <= plain_max:
            t_plain, (lf_plain, lg_plain) = _timed(plain_analysis, h, f, g, xs)
            ops_plain = f"{sp.count_ops(lf_plain[-1]):12d}"
            plain_s = f"{t_plain:10.3f}"
            speed = f"{t_plain / t_fast:7.1f}x"
            symbols = set(xs) | set(sys.parameters)
            ok = all(_agree(a, b, symbols) for a, b in zip([*lf_fast, *lg_fast], [*lf_plain, *lg_plain]))
            agree = "yes" if ok else "NO"
        else:
            plain_s, ops_plain, speed, agree = f"{'skipped':>10}", f"{'-':>12}", f"{'-':>8}", "-"
        print(f"{N:2d} {2 * N:3d} | {plain_s} {ops_plain} | {t_fast:10.3f} {ops_fast:12d} | {speed} {agree:>6}",
              flush=True)


if __name__ == "__main__":
    main()
